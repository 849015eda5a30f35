# A quick study that runs today: the hold controller (gravity and object-weight
# compensation) over the object's mass and the joint damping, 0.2 s each.
# 8 samples: 2 damping values (grid) x 4 masses (uniform draws).
#   coop sweep --study studies/hold_mass_damping.yaml
name: hold_mass_damping
description: Does the hold controller keep the block still over a range of masses and dampings?
kind: simulate
scenario: kawasaki_experiment
scenario_text: "{duration: 0.2, controller: {type: hold}, visualization: {record: false}}"
seed: 1
samples: 4
parameters:
  - field: controller.hold.arm_damping
    distribution: grid
    values: [0.2, 1.0]
  - field: object.mass
    distribution: uniform
    low: 0.02
    high: 0.2
metrics: [object_max_distance_from_start_m, max_grasp_violation_m]
success:
  # The block moves less than 10 um from its start.
  - metric: object_max_distance_from_start_m
    max: 1.0e-5
