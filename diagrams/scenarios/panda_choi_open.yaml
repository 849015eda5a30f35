# Choi's scheme on the open chain of two Franka Pandas (C §3; issue 18,
# docs/redundant_arms.md): the grasp released (the welds off), the box in its
# fixture (its free joint locked), the arms free with the off-diagonal gains
# zero (P = M^-1, R = 0), moving by a minimum-jerk joint motion from an
# offset start to the grasp configuration of panda_choi_closed. The free arms
# have no task: their joint-space gains act whole (no row-space restriction,
# no self-motion gains). Arm gains from each joint's effective inertia at the
# grasp configuration (1 / (H^-1)_jj: 0.47, 0.75, 0.40, 0.51, 0.033, 0.030,
# 0.0066 kg m^2): stiffness about 36 of it (6 rad/s), damping about 6 of it;
# the 28 modes run from -0.675 +- 2.7j to -7.7 +- 5.7j 1/s (coop stability),
# Drake's sampled loop within 0.32 % at h = 0.5 ms.
name: panda_choi_open
task_space: spatial
duration: 2.0
plant:
  time_step: 0.0005
  discrete_contact_approximation: sap
trajectory:
  type: hold
controller:
  type: choi
  control_period: 0.0005
  choi:
    mode: open
    arm_damping: [2.8, 4.5, 2.4, 3.0, 0.2, 0.18, 0.04]
    arm_stiffness: [17.0, 27.0, 14.0, 18.0, 1.2, 1.1, 0.24]
    object_damping: [150.0, 150.0, 150.0, 12.0, 0.5, 12.0]
    object_stiffness: [1000.0, 1000.0, 1000.0, 60.0, 2.5, 60.0]
    schedule:
      approach_offset:
        arm_a: [0.2, -0.2, 0.2, 0.2, -0.2, 0.3, 0.2]
        arm_b: [-0.2, 0.2, -0.2, -0.2, 0.2, -0.3, -0.2]
      approach_time: 1.0
arms:
  - name: arm_a
    model: package://example-robot-data/robots/panda_description/urdf/panda.urdf
    tool_frame: panda_hand_tcp
    base: [0.0, -0.6, 0.4, 0.0, 0.0, 1.5707963267948966]
    grasp: {position: [0.0, -0.15, 0.0], orientation: [-0.7853981633974483, -1.5707963267948966, -0.7853981633974483]}
    ik_guess: [1.1354, 1.1763, -0.5622, -2.5636, -2.3928, 1.5837, -1.6315]
  - name: arm_b
    model: package://example-robot-data/robots/panda_description/urdf/panda.urdf
    tool_frame: panda_hand_tcp
    base: [0.0, 0.6, 0.4, 0.0, 0.0, -1.5707963267948966]
    grasp: {position: [0.0, 0.15, 0.0], orientation: [0.7853981633974483, 1.5707963267948966, -0.7853981633974483]}
    ik_guess: [-0.9448, 1.0713, 0.4817, -2.5833, 2.5087, 1.4649, 0.1812]
object:
  mass: 2.0
  size: [0.2, 0.3, 0.2]
  initial_pose: [0.0, 0.0, 0.40, 0.0, 0.0, 0.0]
