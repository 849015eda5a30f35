# Kawasaki, Ramli & Ito's scheme on redundant arms (issue 18,
# docs/redundant_arms.md): two Franka Panda arms (7 joints, n > m = 6) carry
# the 2 kg box of spatial_kawasaki around its path (the box centre on a 50 mm
# circle in the x-z plane, 4 s per revolution, 3 revolutions, a yaw
# 0.2 sin(phi)). Each arm runs the redundant law of
# systems/kawasaki/redundancy.py: q'_r = J^+ r'_ir + N nu,
# nu = -k_nu grad Phi (Phi: the middle of the joint ranges, a barrier from
# 0.3 rad inside each limit), tau = Y_q sigma^ + J^T (F^d - K s) -
# N-bar^T K_n s_n with N-bar from H of the arm's own model. Variant
# adaptive_object, as spatial_kawasaki: the arms' own parameters known, the
# box's sigma_o estimated from zero.
# Set-up: panda_choi_closed's (bases on 0.4 m pedestals at (0, -+0.6),
# turned +-90 deg about z; the box grasped on its -y and +y faces, tool z
# into the box; the start IK resolved toward the middle of the joint
# ranges, ik_guess the posture-optimal starts of docs/redundant_arms.md).
# Gains: spatial_kawasaki's for the task (at the start pose
# h lambda_max(Lambda^-1 K) = 0.78 and 0.80 at h = 1 ms, Lambda the task-space
# inertia (J H^-1 J^T)^-1 of each Panda, eigenvalues 0.0066 to 13 ; the UR5's
# 0.29); the self-motion's: K_n = 5 N m s/rad per joint, k_nu = 20 1/s (the
# kinematic study of docs/redundant_arms.md: the joint path then returns to
# within 0.02-0.03 rad of its start every revolution).
# Measured: README and docs/redundant_arms.md (examples/redundant_arms.py).
name: panda_kawasaki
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
    null_space_damping: {all: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]}
    posture_gain: 20.0
    posture_margin: 0.3
    posture_barrier: 5.0
    null_space_projector: dynamically_consistent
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
