# docs/adding_an_arm.md's worked example: a user's own arm (examples/my_arm.urdf)
# and a UR5 of example-robot-data hold the spatial reference scenario's 2 kg box
# still with the hold controller. Run it from the repository's folder:
#   python examples/check_arms.py --scenario-file examples/my_arms_hold.yaml
#   coop simulate --scenario-file examples/my_arms_hold.yaml
name: my_arms_hold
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
  # The user's arm: a path to its file (relative to the folder coop runs in).
  - name: mine
    model: examples/my_arm.urdf
    base: [0.0, -0.75, 0.0, 0.0, 0.0, 1.5707963267948966]
    tool_frame: tool0
    grasp: {position: [0.0, -0.15, 0.0], orientation: [1.5707963267948966, 0.0, 3.141592653589793]}
    ik_guess: [0.0, 0.3, 1.6, 0.0, -0.3, 1.57]
  - name: ur5
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, 0.55, 0.0, 0.0, 0.0, -1.5707963267948966]
    grasp: {position: [0.0, 0.15, 0.0], orientation: [1.5707963267948966, 0.0, 0.0]}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
object:
  mass: 2.0
  size: [0.2, 0.3, 0.2]
  initial_pose: [0.0, 0.0, 0.40, 0.0, 0.0, 0.0]
