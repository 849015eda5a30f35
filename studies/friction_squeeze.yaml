# Where a friction grasp lets go (issue 20; docs/friction_grasp.md): spatial_hold's
# two UR5s hold the 2 kg box by two 80 mm hydroelastic pads with a fixed
# squeeze, the hold controller's F_i^d = W+ g_o + lambda e, over the squeeze
# and the friction coefficient mu (pads and faces alike). The friction cone
# predicts the onset at lambda* = m g / (2 mu): 32.7, 19.62 and 9.81 N for
# mu = 0.3, 0.5, 1.0 (the table's friction_grasp.squeeze_predicted_n); the
# squeezes are 0.9 and 1.1 times each, and the ones between. The guard's
# slip stop is off, so every sample runs its 0.5 s and reports its slip.
# 18 samples (6 squeezes x 3 mu).
#   coop sweep --study studies/friction_squeeze.yaml
name: friction_squeeze
description: Does the box slip below the friction cone's squeeze m g / (2 mu) and hold above it?
kind: simulate
scenario: spatial_hold
scenario_text: |
  duration: 0.5
  visualization: {record: false}
  plant: {contact_model: hydroelastic}
  guard: {max_pad_slip: 0.0, max_pad_twist: 0.0}
  controller: {squeeze: {mode: fixed, value: 20.0}}
  arms:
    - name: arm_a
      model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
      base: [0.0, -0.55, 0.0, 0.0, 0.0, 1.5707963267948966]
      grasp: {position: [0.0, -0.15, 0.0], orientation: [1.5707963267948966, 0.0, 3.141592653589793], kind: friction}
      ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
    - name: arm_b
      model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
      base: [0.0, 0.55, 0.0, 0.0, 0.0, -1.5707963267948966]
      grasp: {position: [0.0, 0.15, 0.0], orientation: [1.5707963267948966, 0.0, 0.0], kind: friction}
      ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
seed: 1
samples: 1
parameters:
  - field: object.friction.mu_dynamic
    also: [object.friction.mu_static, "arms[0].grasp.pad.mu_static", "arms[0].grasp.pad.mu_dynamic",
           "arms[1].grasp.pad.mu_static", "arms[1].grasp.pad.mu_dynamic"]
    distribution: grid
    values: [0.3, 0.5, 1.0]
  - field: controller.squeeze.value
    distribution: grid
    values: [8.829, 10.791, 17.658, 21.582, 29.43, 35.97]
metrics: [friction_grasp.max_slip_m, friction_grasp.squeeze_predicted_n, friction_grasp.max_combined_utilization]
success:
  # The pads slip less than 1 mm on their faces (the guard's default stop).
  - metric: friction_grasp.max_slip_m
    max: 1.0e-3
