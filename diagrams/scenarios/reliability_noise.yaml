# Reliability (issue 6): the paper's experiment (kawasaki_experiment) with
# realistic sensors: noisy and biased wrist force/torque sensors, quantized
# encoders, a noisy and delayed object pose; 20 revolutions (60 s).
name: reliability_noise
duration: 60.0
# The signals every 5 ms (the controllers still run at 0.5 ms).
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
sensors:
  random_seed: 1
  # White noise, (f_x, f_z, n) in N, N, N m, every arm: about a small 6-axis
  # F/T sensor's (ATI Nano17: resolution 3 mN, 0.016 N mm).
  wrench_noise_std: {all: [0.02, 0.02, 0.0002]}
  # Bias per arm, in the task frame: a few per cent of a
  # 12 N full scale would be larger; these are a fifth of the block's weight
  # carried per arm (0.245 N).
  wrench_bias:
    arm_a: [0.05, 0.03, 0.0005]
    arm_b: [-0.02, 0.04, -0.0005]
  # 1e-4 rad: a 4096-line quadrature encoder behind a 1:16 gear.
  encoder_resolution: 0.0001
  # Object pose from an external tracker: 10 um, 0.1 mrad; 1 ms late.
  object_pose_noise_std: [1.0e-5, 1.0e-5, 1.0e-4]
  object_pose_delay: 0.001
