# Faults: the paper's experiment (kawasaki_experiment) for two
# revolutions with the rest of the hardware failing, one fault at a time:
# the object tracker sends no new sample for 20 ms, then each sample late by
# up to 5 ms for 0.5 s; arm_a's elbow encoder jumps by 0.01 rad for one
# sample; arm_b's second motor gives half its torque for 0.5 s. No wrist
# sensor fails: what the monitors report is what these faults do to the
# true wrist wrenches. (Longer dropouts, or a motor that gives nothing, are
# runs the divergence guard stops: `faults` in tests/test_faults.py.)
name: fault_hardware
duration: 6.0
log_period: 0.001
trajectory:
  revolutions: 2
controller:
  type: kawasaki
  kawasaki:
    variant: adaptive
sensors:
  random_seed: 7
faults:
  inject:
    - {signal: object_pose, kind: dropout, start: 0.8, duration: 0.02}
    - {signal: object_pose, kind: jitter, start: 1.5, duration: 0.5, size: [0.005]}
    - {signal: encoder, kind: glitch, arm: arm_a, joint: 2, start: 2.5, size: [0.01]}
    - {signal: actuator, kind: weak, arm: arm_b, joint: 2, start: 3.5, duration: 0.5, size: [0.5]}
