# Robustness of Kawasaki et al.'s adaptive controllers to the object's mass and
# inertia: K §3 ("adaptive": arm and object parameters unknown) against K §4
# ("adaptive_object": arm parameters known), on the paper's experiment (the
# 30 mm circle, 5 revolutions, 15 s). 64 draws per variant, 128 runs.
# The nominal block is 0.05 kg and 7.5e-6 kg m^2; the draws span 1x to 4x the
# mass and, independently, 1/3x to 4/3x the inertia (log-uniform). The
# block's out-of-plane moments follow from its size and mass, so an in-plane
# inertia above 2.17e-4 m^2 times the mass is no rigid body's (Drake warns):
# 1.08e-5 at the lightest mass.
# On this 2-core machine a run took about 3 s of wall time per simulated
# second with 2 workers busy, so some 45 s a run and 50 minutes in all.
#   coop sweep --study studies/kawasaki_mass_inertia.yaml
name: kawasaki_mass_inertia
description: >
  Tracking error, mass estimate and grasp over unknown object mass and inertia,
  for the adaptive (K §3) and adaptive_object (K §4) variants.
kind: simulate
scenario: kawasaki_experiment
scenario_text: "{controller: {type: kawasaki}, visualization: {record: false}}"
seed: 20260207
samples: 64
parameters:
  - field: controller.kawasaki.variant
    distribution: grid
    values: [adaptive, adaptive_object]
  - field: object.mass
    distribution: uniform
    low: 0.05
    high: 0.2
  - field: object.inertia
    distribution: uniform
    log: true
    low: 2.5e-6
    high: 1.0e-5
metrics:
  - object_position_error_rms_per_cycle_m[-1]
  - object_mass_estimate_kg
  - max_grasp_violation_m
success:
  # Last revolution tracked to 1 mm RMS, and the grasp held to 0.1 mm.
  - metric: object_position_error_rms_per_cycle_m[-1]
    max: 1.0e-3
  - metric: max_grasp_violation_m
    max: 1.0e-4
