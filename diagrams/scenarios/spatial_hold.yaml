# The spatial set-up of docs/scenarios.md (spatial reference scenario): two
# UR5 arms hold a 2 kg box still with the hold controller (gravity
# compensation from each arm's own Pinocchio regressor, the W+ share of the
# box's weight, K 17 with F_o^d = g_o, and a joint spring-damper about the
# start). Arm A's base at (0, -0.55, 0) is turned +90 deg about z, arm B's at
# (0, +0.55, 0) -90 deg, both facing the box; each grasps a +-y face with its
# tool z axis into the box. The start joint angles come from the inverse
# kinematics of the grasp frames (elbow up).
name: spatial_hold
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
  - name: arm_a
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, -0.55, 0.0, 0.0, 0.0, 1.5707963267948966]
    # Tool z along +y (into the box), tool x along -x.
    grasp: {position: [0.0, -0.15, 0.0], orientation: [1.5707963267948966, 0.0, 3.141592653589793]}
    # Elbow up: shoulder lift -1 rad raises the upper arm, elbow 1.5 rad bends the
    # forearm down, wrist 1 -0.5 and wrist 2 pi/2 turn the tool z axis sideways.
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
  - name: arm_b
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, 0.55, 0.0, 0.0, 0.0, -1.5707963267948966]
    # Tool z along -y (into the box), tool x along +x.
    grasp: {position: [0.0, 0.15, 0.0], orientation: [1.5707963267948966, 0.0, 0.0]}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
object:
  mass: 2.0
  size: [0.2, 0.3, 0.2]
  initial_pose: [0.0, 0.0, 0.40, 0.0, 0.0, 0.0]
