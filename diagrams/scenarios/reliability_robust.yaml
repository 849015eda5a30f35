# Reliability (issue 6): reliability_noise (noisy, biased sensors) with the
# adaptation laws K 15 and K 28 projected onto boxes of a priori bounds
# (systems/kawasaki/robust_adaptation.py). Without it the object's inertia estimate,
# which the circle never excites, drifts up under the noise without bound
# (README, "Reliability").
name: reliability_robust
duration: 30.0
log_period: 0.005
trajectory:
  type: circle
  radius: 0.015
  period: 3.0
  revolutions: 20
controller:
  type: kawasaki
  kawasaki:
    variant: adaptive
    robust:
      type: projection
      # A priori: the block weighs at most 200 g, and its inertia is at most
      # twice the nominal block's (7.5e-6 kg m^2).
      object_lower: [0.0, 0.0]
      object_upper: [0.2, 1.5e-5]
      # Every arm parameter within 0.1 of its initial estimate (the true
      # ones are below 0.05 in their units).
      arm_bound: 0.1
sensors:
  random_seed: 1
  wrench_noise_std: {all: [0.02, 0.02, 0.0002]}
  wrench_bias:
    arm_a: [0.05, 0.03, 0.0005]
    arm_b: [-0.02, 0.04, -0.0005]
  encoder_resolution: 0.0001
  object_pose_noise_std: [1.0e-5, 1.0e-5, 1.0e-4]
  object_pose_delay: 0.001
