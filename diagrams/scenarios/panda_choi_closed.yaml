# Choi's decoupling (C 8-12) with redundant arms (issue 18, docs/redundant_arms.md):
# two Franka Panda arms (7 joints, n > m = 6) hold the 2 kg box of
# spatial_choi_closed at rest, the arm-arm decoupling of C 10-11 written for
# any block sizes. The constraint manifold has dimension
# 6 + (7 - 6) + (7 - 6) = 8: the box's motion and each arm's self-motion.
# Bases on 0.4 m pedestals at (0, -+0.6) turned +-90 deg about z (from the
# floor no posture inside the joint limits reaches this side grasp); the box
# grasped on its -y and +y faces, tool z into the box. The start IK is
# resolved toward the middle of the joint ranges (ik_guess: the
# posture-optimal starts of docs/redundant_arms.md).
# Gains: the object's those of spatial_choi_closed (they decide the object
# modes); the arm gains those of panda_choi_open (restricted to the row
# space of J_i they cancel on the manifold, as the UR5's do); the self-motion
# gains k_s = 5 N m s/rad and 20 N m/rad per joint on N_i = I - J_i^+ J_i.
# The 16 reduced modes (coop stability): object -1.99 +- 3.99j to
# -9.35 +- 2.47j, self-motion -5.27 to -16.6 1/s; Drake's sampled loop within
# 0.93 % at h = 0.5 ms (the difference grows with h: 1.9 % at 1 ms). With
# the self-motion gains zero the self-motion modes are marginal (coop
# stability finds them so).
name: panda_choi_closed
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
    mode: closed
    decoupling: arm_arm
    arm_damping: [2.8, 4.5, 2.4, 3.0, 0.2, 0.18, 0.04]
    arm_stiffness: [17.0, 27.0, 14.0, 18.0, 1.2, 1.1, 0.24]
    self_motion_damping: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
    self_motion_stiffness: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
    object_damping: [150.0, 150.0, 150.0, 12.0, 0.5, 12.0]
    object_stiffness: [1000.0, 1000.0, 1000.0, 60.0, 2.5, 60.0]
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
