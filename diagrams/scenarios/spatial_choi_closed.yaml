# Choi's dynamic decoupling (C 8-12) on the spatial closed chain: two UR5
# arms hold the 2 kg box (the set-up of spatial_hold, docs/scenarios.md) and
# carry it once round the spatial reference scenario's path (docs/scenarios.md), the 50 mm circle in the x-z plane with
# the yaw 0.2 sin(phi), with the arm-arm decoupling of C 10-11.
# Gains (systems/choi/controller.py), chosen from the reduced loop
# M_eff z'' + D_o z' + K_o z = 0 (M_eff = N^T M N at the start: 9.7 to 22 kg
# along x, y, z; 1.17, 0.048 and 1.38 kg m^2 about x, y, z, the y axis
# through both grasps being the wrists' last joints): every mode near
# 7-10 rad/s with damping ratios 0.6-0.8, so that h |lambda| stays below
# 0.02 at h = 1 ms and the sampled loop is what the continuous analysis
# says. The arm gains cancel on the manifold (the arm-arm decoupling);
# they are those of spatial_choi_open.
name: spatial_choi_closed
task_space: spatial
duration: 4.0
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
trajectory:
  type: circle
  radius: 0.05
  period: 4.0
  revolutions: 1
controller:
  type: choi
  control_period: 0.001
  choi:
    mode: closed
    decoupling: arm_arm
    arm_damping: [6.0, 13.0, 5.0, 1.5, 1.5, 0.1]
    arm_stiffness: [40.0, 80.0, 30.0, 9.0, 9.0, 0.6]
    object_damping: [150.0, 150.0, 150.0, 12.0, 0.5, 12.0]
    object_stiffness: [1000.0, 1000.0, 1000.0, 60.0, 2.5, 60.0]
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
