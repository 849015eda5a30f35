"""The spatial task space: 3-D, m = 6, r = (p, R), twists (v, ω) and wrenches (f, n) in the world.

systems/common/task_space.py says what a task space owns; this module gives
the answers in space (docs/conventions.md, the spatial case).
"""

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from coopmanip.systems.common import grasp
from coopmanip.systems.common.object_model import STANDARD_GRAVITY
from coopmanip.systems.common.rotations import (
    hat,
    left_jacobian_inverse,
    rotation_angles,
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
        K 33 (and V̇ of K 36) hold with no extra term, for |e_R| < π."""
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


def _floats(a):
    return a.tolist() if isinstance(a, np.ndarray) else [float(x) for x in a]


def _inertia_columns(b):
    """L(b) (3 × 6) with I_b b = L(b) (Ixx, Iyy, Izz, Ixy, Ixz, Iyz)."""
    x, y, z = b
    return np.array([[x, 0, 0, y, z, 0], [0, y, 0, x, 0, z], [0, 0, z, 0, x, y]], dtype=float)
