# SPEC 7.2 with Kawasaki, Ramli & Ito's scheme (issue 11): two UR5s carry the
# 2 kg box (0.2 x 0.3 x 0.2 m) with the wiring of the planar experiment
# (diagrams/controllers/kawasaki/wiring.py): the box centre on a circle of radius 50 mm in the
# x-z plane through the start, 4 s per revolution with a minimum-jerk phase,
# 3 revolutions, and a yaw 0.2 sin(phi) rad about the world z axis
# (diagrams/station/desired_motion.py). Variant adaptive_object (K 4): the arms' own
# parameters known, the box's sigma_o = (m, Ixx, Iyy, Izz, Ixy, Ixz, Iyz)
# estimated from zero. The set-up (bases, grasps, box, start by inverse
# kinematics) is spatial_hold's.
#
# Gains, tuned by the project (numbers measured on pydrake 1.51.1):
# - arm_gain K = diag(500, 500, 500, 5, 5, 5), the paper's scale: at the start
#   pose h lambda_max(M_task^-1 K) = 0.29 for both arms (h = 1 ms; M_task =
#   J^-T H J^-1 of each UR5 from its model plant, eigenvalues 0.017 to
#   10.3; cond J = 9.4), well below 1.
# - rho = 100 (the paper's).
# - force_gain Omega, force_integral_gain Psi, force_filter_time_constant:
#   the wrench loop of K 23 is what limits. Y_i sigma_i (K 25) feeds
#   M_i (Omega dF' + Psi dF) forward through r''_ir, and the UR5's task-space
#   inertia is large (up to 10 kg, 0.4 kg m^2), so a step of the wrist
#   wrench returns, through the nearly rigid grasp, as a push at the next
#   sample: the paper's planar scale (Omega = 1e-3, Psi = 1 per newton)
#   oscillates at half the sampling rate within 10 ms. Measured at the
#   start, each gain alone changed: unstable at Omega = 1e-3 (force) or
#   0.05 (moment), Psi = 0.1 or 3; stable at 3e-4, 0.02, 0.06, 2; all four
#   together stable at 1.5 times the values here, unstable at twice.
#   Psi / Omega = 200 1/s (the rate of the force error in K 27). The filter
#   tau_f = 20 ms damps the derivative term: a 10 N squeeze step is within
#   5 % in 2 ms and 1 % in 4 ms (with tau_f = 5 ms: 6 and 13 ms, a period-2
#   ringing); tracking and the mass estimate are unchanged by it.
# - object_gain K_o = diag(100 N s/m x 3, 1 N m s x 3), object_adaptation_gain
#   Gamma_o: the mass error decays as exp(-t / tau) with tau about
#   K_o / (Gamma_o,m g^2) = 2.1 s; while m^ < m the box sags by about
#   (m - m^) g / (K_o rho), under 2 mm. Gamma_o = 0.1 for the six inertia
#   entries: the yaw excites Izz, Ixz, Iyz only (Ixx, Iyy, Ixy stay at
#   zero), and even Izz is not identified (below, and the README).
# - arm_adaptation_gain Gamma_i = 0.001 (the paper's), for the adaptive
#   variant.
#
# Measured (12 s, adaptive_object, 2 kg): position error RMS per revolution
# 0.951, 0.229, 0.050 mm; orientation error 36 urad; mass estimate 1.992 kg
# (3 kg: 2.992 kg); grasp violation 0.25 um; V of K 39 from 4.0 to 0.0066,
# never growing until 6.1 s (first rise at 6.144 s).
name: spatial_kawasaki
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
object:
  mass: 2.0
  size: [0.2, 0.3, 0.2]
  initial_pose: [0.0, 0.0, 0.40, 0.0, 0.0, 0.0]
