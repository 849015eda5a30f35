# spatial_kawasaki held by friction alone (issue 20; docs/friction_grasp.md):
# the same two UR5s, box, path (50 mm circle in x-z, 4 s a revolution, 3
# revolutions, yaw 0.2 sin phi) and gains as spatial_kawasaki, but no weld:
# each wrist sensor carries an 80 mm compliant-hydroelastic cylinder pad
# (1 MPa, 20 mm thick, resolution hint 20 mm, mu 0.5 on pads and faces)
# pressed on a +-y face of the rigid-hydroelastic box. The gains need no
# change: the pads' normal stiffness (4.8e5 N/m) is far above the force
# loop's, so the arms see a nearly rigid grasp.
#
# controller.squeeze: f_int^d = lambda e each tick from the friction cones
# (systems/kawasaki/squeeze.py, beside the force distributor, from F_o^d and
# the object state alone): the least lambda that keeps every pad within
# c = 0.8 of its combined (ellipse) limit for the desired wrench, at least
# the floor 26 N (the static hold's 24.5 N plus 6 %: the force loop's first
# 50 ms, with the wrist readings zero until the plant's first step, and the
# loads the mass estimate, starting at zero, does not know yet; at 25 N the
# start took the utilization to 0.809).
#
# Measured (12 s, pydrake 1.51.1): largest slip 35.9 um (arm_a, a creep of
# 3 um/s, SAP's regularized friction), twist 13 urad; combined utilization
# at most 0.781 (0.778 in the first 50 ms); squeeze 26 to 28.8 N (the rule
# above the floor 37 % of the time); the cone's fixed-squeeze bound along
# the path 20.36 N. Tracking per revolution 0.951, 0.229, 0.050 mm and mass
# estimate 1.992 kg, as welded; 146 s CPU (12 ms a tick: the pads' contact
# surfaces and SAP).
name: spatial_kawasaki_friction
task_space: spatial
duration: 12.0
plant:
  time_step: 0.001
  discrete_contact_approximation: sap
  contact_model: hydroelastic
trajectory:
  type: circle
  radius: 0.05
  period: 4.0
  revolutions: 3
controller:
  type: kawasaki
  control_period: 0.001
  squeeze: {mode: rule, margin: 0.8, floor: 26.0, limit: ellipse}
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
    grasp: {position: [0.0, -0.15, 0.0], orientation: [1.5707963267948966, 0.0, 3.141592653589793], kind: friction}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
  - name: arm_b
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, 0.55, 0.0, 0.0, 0.0, -1.5707963267948966]
    grasp: {position: [0.0, 0.15, 0.0], orientation: [1.5707963267948966, 0.0, 0.0], kind: friction}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
object:
  mass: 2.0
  size: [0.2, 0.3, 0.2]
  initial_pose: [0.0, 0.0, 0.40, 0.0, 0.0, 0.0]
