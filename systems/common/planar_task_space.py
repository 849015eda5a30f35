"""The planar task space: the x–z plane, m = 3, r = (x, z, θ), θ about −y (docs/conventions.md).

systems/common/task_space.py says what a task space owns; this module is the
plane's answers.
"""

import functools
import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from coopmanip.systems.common import grasp
from coopmanip.systems.common.arrays import element_type, stack_last
from coopmanip.systems.common.object_model import STANDARD_GRAVITY
from coopmanip.systems.common.planar_reference_kernel import arm_reference as compiled_arm_reference
from coopmanip.systems.common.rotations import wrap_angle
from coopmanip.systems.common.task_space_base import ObjectMotion, TaskSpace


class PlanarTaskSpace(TaskSpace):
    """The x–z plane: m = 3, r = (x, z, θ), θ about −y (docs/conventions.md)."""

    name = "planar"
    m = 3
    pose_size = 3
    position_size = 2
    orientation_size = 1
    # A grasp's orientation in the plane is one angle (arms[i].grasp.angle),
    # not a roll-pitch-yaw list.
    grasp_orientation_size = 0
    grasp_point_size = 2
    # An arm's base: (x, z) of its first joint.
    base_size = 2
    sigma_o_size = 2
    pose_names = ("x", "z", "theta")
    twist_names = ("v_x", "v_z", "w")
    wrench_names = ("f_x", "f_z", "n")
    object_parameter_names = ("mass_kg", "inertia_kg_m2")
    # (v_x, v_z, ω) = (v_x, v_z, −ω_y) of Drake's (ω_x, ω_y, ω_z, v_x, v_y, v_z).
    _S = np.array([[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 0, 1], [0, -1, 0, 0, 0, 0]], dtype=float)
    # The scene's object joint (a PlanarJoint whose frames are turned so that
    # its coordinates are (x, z, θ) and (ẋ, ż, θ̇)) in the object-state order.
    object_joint_order = (0, 1, 2)
    # arm_reference_motion compiled, for the compiled law (law_kernel.square_step).
    arm_reference_kernel = staticmethod(compiled_arm_reference)

    def _motion(self, x):
        return ObjectMotion(pose=x[:3], twist=x[3:], R=float(x[2]), omega=float(x[5]))

    def object_state(self, pose, twist):
        """The object state of a pose r (3) and a twist (the inverse of ``split_object_state``)."""
        return np.concatenate([pose, twist])

    def orientation(self, pose_vector):
        """The R argument of a pose vector: the angle θ."""
        return float(pose_vector[2])

    def world_positions(self, poses):
        """(…, 3) points in the world of pose vectors (…, 3): (x, 0, z)."""
        poses = np.asarray(poses, dtype=float)
        return np.stack([poses[..., 0], np.zeros(poses.shape[:-1]), poses[..., 1]], axis=-1)

    def world_pose(self, pose_vector):
        """The RigidTransform of a pose vector: the numbers of ``world_positions``
        and ``world_rotations``, with fewer numpy calls for the one pose the
        control tick and the stability grid ask for at a time."""
        pose = np.asarray(pose_vector, dtype=float)
        if pose.shape != (3,):
            return super().world_pose(pose)
        theta = pose[..., 2]
        c, s = np.cos(theta), np.sin(theta)
        R = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
        return RigidTransform(RotationMatrix(R), np.array([pose[0], 0.0, pose[1]]))

    def frame_poses(self, pose_vectors, X_OF):
        """(N × 3) poses (x, z, φ) of a frame fixed in the object at pose
        vectors (N × 3), in one pass: p_o + R(θ) p_OF and θ + a (wrapped),
        equal to the base class's pose-by-pose composition to rounding."""
        poses = np.asarray(pose_vectors, dtype=float).reshape(-1, 3)
        x, z, a = self.from_drake_pose(X_OF)
        c, s, phi = np.cos(poses[:, 2]), np.sin(poses[:, 2]), poses[:, 2] + a
        return np.column_stack([poses[:, 0] + c * x - s * z, poses[:, 1] + s * x + c * z,
                                np.arctan2(np.sin(phi), np.cos(phi))])

    def world_rotations(self, poses):
        """(…, 3, 3) rotations of pose vectors: θ about −y."""
        theta = np.asarray(poses, dtype=float)[..., 2]
        c, s, zero, one = np.cos(theta), np.sin(theta), np.zeros(np.shape(theta)), np.ones(np.shape(theta))
        return np.stack([np.stack([c, zero, -s], axis=-1), np.stack([zero, one, zero], axis=-1),
                         np.stack([s, zero, c], axis=-1)], axis=-2)

    def _angle_errors(self, desired, actual):
        return np.abs(wrap_angle(desired[..., 2] - actual[..., 2]))

    def grasp_vector(self, R, p_object):
        """p_oci = R(θ) p_oci^O (R is the angle θ)."""
        return grasp.rotate_planar(float(R), p_object)

    def _grasp_block(self, p):
        return grasp.planar_grasp_block(p)

    def grasp_block_dot(self, p_oc, omega):
        """d/dt W_i as p_oc turns with the object at rate ω: ṗ = ω (−p_z, p_x)."""
        p = np.asarray(p_oc, dtype=float)
        Wd = np.zeros((3, 3))
        Wd[2, 0], Wd[2, 1] = -omega * p[0], -omega * p[1]
        return Wd

    def grasp_twist(self, p_oc, twist):
        """W_iᵀ (v_x, v_z, ω) = (v_x − ω p_z, v_z + ω p_x, ω), on floats (the control tick's)."""
        p_x, p_z = p_oc
        v_x, v_z, w = twist
        return np.array([v_x - w * p_z, v_z + w * p_x, w])

    def grasp_twist_rate(self, p_oc, omega, twist):
        """(d/dt W_iᵀ) (v_x, v_z, w) = w ω (−p_x, −p_z, 0), p_oc turning at ω."""
        p_x, p_z = p_oc
        w = float(twist[2]) * float(omega)
        return np.array([-w * p_x, -w * p_z, 0.0])

    def wrench_rotation(self, R):
        """Q = diag(R(θ), 1): a wrench of the object frame in the task frame."""
        c, s = math.cos(R), math.sin(R)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def wrench_rotations(self, poses):
        """Q of every pose vector (…, 3, 3)."""
        theta = np.asarray(poses, dtype=float)[..., 2]
        Q = np.zeros(np.shape(theta) + (3, 3))
        Q[..., 0, 0] = Q[..., 1, 1] = np.cos(theta)
        Q[..., 1, 0] = np.sin(theta)
        Q[..., 0, 1] = -Q[..., 1, 0]
        Q[..., 2, 2] = 1.0
        return Q

    def object_reference_motion(self, measured, desired, desired_acceleration, rho):
        """(e_o, ṙ_or, r̈_or): e_o = r^d − r (θ wrapped), ṙ_or = ṙ^d + ρ e_o
        (K 13), r̈_or = r̈^d + ρ (ṙ^d − ṙ), its rate along the measured motion.

        On Python floats: it runs several times a control tick, where a
        numpy call on a 3-vector costs about a microsecond."""
        return tuple(np.array(part) for part in _reference_floats(measured, desired, desired_acceleration, rho))

    def arm_reference_motion(self, measured, desired, desired_acceleration, p_object, rho):
        """The base class's (W_iᵀ ṙ_or, W_iᵀ r̈_or + Ẇ_iᵀ ṙ_or) in one pass on
        Python floats (it runs four times a control tick with two arms):
        p = R(θ) p^O, W_iᵀ (v_x, v_z, ω) = (v_x − ω p_z, v_z + ω p_x, ω) and
        Ẇ_iᵀ (v_x, v_z, ω) = ω θ̇ (−p_x, −p_z, 0)."""
        _, (x, z, w), (ax, az, aw) = _reference_floats(measured, desired, desired_acceleration, rho)
        theta, theta_dot = float(measured.R), float(measured.omega)
        c, s = math.cos(theta), math.sin(theta)
        p_x, p_z = p_object
        p_x, p_z = c * p_x - s * p_z, s * p_x + c * p_z
        turn = w * theta_dot
        return (np.array([x - w * p_z, z + w * p_x, w]),
                np.array([ax - aw * p_z - turn * p_x, az + aw * p_x - turn * p_z, aw]))

    def pose_error(self, r_desired, r):
        """r^d − r with the angle wrapped to (−π, π] (K 13)."""
        e = np.asarray(r_desired, dtype=float) - np.asarray(r, dtype=float)
        e[2] = wrap_angle(e[2])
        return e

    def from_drake_pose(self, X):
        """(x, z, θ) of a RigidTransform in the x–z plane."""
        R, p = X.rotation().matrix(), X.translation()
        return np.array([p[0], p[2], np.arctan2(R[2, 0], R[0, 0])])

    def to_drake_pose(self, r):
        """The RigidTransform of (x, z, θ): rotation by θ about −y."""
        return RigidTransform(RotationMatrix.MakeYRotation(-float(r[2])), [r[0], 0.0, r[1]])

    def object_parameters(self, mass, inertia):
        """σ_o = (m, I) of a body of ``mass`` and inertia tensor ``inertia``
        (3 × 3 about its centre of mass, object frame): I about the y axis,
        the axis of the plane's rotations."""
        return np.array([float(mass), float(np.asarray(inertia)[1, 1])])

    def object_mass_matrix(self, sigma_o, R=None):
        """M_o = diag(m, m, I) (K 6)."""
        m, inertia = sigma_o
        return np.diag([m, m, inertia])

    def object_mass_matrices(self, sigma_o, poses):
        """M_o at every pose (constant in the plane): (N, 3, 3)."""
        return np.broadcast_to(self.object_mass_matrix(sigma_o), (len(poses), 3, 3))

    def object_coriolis(self, sigma_o, R=None, omega=None):
        """C_o = 0 in the plane."""
        return np.zeros((3, 3))

    def object_gravity(self, sigma_o, gravity=STANDARD_GRAVITY):
        """g_o = (0, m g, 0)."""
        return np.array([0.0, sigma_o[0] * gravity, 0.0])

    def object_regressor(self, R, omega, rd_r, rdd_r, gravity=STANDARD_GRAVITY):
        """Y_o (3 × 2) with Y_o σ_o = M_o r̈_r + g_o (K 7, K 14); depends on r̈_r alone:
        [[v̇_x, 0], [v̇_z + g, 0], [0, v̇_θ]]."""
        return np.array([[rdd_r[0], 0.0], [rdd_r[1] + gravity, 0.0], [0.0, rdd_r[2]]])


    # --- Choi's closed chain: T-generic (float or AutoDiffXd) and stacks ------

    def frame_parts(self, X):
        """(position (x, z), orientation θ) of a RigidTransform in the plane."""
        r = self.from_drake_pose(X)
        return r[:2], float(r[2])

    def pose_parts(self, poses):
        """(positions (…, 2), orientations θ (…)) of pose vectors (…, 3)."""
        poses = np.asarray(poses)
        return poses[..., :2], poses[..., 2]

    def orientation_from_grasp(self, R_WG, R_OG):
        """The object's orientation from a grasp frame's, R_WO = R_WG R_OGᵀ: θ = φ − a."""
        return R_WG - R_OG

    def rotate(self, R, p):
        """R(θ) p of a grasp vector p (…, 2) at the angle θ (…)."""
        if isinstance(R, float):  # one float state (the control tick): on Python floats
            c, s = math.cos(R), math.sin(R)
            x, z = float(p[0]), float(p[1])
            return np.array([c * x - s * z, s * x + c * z])
        c, s = np.cos(R), np.sin(R)
        p = np.asarray(p)
        return stack_last([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]])

    def grasp_blocks(self, p):
        """W_i (K 4) of grasp vectors p (…, 2): [[1, 0, 0], [0, 1, 0], [−p_z, p_x, 1]]."""
        p = np.asarray(p)
        W = np.zeros(p.shape[:-1] + (3, 3), dtype=p.dtype if p.dtype == object else float)
        W[..., 0, 0] = W[..., 1, 1] = W[..., 2, 2] = 1.0
        W[..., 2, 0], W[..., 2, 1] = -p[..., 1], p[..., 0]
        return W

    def constraint_block(self, J, p):
        """A_i = W_i⁻ᵀ J_i (C 4), W_i⁻ᵀ = [[1, 0, p_z], [0, 1, −p_x], [0, 0, 1]]: the
        object twist seen through arm i is A_i q̇_i."""
        if J.ndim == 2 and J.dtype != object and p.dtype != object:  # one float state: fewer numpy calls
            return J + np.outer((p[1], -p[0], 0.0), J[2])
        A = J.copy()
        A[..., 0, :] += p[..., 1, None] * J[..., 2, :]
        A[..., 1, :] -= p[..., 0, None] * J[..., 2, :]
        return A

    def constraint_block_dot(self, J, Jdot, p, v):
        """Ȧ_i = (W_i⁻ᵀ)˙ J_i + W_i⁻ᵀ J̇_i along the joint rates v, with ṗ = ω (−p_z, p_x),
        ω = J_θ v the grasp frame's (and the object's) angular velocity."""
        if J.ndim == 2 and element_type(J, Jdot, p, v) is float:  # one float state: fewer numpy calls
            w, p_x, p_z = float(J[2] @ v), float(p[0]), float(p[1])
            return Jdot + np.array([[w * p_x, p_z], [w * p_z, -p_x], [0.0, 0.0]]) @ np.array((J[2], Jdot[2]))
        w = np.asarray((J[..., 2, :] * v).sum(axis=-1))[..., None]
        Ad = Jdot.copy()
        Ad[..., 0, :] += w * p[..., 0, None] * J[..., 2, :] + p[..., 1, None] * Jdot[..., 2, :]
        Ad[..., 1, :] += w * p[..., 1, None] * J[..., 2, :] - p[..., 0, None] * Jdot[..., 2, :]
        return Ad

    def pose_residual(self, position, orientation, poses):
        """(p − p_0, θ − θ_0 wrapped) of a pose given by its parts against pose
        vectors (…, 3): the constraint α of C 4 and the configuration error of C 8."""
        poses = np.asarray(poses)
        if isinstance(orientation, float) and poses.dtype != object and getattr(position, "dtype", None) != object:
            # One float state (the control tick): on Python floats.
            angle = float(wrap_angle(orientation - float(poses[2])))
            return np.array([position[0] - poses[0], position[1] - poses[1], angle])
        angle = wrap_angle(orientation - poses[..., 2])
        return np.concatenate([position - poses[..., :2], np.asarray(angle)[..., None]], axis=-1)

    def object_gain(self, poses, gain):
        """The m × m gain matrix of a task-space gain (3 entries): diag(gain) at every pose
        (read-only, made once per gain: the control tick asks twice)."""
        return _diagonal(tuple(gain))

    def interpolate_pose(self, start, goal, s):
        """The pose a fraction s of the way from ``start`` to ``goal``: start + s (goal − start)."""
        start = np.asarray(start, dtype=float)
        return start + s * (np.asarray(goal, dtype=float) - start)

    def interpolation_twist(self, start, goal):
        """d/ds of ``interpolate_pose`` as a twist (v_x, v_z, omega): goal − start, the same all along."""
        return np.asarray(goal, dtype=float) - np.asarray(start, dtype=float)


def _reference_floats(measured, desired, desired_acceleration, rho):
    """(e_o, ṙ_or, r̈_or) of K 13 as lists of Python floats (the planar
    ``object_reference_motion``)."""
    r, r_d = measured.pose.tolist(), desired.pose.tolist()
    v, v_d = measured.twist.tolist(), desired.twist.tolist()
    a_d = desired_acceleration.tolist() if isinstance(desired_acceleration, np.ndarray) else list(
        desired_acceleration)
    # The angle wrapped into (−π, π] as rotations.wrap_angle does, exact
    # inside (Python's float % takes the divisor's sign, as numpy's mod).
    e_theta = r_d[2] - r[2]
    if not -math.pi < e_theta <= math.pi:
        e_theta = math.pi - (math.pi - e_theta) % (2 * math.pi)
    e = [r_d[0] - r[0], r_d[1] - r[1], e_theta]
    return e, [v_d[k] + rho * e[k] for k in range(3)], [a_d[k] + rho * (v_d[k] - v[k]) for k in range(3)]


@functools.lru_cache(maxsize=64)
def _diagonal(gain):
    D = np.diag(np.asarray(gain, dtype=float))
    D.setflags(write=False)
    return D


