"""The spatial task space: 3-D, m = 6, r = (p, R), twists (v, ω) and wrenches (f, n) in the world.

systems/common/task_space.py says what a task space owns; this module gives
the answers in space (docs/conventions.md, the spatial case).
"""

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix, matmul

from coopmanip.systems.common import grasp, spatial_reference_kernel
from coopmanip.systems.common.object_model import STANDARD_GRAVITY
from coopmanip.systems.common.rotations import (
    X_from_vector,
    cross,
    hat,
    left_jacobian_inverse,
    pose_vector,
    rotation_angles,
    rotation_log,
    rotation_matrix,
    rotation_to_rpy,
    rotation_vector,
    rpy_matrix,
)
from coopmanip.systems.common.task_space_base import ObjectMotion, TaskSpace


class SpatialTaskSpace(TaskSpace):
    """3-D: m = 6, r = (p, R), twists (v, ω) and wrenches (f, n) in the world."""

    name = "spatial"
    m = 6
    pose_size = 6
    position_size = 3
    orientation_size = 3
    # A grasp's orientation: roll, pitch, yaw (arms[i].grasp.orientation).
    grasp_orientation_size = 3
    grasp_point_size = 3
    # An arm's base: (x, y, z, roll, pitch, yaw) of its base link.
    base_size = 6
    sigma_o_size = 7
    pose_names = ("x", "y", "z", "roll", "pitch", "yaw")
    twist_names = ("v_x", "v_y", "v_z", "w_x", "w_y", "w_z")
    wrench_names = ("f_x", "f_y", "f_z", "n_x", "n_y", "n_z")
    object_parameter_names = ("mass_kg", "Ixx_kg_m2", "Iyy_kg_m2", "Izz_kg_m2", "Ixy_kg_m2", "Ixz_kg_m2",
                              "Iyz_kg_m2")
    _S = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
    # The scene's object joint (an RpyFloatingJoint: positions (rpy, p),
    # velocities (ω, v)) in the object-state order (p, rpy) and (v, ω).
    object_joint_order = (3, 4, 5, 0, 1, 2)

    def _motion(self, x):
        R = rpy_matrix(x[3:6])
        return ObjectMotion(pose=(x[:3], R), twist=x[6:], R=R, omega=x[9:])

    def object_state(self, pose, twist):
        """The object state of a pose (p, R) or RigidTransform and a twist
        (the inverse of ``split_object_state``)."""
        p, R = self._split(pose)
        return np.concatenate([p, rotation_to_rpy(R), twist])

    def orientation(self, pose_vector):
        """The R argument of a pose vector: R (3 × 3) of its roll-pitch-yaw."""
        return rpy_matrix(np.asarray(pose_vector, dtype=float)[3:6])

    def world_positions(self, poses):
        """(…, 3) positions of pose vectors (…, 6)."""
        return np.asarray(poses, dtype=float)[..., :3]

    def world_rotations(self, poses):
        """(…, 3, 3) rotations of pose vectors."""
        return rpy_matrix(np.asarray(poses, dtype=float)[..., 3:6])

    def _angle_errors(self, desired, actual):
        R_d, R = self.world_rotations(desired), self.world_rotations(actual)
        return rotation_angles(R_d @ np.swapaxes(R, -1, -2))

    def grasp_vector(self, R, p_object):
        """p_oci = R_o p_oci^O."""
        return rotation_matrix(R) @ np.asarray(p_object, dtype=float)

    def _grasp_block(self, p):
        return grasp.spatial_grasp_block(p)

    def grasp_block_dot(self, p_oc, omega):
        """d/dt W_i = [[0, 0], [S(ω × p), 0]] as p_oc turns with the object at ω."""
        Wd = np.zeros((6, 6))
        Wd[3:, :3] = hat(np.cross(omega, p_oc))
        return Wd

    def grasp_twist(self, p_oc, twist):
        """W_iᵀ (v, ω) = (v − p × ω, ω), on Python floats (the control tick's:
        numpy's cross costs tens of microseconds a call)."""
        px, py, pz = _floats(p_oc)
        vx, vy, vz, wx, wy, wz = _floats(twist)
        return np.array([vx - (py * wz - pz * wy), vy - (pz * wx - px * wz), vz - (px * wy - py * wx), wx, wy, wz])

    def grasp_twist_rate(self, p_oc, omega, twist):
        """(d/dt W_iᵀ) (v, w) = (−(ω × p) × w, 0), p_oc turning at ω (Python floats)."""
        px, py, pz = _floats(p_oc)
        ox, oy, oz = _floats(omega)
        _, _, _, wx, wy, wz = _floats(twist)
        ux, uy, uz = oy * pz - oz * py, oz * px - ox * pz, ox * py - oy * px  # ω × p
        return np.array([-(uy * wz - uz * wy), -(uz * wx - ux * wz), -(ux * wy - uy * wx), 0.0, 0.0, 0.0])

    def wrench_rotation(self, R):
        """Q = blockdiag(R, R): a wrench of the object frame in the world."""
        Q = np.zeros((6, 6))
        Q[:3, :3] = Q[3:, 3:] = rotation_matrix(R)
        return Q

    def wrench_rotations(self, poses):
        """Q of every pose vector (…, 6, 6)."""
        R = self.world_rotations(poses)
        Q = np.zeros(R.shape[:-2] + (6, 6))
        Q[..., :3, :3] = Q[..., 3:, 3:] = R
        return Q

    @staticmethod
    def _split(pose):
        if isinstance(pose, RigidTransform):
            return pose.translation(), pose.rotation().matrix()
        p, R = pose
        return np.asarray(p, dtype=float), rotation_matrix(R)

    def object_reference_motion(self, measured, desired, desired_acceleration, rho):
        """(e_o, ṙ_or, r̈_or): e_o of K 13, ṙ_or = ṙ^d + ρ e_o, and r̈_or =
        r̈^d + ρ ė_o with the exact rate of the orientation error: for
        e_R = log(E), E = R_d R_oᵀ, Ė Eᵀ = S(ω_d − E ω_o), so
        ė_R = J_l⁻¹(e_R) (ω_d − E ω_o), J_l the left Jacobian of SO(3); then
        r̈_or = d/dt ṙ_or along the measured motion and the error equation
        K 33 (and V̇ of K 36) hold with no extra term, for |e_R| < π.

        Compiled (spatial_reference_kernel.py); ``numpy_object_reference_motion``
        is the same in numpy, the form the kernel is tested against."""
        return spatial_reference_kernel.reference_motion(
            measured.pose[0], measured.R, measured.twist, desired.pose[0], desired.R, desired.twist,
            desired_acceleration, rho)

    def numpy_object_reference_motion(self, measured, desired, desired_acceleration, rho):
        """``object_reference_motion`` in numpy (rotations.py's log and J_l⁻¹)."""
        e_o = self.pose_error(desired.pose, measured.pose)
        rate = desired.twist - measured.twist
        E = desired.R @ measured.R.T
        rate[3:] = left_jacobian_inverse(e_o[3:]) @ (desired.twist[3:] - E @ measured.twist[3:])
        rd_or = desired.twist + rho * e_o
        rdd_or = np.asarray(desired_acceleration, dtype=float) + rho * rate
        return e_o, rd_or, rdd_or

    def pose_error(self, r_desired, r):
        """(p^d − p, e_R), e_R the rotation vector of R^d Rᵀ in the world (K 13)."""
        p_d, R_d = self._split(r_desired)
        p, R = self._split(r)
        return np.concatenate([p_d - p, rotation_vector(R_d @ R.T)])

    def from_drake_pose(self, X):
        """(p, R) of a RigidTransform, R as a 3 × 3 array."""
        return X.translation().copy(), X.rotation().matrix()

    def to_drake_pose(self, r):
        p, R = self._split(r)
        return RigidTransform(RotationMatrix(R), p)

    def object_parameters(self, mass, inertia):
        """σ_o = (m, Ixx, Iyy, Izz, Ixy, Ixz, Iyz) of a body of ``mass`` and
        inertia tensor ``inertia`` (3 × 3 about its centre of mass, object frame)."""
        I = np.asarray(inertia, dtype=float)
        return np.array([float(mass), I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])

    @staticmethod
    def inertia_tensor(sigma_o):
        """I_b (3 × 3) of σ_o = (m, Ixx, Iyy, Izz, Ixy, Ixz, Iyz)."""
        _, xx, yy, zz, xy, xz, yz = sigma_o
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])

    def object_mass_matrix(self, sigma_o, R):
        """M_o = blockdiag(m I₃, R I_b Rᵀ) (K 6)."""
        R = rotation_matrix(R)
        M = np.zeros((6, 6))
        M[:3, :3] = sigma_o[0] * np.eye(3)
        M[3:, 3:] = R @ self.inertia_tensor(sigma_o) @ R.T
        return M

    def object_mass_matrices(self, sigma_o, poses):
        """M_o at every pose vector: (N, 6, 6)."""
        R = self.world_rotations(poses)
        M = np.zeros((len(R), 6, 6))
        M[:, :3, :3] = sigma_o[0] * np.eye(3)
        M[:, 3:, 3:] = R @ self.inertia_tensor(sigma_o) @ np.swapaxes(R, -1, -2)
        return M

    def object_coriolis(self, sigma_o, R, omega):
        """C_o = blockdiag(0, S(ω) I_w), I_w = R I_b Rᵀ (K 6, Christoffel-consistent)."""
        R = rotation_matrix(R)
        C = np.zeros((6, 6))
        C[3:, 3:] = hat(omega) @ R @ self.inertia_tensor(sigma_o) @ R.T
        return C

    def object_gravity(self, sigma_o, gravity=STANDARD_GRAVITY):
        """g_o = (0, 0, m g, 0, 0, 0)."""
        return np.array([0.0, 0.0, sigma_o[0] * gravity, 0.0, 0.0, 0.0])

    def object_regressor(self, R, omega, rd_r, rdd_r, gravity=STANDARD_GRAVITY):
        """Y_o (6 × 7) with Y_o σ_o = M_o(R) r̈_r + C_o(R, ω) ṙ_r + g_o (K 7, K 14).

        Force rows: m (v̇_r + g e_z). Moment rows: I_w ω̇_r + ω × (I_w ω_r) with
        I_w a = R I_b (Rᵀ a) and I_b b = L(b) (Ixx, Iyy, Izz, Ixy, Ixz, Iyz).
        At ṙ_r = ṙ (ω_r = ω) this is Newton–Euler about the centre of mass.
        """
        R = rotation_matrix(R)
        rd_r = np.asarray(rd_r, dtype=float)
        rdd_r = np.asarray(rdd_r, dtype=float)
        Y = np.zeros((6, 7))
        Y[:3, 0] = rdd_r[:3]
        Y[2, 0] += gravity
        RL_acc = R @ _inertia_columns(R.T @ rdd_r[3:])
        RL_vel = R @ _inertia_columns(R.T @ rd_r[3:])
        Y[3:, 1:] = RL_acc + hat(omega) @ RL_vel
        return Y

    # --- Choi's closed chain: T-generic (float or AutoDiffXd) and stacks ------

    def frame_parts(self, X):
        """(position p, orientation R (3 × 3)) of a RigidTransform."""
        return self.from_drake_pose(X)

    def pose_parts(self, poses):
        """(positions (…, 3), orientations R (…, 3, 3)) of pose vectors (…, 6)."""
        poses = np.asarray(poses)
        return poses[..., :3], rpy_matrix(poses[..., 3:6])

    def orientation_from_grasp(self, R_WG, R_OG):
        """The object's orientation from a grasp frame's: R_WO = R_WG R_OGᵀ."""
        return R_WG @ np.asarray(R_OG).T

    def rotate(self, R, p):
        """R p of a grasp vector p (3) at the orientations R (…, 3, 3)."""
        return R @ p

    def grasp_blocks(self, p):
        """W_i = [[I, 0], [S(p), I]] (K 4) of grasp vectors p (…, 3)."""
        p = np.asarray(p)
        if p.ndim == 1 and p.dtype != object:
            return grasp.spatial_grasp_block(p)
        S = hat(p)
        eye = np.broadcast_to(np.eye(3), S.shape) + 0.0 * S
        zero = 0.0 * S
        return np.concatenate([np.concatenate([eye, zero], axis=-1), np.concatenate([S, eye], axis=-1)], axis=-2)

    def constraint_block(self, J, p):
        """A_i = W_i⁻ᵀ J_i = (J_v + p × J_ω, J_ω) (C 4): W_i⁻ᵀ = [[I, S(p)], [0, I]]
        maps the grasp frame's twist to the object's, v_o = v_c + p × ω."""
        return np.concatenate([J[..., :3, :] + hat(p) @ J[..., 3:, :], J[..., 3:, :]], axis=-2)

    def constraint_block_dot(self, J, Jdot, p, v):
        """Ȧ_i = (W_i⁻ᵀ)˙ J_i + W_i⁻ᵀ J̇_i along the joint rates v, with ṗ = ω × p,
        ω = J_ω v the grasp frame's (and the object's) angular velocity."""
        w = (J[..., 3:, :] @ np.asarray(v)[..., None])[..., 0]
        top = Jdot[..., :3, :] + hat(p) @ Jdot[..., 3:, :] + hat(cross(w, p)) @ J[..., 3:, :]
        return np.concatenate([top, Jdot[..., 3:, :]], axis=-2)

    def pose_residual(self, position, orientation, poses):
        """(p − p_0, log(R R_0ᵀ)) of a pose given by its parts against pose vectors
        (…, 6): the constraint α of C 4 and the configuration error of C 8 (the
        rotation vector in the world, whose rate at zero is ω − ω_0)."""
        poses = np.asarray(poses)
        R0_T = np.swapaxes(rpy_matrix(poses[..., 3:6]), -1, -2)
        return np.concatenate([position - poses[..., :3], rotation_log(_matmul(orientation, R0_T))], axis=-1)

    def object_gain(self, poses, gain):
        """The m × m gain matrix of a task-space gain (6 entries) at pose vectors
        (…, 6): blockdiag(diag(force rows), R diag(moment rows) Rᵀ), the moment
        rows about the object's own axes (R its orientation), so that a stiff
        axis stays with the object as it turns."""
        k = np.asarray(gain, dtype=float)
        poses = np.asarray(poses)
        R = rpy_matrix(poses[..., 3:6])
        R_T = np.swapaxes(R, -1, -2)
        rotational = _matmul(R * k[3:][..., None, :], R_T)
        if poses.shape == (6,) and rotational.dtype != object:
            # One float state (the control tick): the same numbers, filled in
            # place of the broadcasts and concatenations.
            out = np.zeros((6, 6))
            out[:3, :3] = np.diag(k[:3]) + 0.0
            out[3:, 3:] = rotational
            return out
        zero = np.zeros(rotational.shape, dtype=rotational.dtype)
        translational = np.broadcast_to(np.diag(k[:3]), rotational.shape) + zero
        return np.concatenate([np.concatenate([translational, zero], axis=-1),
                               np.concatenate([zero, rotational], axis=-1)], axis=-2)

    def interpolate_pose(self, start, goal, s):
        """The pose a fraction s of the way from ``start`` to ``goal`` (pose
        vectors): p along the line, R(s) = exp(s S(e)) R_0, e = log(R_goal R_0ᵀ)."""
        X0, Xg = X_from_vector(start), X_from_vector(goal)
        e = rotation_vector(Xg.rotation().matrix() @ X0.rotation().matrix().T)
        angle = np.linalg.norm(e)
        turn = RotationMatrix(AngleAxis(s * angle, e / angle)) if angle > 0 else RotationMatrix()
        dp = Xg.translation() - X0.translation()
        return pose_vector(RigidTransform(turn @ X0.rotation(), X0.translation() + s * dp))

    def interpolation_twist(self, start, goal):
        """d/ds of ``interpolate_pose`` as a twist (v, omega) in the world: (p_goal − p_0, e), the same
        all along (the turn is about the fixed world axis e)."""
        X0, Xg = X_from_vector(start), X_from_vector(goal)
        e = rotation_vector(Xg.rotation().matrix() @ X0.rotation().matrix().T)
        return np.concatenate([Xg.translation() - X0.translation(), e])


def _matmul(A, B):
    """A @ B; for a 3 × 3 AutoDiffXd product Drake's matmul (in C++)."""
    if A.dtype == object and A.ndim == 2:
        return matmul(A, B)
    return A @ B


def _floats(a):
    return a.tolist() if isinstance(a, np.ndarray) else [float(x) for x in a]


def _inertia_columns(b):
    """L(b) (3 × 6) with I_b b = L(b) (Ixx, Iyy, Izz, Ixy, Ixz, Iyz)."""
    x, y, z = b
    return np.array([[x, 0, 0, y, z, 0], [0, y, 0, x, 0, z], [0, 0, z, 0, x, y]], dtype=float)
