# Choi's scheme on the spatial open chain (C §3): the grasp is released (the
# weld constraints off), the box sits in its fixture (its free joint
# locked), and the two UR5 arms move free with the off-diagonal gains zero
# (P = M^-1, R = 0) from an offset start to their grasp configuration by a
# minimum-jerk joint motion, and hold there.
# Arm gains (systems/choi/controller.py), one per joint, from the diagonal
# of the UR5's joint inertia at the grasp configuration (1.05, 2.26, 0.84,
# 0.24, 0.25, 0.017 kg m^2): stiffness about 36 H_jj (6 rad/s), damping
# about 6 H_jj (damping ratio about 0.5); on the coupled arm the 24 modes
# run from -1.5403 +- 4.0411j to -8.26 +- 5.80j 1/s (coop stability; the
# README's table, checked by tests/test_stability.py), h |lambda| < 0.011 at
# h = 1 ms, so Drake's sampled loop is within 0.8 % of the analysis.
name: spatial_choi_open
task_space: spatial
duration: 2.0
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
trajectory:
  type: hold
controller:
  type: choi
  control_period: 0.001
  choi:
    mode: open
    arm_damping: [6.0, 13.0, 5.0, 1.5, 1.5, 0.1]
    arm_stiffness: [40.0, 80.0, 30.0, 9.0, 9.0, 0.6]
    object_damping: [150.0, 150.0, 150.0, 12.0, 0.5, 12.0]
    object_stiffness: [1000.0, 1000.0, 1000.0, 60.0, 2.5, 60.0]
    schedule:
      approach_offset:
        arm_a: [0.2, -0.2, 0.2, 0.2, -0.2, 0.3]
        arm_b: [-0.2, 0.2, -0.2, -0.2, 0.2, -0.3]
      approach_time: 1.0
arms:
  - name: arm_a
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, -0.55, 0.0, 0.0, 0.0, 1.5707963267948966]
    grasp: {position: [0.0, -0.15, 0.0], orientation: [1.5707963267948966, 0.0, 3.141592653589793]}
    # Elbow up: shoulder lift -1 rad raises the upper arm, elbow 1.5 rad bends the
    # forearm down, wrist 1 -0.5 and wrist 2 pi/2 turn the tool z axis sideways.
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
  - name: arm_b
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, 0.55, 0.0, 0.0, 0.0, -1.5707963267948966]
    grasp: {position: [0.0, 0.15, 0.0], orientation: [1.5707963267948966, 0.0, 0.0]}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
object:
  mass: 2.0
  size: [0.2, 0.3, 0.2]
  initial_pose: [0.0, 0.0, 0.40, 0.0, 0.0, 0.0]
