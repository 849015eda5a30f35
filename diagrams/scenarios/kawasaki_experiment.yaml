# The paper's experiment (K §6) as fixed in docs/scenarios.md: two planar arms carry the
# 50 g block around a 30 mm circle, 3 s per revolution, 5 revolutions, with
# the decentralized adaptive controller (K §3): arm and object parameters
# unknown, all initial estimates zero.
name: kawasaki_experiment
duration: 15.0
trajectory:
  type: circle
  radius: 0.015
  period: 3.0
  revolutions: 5
controller:
  type: kawasaki
  control_period: 0.0005
  kawasaki:
    variant: adaptive
    # The paper's gains (K §6).
    arm_gain: [500.0, 500.0, 5.0]
    rho: 100.0
    object_adaptation_gain: [0.01, 0.001]
    arm_adaptation_gain: 0.001
    # Not in the paper; fixed by the project (README, "Tuning").
    object_gain: [3.0, 3.0, 0.03]
    force_gain: [0.001, 0.001, 0.1]
    force_integral_gain: [1.0, 1.0, 10.0]
    force_filter_time_constant: 0.005
