# spatial_kawasaki with a third UR5 gripping the top face of the box from
# above (k = 3, the same wiring and gains: the distributor's W is 6 x 18):
# each arm carries a third of the weight at the start.
name: spatial_kawasaki_three_arms
task_space: spatial
duration: 12.0
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
trajectory:
  type: circle
  radius: 0.05
  period: 4.0
  revolutions: 3
controller:
  type: kawasaki
  control_period: 0.001
  kawasaki:
    variant: adaptive_object
    arm_gain: [500.0, 500.0, 500.0, 5.0, 5.0, 5.0]
    rho: 100.0
    object_gain: [100.0, 100.0, 100.0, 1.0, 1.0, 1.0]
    object_adaptation_gain: [0.5, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
    arm_adaptation_gain: 0.001
    force_gain: [0.0001, 0.0001, 0.0001, 0.005, 0.005, 0.005]
    force_integral_gain: [0.02, 0.02, 0.02, 1.0, 1.0, 1.0]
    force_filter_time_constant: 0.02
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
  # The third UR5 stands on +x, turned to face the box (pi about z), and
  # grips the top face from above: tool z along -z of the box (roll pi),
  # tool x along -y (yaw pi/2), which keeps wrist 3 near zero (-0.24 rad).
  - name: arm_c
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.45, 0.0, 0.0, 0.0, 0.0, 3.141592653589793]
    grasp: {position: [0.0, 0.0, 0.1], orientation: [3.141592653589793, 0.0, 1.5707963267948966]}
    ik_guess: [0.0, -1.5, 1.5, -1.57, -1.57, 0.0]
object:
  mass: 2.0
  size: [0.2, 0.3, 0.2]
  initial_pose: [0.0, 0.0, 0.40, 0.0, 0.0, 0.0]
visualization:
  record: false
