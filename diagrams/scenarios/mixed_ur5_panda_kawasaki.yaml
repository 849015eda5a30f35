# Kawasaki, Ramli & Ito's scheme on a square and a redundant arm together
# (issue 18, docs/redundant_arms.md): a UR5 (6 joints, n = m: K 25-29 as
# they are) and a Franka Panda (7 joints: the redundant law of
# systems/kawasaki/redundancy.py) carry the 2 kg box of spatial_kawasaki
# around its path (50 mm circle in x-z, 4 s per revolution, 3 revolutions,
# yaw 0.2 sin(phi)). Each arm reads only its own state, wrist sensor and
# model; nothing in the wiring compares the two.
# arm_a: spatial_kawasaki's UR5 (base on the floor at (0, -0.55, 0), turned
# +90 deg about z). arm_b: panda_kawasaki's arm_b (a 0.4 m pedestal at
# (0, 0.6), turned -90 deg). Gains: panda_kawasaki's (spatial_kawasaki's for
# the task); the self-motion gains are the Panda's alone (the UR5 has no
# self-motion, so "all" would skip it; it is named here).
# Measured: README and docs/redundant_arms.md (examples/redundant_arms.py).
name: mixed_ur5_panda_kawasaki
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
    null_space_damping: {arm_b: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]}
    posture_gain: 20.0
    posture_margin: 0.3
    posture_barrier: 5.0
    null_space_projector: dynamically_consistent
arms:
  - name: arm_a
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, -0.55, 0.0, 0.0, 0.0, 1.5707963267948966]
    grasp: {position: [0.0, -0.15, 0.0], orientation: [1.5707963267948966, 0.0, 3.141592653589793]}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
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
