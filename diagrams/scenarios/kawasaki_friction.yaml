# The paper's experiment (kawasaki_experiment: the 50 g block, 30 mm circle,
# 3 s a revolution) held by friction alone (docs/friction_grasp.md): each
# wrist sensor carries a 16 mm compliant-hydroelastic cylinder pad (5 mm
# thick, resolution hint 4 mm, mu 0.5 on pads and faces) pressed on the
# block's -x / +x face, no weld. The same code path as
# spatial_kawasaki_friction: the squeeze rule beside the force distributor
# keeps every pad within c = 0.8 of its friction limit for the desired
# wrench, at least the floor 0.66 N (the static hold's 0.613 N plus 8 %:
# at 0.65 N the plant's first step took the utilization to 0.806).
#
# Known arms, the object adapted (adaptive_object): the paper's variant,
# adapting the arms too (adaptive), is stopped by the guard within 0.1 s on
# the pads (a commanded torque of 2.2e3 N m at 80 ms; not analysed), where
# the weld holds it.
name: kawasaki_friction
duration: 3.0
trajectory:
  type: circle
  radius: 0.015
  period: 3.0
  revolutions: 1
plant:
  contact_model: hydroelastic
  discrete_contact_approximation: sap
controller:
  type: kawasaki
  control_period: 0.0005
  squeeze: {mode: rule, margin: 0.8, floor: 0.66, limit: ellipse}
  kawasaki:
    variant: adaptive_object
    arm_gain: [500.0, 500.0, 5.0]
    rho: 100.0
    object_adaptation_gain: [0.01, 0.001]
    arm_adaptation_gain: 0.001
    object_gain: [3.0, 3.0, 0.03]
    force_gain: [0.001, 0.001, 0.1]
    force_integral_gain: [1.0, 1.0, 10.0]
    force_filter_time_constant: 0.005
arms:
  - name: arm_a
    grasp: {position: [-0.015, 0.0], kind: friction, pad: {size: 0.016, thickness: 0.005, resolution_hint: 0.004}}
  - name: arm_b
    model: package://coop/arms/arm_b.sdf
    base: [0.12, 0.0]
    grasp: {position: [0.015, 0.0], angle: 3.141592653589793, kind: friction, pad: {size: 0.016, thickness: 0.005, resolution_hint: 0.004}}
