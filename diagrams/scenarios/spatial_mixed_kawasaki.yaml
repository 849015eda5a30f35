# Two different arms carry the spatial reference scenario's 2 kg box (issue
# 17: arms as data, a scenario that touches no module): a UR10 (1.3 m reach,
# 10 kg payload) and a UR3 (0.5 m reach, 3 kg payload), both from the
# installed example-robot-data, around spatial_kawasaki's path (the box
# centre on a 50 mm circle in x-z, 4 s a revolution with a minimum-jerk
# phase, 3 revolutions, the yaw 0.2 sin(phi)) under Kawasaki et al.'s
# adaptive_object (K 4). Each arm's controller has its own arm's model only:
# its arm kind's Pinocchio kinematics and regressor, from its own URDF.
#
# Bases (a search over distance and height, the desired path checked for
# reach, limits and conditioning at every 10 ms): the UR10 stands back,
# 0.85 m from the box's centre, on the floor (start cond J 5.7, smallest
# singular value along the path 0.33, least joint margin 1.2 rad); the UR3
# close, 0.5 m away, on a 0.3 m pedestal (cond 14.6, 0.12, 1.1 rad: it works
# near its reach, and a smaller arm has smaller singular values in metres).
# Grasps as spatial_kawasaki's: the -y and +y faces, tool z into the box.
#
# Gains: spatial_kawasaki's, unchanged. The free-arm bound that file quotes,
# h lambda_max(M_task^-1 K) = 0.29 for the UR5, is 9.5 for this UR10 and 5.5
# for this UR3: their files give the last wrist link a realistic inertia
# about its axis (5e-4 kg m^2 UR10, 9e-4 UR3; the UR5 file's 0.017). Welded to
# the box, an arm does not turn alone: with half the box's inertia added to
# its task-space inertia (our reading of the grasp) the bound is 0.70 and
# 0.66, and the run is stable and tracks as the UR5 pair does (measured).
# K_rot = 0.2, K_t = 100 would meet the free-arm bound, and is not needed.
#
# Measured (12 s; tests/test_spatial_mixed.py asserts it): position error
# RMS per revolution 0.951, 0.229, 0.050 mm; orientation error 34 urad;
# mass estimate 1.992 kg; grasp violation 1.7 um (UR10) and 1.2 um (UR3);
# V of K 39 from 4.0 to 0.0064.
name: spatial_mixed_kawasaki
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
    model: package://example-robot-data/robots/ur_description/urdf/ur10_robot.urdf
    base: [0.0, -0.85, 0.0, 0.0, 0.0, 1.5707963267948966]
    grasp: {position: [0.0, -0.15, 0.0], orientation: [1.5707963267948966, 0.0, 3.141592653589793]}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
  - name: arm_b
    model: package://example-robot-data/robots/ur_description/urdf/ur3_robot.urdf
    base: [0.0, 0.5, 0.3, 0.0, 0.0, -1.5707963267948966]
    grasp: {position: [0.0, 0.15, 0.0], orientation: [1.5707963267948966, 0.0, 0.0]}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
object:
  mass: 2.0
  size: [0.2, 0.3, 0.2]
  initial_pose: [0.0, 0.0, 0.40, 0.0, 0.0, 0.0]
