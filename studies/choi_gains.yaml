# Choi's stability analysis over the object gains: for each pair on a grid,
# Choi's stability analysis (kind: stability) at the start pose: the largest real part of the
# closed-loop eigenvalues on the constraint manifold (max_real_part), and
# whether the Lyapunov sufficient condition of C 13-23 (corrected, docs/choi.md)
# certifies stability (lyapunov.certified, lambda_2 < Lambda_2).
# An analysis, not a simulation: 10 x 10 = 100 calls, about 0.2 s each.
# The object stiffness K_o (x and z entries together) crosses zero, where the
# loop loses stability; the damping D_o (x and z) spans three decades. The
# arm gains barely move the reduced loop (tried: 0.01 to 10 N m s/rad, 0.1 to
# 100 N m/rad), so they stay at the scenario's.
#   coop sweep --study studies/choi_gains.yaml
name: choi_gains
description: Where over the object gains is Choi's closed loop stable, and where does the sufficient condition certify it?
kind: stability
scenario: kawasaki_experiment
scenario_text: "{controller: {type: choi, choi: {mode: closed}}, visualization: {record: false}}"
seed: 3
samples: 1
parameters:
  - field: "controller.choi.object_stiffness[0]"
    also: ["controller.choi.object_stiffness[1]"]
    distribution: grid
    low: -250.0
    high: 2000.0
    count: 10
  - field: "controller.choi.object_damping[0]"
    also: ["controller.choi.object_damping[1]"]
    distribution: grid
    log: true
    low: 1.0
    high: 1000.0
    count: 10
metrics:
  - "results[0].max_real_part"
  - "results[0].lyapunov.lambda_2"
  - "results[0].lyapunov.Lambda_2"
success:
  # Certified by the sufficient condition (a boolean: true counts as 1).
  - metric: "results[0].lyapunov.certified"
    min: 1
