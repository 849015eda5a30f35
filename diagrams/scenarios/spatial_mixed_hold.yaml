# Three different arms hold the spatial reference scenario's 2 kg box still
# (issue 17: arms as data, a scenario that touches no module): a UR10 on the
# -y face and a UR3 on the +y face (spatial_mixed_kawasaki's two arms, bases
# and grasps), and a UR5 gripping the top face from above as in
# spatial_kawasaki_three_arms. All three from the installed
# example-robot-data, each with the hold controller of spatial_hold: its own
# model's gravity (its arm kind's Pinocchio regressor), the W+ share of the
# box's weight (K 17 with F_o^d = g_o; a third each here, the grasp matrix
# being symmetric in force), and a joint spring-damper about the start.
#
# Measured (tests/test_spatial_mixed.py, 1 s): grasp violation 1.1 um (UR10),
# 0.7 um (UR3), 0.08 um (UR5); the box within 0.7 um of its start; the three
# wrist wrenches summing to the weight (19.62 N up, no net moment about the
# centre) to 2e-7 of it, 6.54 N each.
name: spatial_mixed_hold
task_space: spatial
duration: 2.0
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
trajectory:
  type: hold
controller:
  type: hold
  control_period: 0.001
  hold:
    arm_damping: 2.0
    arm_stiffness: 20.0
arms:
  # The UR10 (1.3 m reach) stands back, 0.85 m from the box's centre, on the floor.
  - name: arm_a
    model: package://example-robot-data/robots/ur_description/urdf/ur10_robot.urdf
    base: [0.0, -0.85, 0.0, 0.0, 0.0, 1.5707963267948966]
    grasp: {position: [0.0, -0.15, 0.0], orientation: [1.5707963267948966, 0.0, 3.141592653589793]}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
  # The UR3 (0.5 m reach) stands close, 0.5 m away, on a 0.3 m pedestal.
  - name: arm_b
    model: package://example-robot-data/robots/ur_description/urdf/ur3_robot.urdf
    base: [0.0, 0.5, 0.3, 0.0, 0.0, -1.5707963267948966]
    grasp: {position: [0.0, 0.15, 0.0], orientation: [1.5707963267948966, 0.0, 0.0]}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
  # The UR5 on +x, turned to face the box, grips the top face from above:
  # tool z along -z of the box (roll pi), tool x along -y (yaw pi/2).
  - name: arm_c
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.45, 0.0, 0.0, 0.0, 0.0, 3.141592653589793]
    grasp: {position: [0.0, 0.0, 0.1], orientation: [3.141592653589793, 0.0, 1.5707963267948966]}
    ik_guess: [0.0, -1.5, 1.5, -1.57, -1.57, 0.0]
object:
  mass: 2.0
  size: [0.2, 0.3, 0.2]
  initial_pose: [0.0, 0.0, 0.40, 0.0, 0.0, 0.0]
