"""The task space of the object and the grasp points, planar (m = 3) or spatial (m = 6).

One description, two instances (docs/conventions.md), and the one place that
knows what differs between them: code elsewhere asks the instance instead of
branching on which one it has.

- ``PLANAR``: poses r = (x, z, θ), θ about −y; twists (v_x, v_z, ω), wrenches
  (f_x, f_z, n), n the moment about −y; grasp vectors p = (p_x, p_z).
- ``SPATIAL``: poses r = (p, R); twists (v, ω), **linear first**, wrenches
  (f, n), force first, both in the world frame; grasp vectors p ∈ R³.

Each instance gives:

- its sizes (``m``, ``pose_size``, ``position_size``, ``orientation_size``,
  ``object_state_size``, ``grasp_point_size``, ``grasp_orientation_size``, ``base_size``,
  ``sigma_o_size``) and the names of its entries, for tables and figures
  (``pose_names``, ``position_names``, ``twist_names``, ``wrench_names``,
  ``object_parameter_names``);
- the object-state layout of every ``object.estimated_state`` and ``desired_state``
  port: planar (x, z, θ, ẋ, ż, θ̇); spatial (p, roll, pitch, yaw, v, ω), the
  pose vector (Drake's roll-pitch-yaw, R = R_z(yaw) R_y(pitch) R_x(roll))
  then the twist of the object frame in the world, linear first, not the
  angles' rates (``split_object_state``, ``object_state``);
- pose vectors in the world (``world_pose``, ``world_positions``,
  ``world_rotations``) and the tracking errors of a whole log at once
  (``pose_errors``: the distance of the positions and the rotation angle
  between the orientations, planar |θ^d − θ| wrapped, spatial |log(R^d Rᵀ)|);
- the grasp block W_i (K 4) and grasp matrix W = [W_1 … W_k] (K 5), with
  ṙ_i = W_iᵀ ṙ_o (K 20), d/dt(W_iᵀ) as the grasp vector turns with the
  object (the r̈_ir of K 23), and the rotation Q of a wrench into the object
  frame (the force distributor's);
- the pose error e_o = r^d − r (K 13): planar a difference with θ wrapped to
  (−π, π]; spatial (p^d − p, e_R) with e_R the rotation vector of R^d Rᵀ
  (world frame, |angle| ≤ π);
- the object model (K 6–7) with the object frame at its centre of mass:
  M_o, C_o and the regressor Y_o with
  Y_o(R, ω, ṙ_r, r̈_r) σ_o = M_o(R) r̈_r + C_o(R, ω) ṙ_r + g_o  (K 7, K 14);
  planar σ_o = (m, I), M_o = diag(m, m, I), C_o = 0; spatial
  σ_o = (m, Ixx, Iyy, Izz, Ixy, Ixz, Iyz) of the inertia tensor I_b about the
  centre of mass in the object frame (tensor entries, as Drake's
  ``RotationalInertia(Ixx, Iyy, Izz, Ixy, Ixz, Iyz)``), M_o =
  blockdiag(m I₃, I_w), I_w = R I_b Rᵀ, C_o = blockdiag(0, S(ω) I_w), which is
  Christoffel-consistent (Ṁ_o − 2C_o = −(S(ω) I_w + I_w S(ω)) is skew, K P2);
  g_o = m g e_z in the force rows, the force the arms must supply against
  gravity (−g along z; in the plane, z is the task z axis);
- for Choi's closed chain (systems/choi/), for float or AutoDiffXd and
  stacks: the parts of a pose (``frame_parts``, ``pose_parts``), the
  object's orientation through a grasp and a grasp vector turned with it
  (``orientation_from_grasp``, ``rotate``), W_i and A_i = W_i⁻ᵀ J_i with its
  rate (``grasp_blocks``, ``constraint_block``, ``constraint_block_dot``),
  the pose difference of the constraint α and of C 8's configuration error
  (``pose_residual``: planar the angle wrapped, spatial log(R R_0ᵀ)), the
  object gain matrix (``object_gain``), the carry between two poses
  (``interpolate_pose``) and the scene's object joint's coordinate order
  (``object_joint_order``);
- the one conversion to and from Drake, whose ``SpatialVelocity``,
  ``SpatialForce`` and 6 × n Jacobians store the angular part first: a fixed
  selection S (m × 6) with twist = S V_drake, wrench = S F_drake,
  J_task = S J_drake (planar: the rows of v_x, v_z and −ω_y; spatial: the two
  halves swapped). Power is preserved: wrench · twist = F_drake · V_drake for
  in-plane motion.

Poses in the spatial instance are ``(p, R)`` pairs, R a ``RotationMatrix`` or
a 3 × 3 array, or a ``RigidTransform``; ``R`` arguments accept either
rotation type. The planar instance takes r = (x, z, θ) arrays and the angle θ
wherever the spatial one takes R (R and ω are accepted and ignored where the
planar model does not depend on them). ``orientation(pose_vector)`` gives
that R argument of a pose vector in either.
"""

from coopmanip.systems.common.planar_task_space import PlanarTaskSpace
from coopmanip.systems.common.spatial_task_space import SpatialTaskSpace
from coopmanip.systems.common.task_space_base import ObjectMotion, TaskSpace

__all__ = ["PLANAR", "SPATIAL", "TASK_SPACES", "ObjectMotion", "PlanarTaskSpace", "SpatialTaskSpace", "TaskSpace"]

PLANAR = PlanarTaskSpace()
SPATIAL = SpatialTaskSpace()
# The values of a scenario's ``task_space``.
TASK_SPACES = {space.name: space for space in (PLANAR, SPATIAL)}
