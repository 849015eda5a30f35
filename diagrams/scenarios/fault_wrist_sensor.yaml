# Faults: the paper's experiment (kawasaki_experiment) for two
# revolutions while arm_a's wrist force/torque sensor fails three ways:
# it reads zero for 0.3 s, spikes three times, then sticks at its last value
# for 0.3 s. arm_a's own monitor (faults.detection) sees each and falls back
# to the sensorless reference with its force integral held; arm_b, which
# reads nothing of arm_a, carries on. The summary's `faults` entry says
# when each fault was seen and what the object and the grasp did.
name: fault_wrist_sensor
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
    - {signal: wrench, kind: dropout, arm: arm_a, start: 1.0, duration: 0.3}
    # Spikes of 2 N on both forces, at three seeded ticks in [2.5, 3.0) s.
    - {signal: wrench, kind: spike, arm: arm_a, start: 2.5, duration: 0.5, size: [2.0, 2.0, 0.0], count: 3}
    - {signal: wrench, kind: stuck, arm: arm_a, start: 4.0, duration: 0.3}
