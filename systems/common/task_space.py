"""The task space of the object and the grasp points, planar (m = 3) or spatial (m = 6).

One description, two instances (docs/conventions.md):

- ``PLANAR``: poses r = (x, z, θ), θ about −y; twists (v_x, v_z, ω), wrenches
  (f_x, f_z, n), n the moment about −y; grasp vectors p = (p_x, p_z).
- ``SPATIAL``: poses r = (p, R); twists (v, ω), **linear first**, wrenches
  (f, n), force first, both in the world frame; grasp vectors p ∈ R³.

Each instance gives what the schemes of K and C need of the task space:

- the grasp block W_i (K 4) and grasp matrix W = [W_1 … W_k] (K 5), with
  ṙ_i = W_iᵀ ṙ_o (K 20), and d/dt(W_iᵀ) as the grasp vector turns with the
  object (the r̈_ir of K 23);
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
planar model does not depend on them).
"""

import math
from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity

from coopmanip.systems.common import grasp, object_model
from coopmanip.systems.common.object_model import STANDARD_GRAVITY

# Below this angle the rotation vector uses the series of θ / sin θ: the
# direct quotient loses digits as both go to zero.
_SMALL_ANGLE = 1e-6
# Past this angle sin θ fixes the axis worse (error ~ eps / sin θ) than the
# symmetric part R + Rᵀ does (error ~ eps / (1 − cos θ)): the axis is read there.
_LARGE_ANGLE = 0.75 * np.pi


def hat(a):
    """S(a) = â, the 3 × 3 matrix with â b = a × b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def rotation_matrix(R):
    """The 3 × 3 array of a RotationMatrix, a RigidTransform's rotation, or an array."""
    if isinstance(R, RotationMatrix):
        return R.matrix()
    if isinstance(R, RigidTransform):
        return R.rotation().matrix()
    return np.asarray(R, dtype=float).reshape(3, 3)


def rotation_vector(R):
    """log(R): axis times angle of the rotation R, angle in [0, π].

    Pure numpy, accurate to a few eps everywhere: near 0 by the series of
    θ / sin θ, past 3π/4 with the axis from the symmetric part,
    R + Rᵀ = 2 cos θ I + 2 (1 − cos θ) a aᵀ, and its sign from the skew part.
    """
    R = rotation_matrix(R)
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # sin θ · a
    s = np.linalg.norm(w)
    c = 0.5 * (np.trace(R) - 1.0)
    theta = np.arctan2(s, c)
    if theta < _SMALL_ANGLE:
        return w * (1.0 + theta * theta / 6.0)
    if theta < _LARGE_ANGLE:
        return w * (theta / s)
    B = 0.5 * (R + R.T) - c * np.eye(3)  # (1 − cos θ) a aᵀ
    j = int(np.argmax(np.diag(B)))
    axis = B[:, j] / np.sqrt(B[j, j] * (1.0 - c))
    axis /= np.linalg.norm(axis)
    if axis @ w < 0:
        axis = -axis
    return theta * axis


def _coefficients(x):
    """The 6 coefficients (angular first) of a Drake spatial vector or array."""
    if isinstance(x, (SpatialVelocity, SpatialForce)):
        return x.get_coeffs()
    return np.asarray(x, dtype=float).reshape(6)


class _TaskSpace:
    """What the two instances share: the Drake conversion through S and the grasp matrix."""

    name = ""
    m = 0
    # S, m x 6: twist = S V_drake (Drake's (ω, v)), J_task = S J_drake.
    _S = np.zeros((0, 6))

    def __repr__(self):
        return f"{self.name.upper()}"

    @property
    def selection(self):
        """S (m × 6): task twist = S (ω, v) of Drake; a copy."""
        return self._S.copy()

    def grasp_block(self, p_oc):
        """W_i (K 4) for the grasp vector p_oc (m × m)."""
        p = np.asarray(p_oc, dtype=float)
        if p.shape != (self._grasp_dim,):
            raise ValueError(f"{self.name}: p_oc must have {self._grasp_dim} entries, not shape {p.shape}")
        return grasp.grasp_block(p)

    def grasp_matrix(self, p_ocs):
        """W = [W_1 … W_k] (K 5), m × mk."""
        return np.hstack([self.grasp_block(p) for p in p_ocs])

    def select(self, J6):
        """The task Jacobian from a Drake Jacobian (6 × n, rows (ω, v), in the world)."""
        return self._S @ np.asarray(J6, dtype=float)

    def from_drake_spatial_velocity(self, V):
        """The task twist of a Drake ``SpatialVelocity`` (or its 6 coefficients), in the world."""
        return self._S @ _coefficients(V)

    def to_drake_spatial_velocity(self, twist):
        """The Drake ``SpatialVelocity`` of a task twist (planar: zero out of the plane)."""
        return SpatialVelocity(self._S.T @ np.asarray(twist, dtype=float))

    def from_drake_spatial_force(self, F):
        """The task wrench of a Drake ``SpatialForce`` (or its 6 coefficients), in the world."""
        return self._S @ _coefficients(F)

    def to_drake_spatial_force(self, wrench):
        """The Drake ``SpatialForce`` of a task wrench."""
        return SpatialForce(self._S.T @ np.asarray(wrench, dtype=float))


class PlanarTaskSpace(_TaskSpace):
    """The x–z plane: m = 3, r = (x, z, θ), θ about −y (docs/conventions.md)."""

    name = "planar"
    m = 3
    _grasp_dim = 2
    # (v_x, v_z, ω) = (v_x, v_z, −ω_y) of Drake's (ω_x, ω_y, ω_z, v_x, v_y, v_z).
    _S = np.array([[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 0, 1], [0, -1, 0, 0, 0, 0]], dtype=float)
    sigma_o_size = 2

    def grasp_vector(self, R, p_object):
        """p_oci = R(θ) p_oci^O (R is the angle θ)."""
        return grasp.rotate_planar(float(R), p_object)

    def grasp_block_dot(self, p_oc, omega):
        """d/dt W_i as p_oc turns with the object at rate ω: ṗ = ω (−p_z, p_x)."""
        p = np.asarray(p_oc, dtype=float)
        Wd = np.zeros((3, 3))
        Wd[2, 0], Wd[2, 1] = -omega * p[0], -omega * p[1]
        return Wd

    def pose_error(self, r_desired, r):
        """r^d − r with the angle wrapped to (−π, π] (K 13)."""
        e = np.asarray(r_desired, dtype=float) - np.asarray(r, dtype=float)
        e[2] = np.pi - np.mod(np.pi - e[2], 2 * np.pi)
        return e

    def from_drake_pose(self, X):
        """(x, z, θ) of a RigidTransform in the x–z plane."""
        R, p = X.rotation().matrix(), X.translation()
        return np.array([p[0], p[2], np.arctan2(R[2, 0], R[0, 0])])

    def to_drake_pose(self, r):
        """The RigidTransform of (x, z, θ): rotation by θ about −y."""
        return RigidTransform(RotationMatrix.MakeYRotation(-float(r[2])), [r[0], 0.0, r[1]])

    def object_mass_matrix(self, sigma_o, R=None):
        """M_o = diag(m, m, I) (K 6)."""
        return object_model.object_mass_matrix(sigma_o)

    def object_coriolis(self, sigma_o, R=None, omega=None):
        """C_o = 0 in the plane."""
        return np.zeros((3, 3))

    def object_gravity(self, sigma_o, gravity=STANDARD_GRAVITY):
        """g_o = (0, m g, 0)."""
        return np.array([0.0, sigma_o[0] * gravity, 0.0])

    def object_regressor(self, R, omega, rd_r, rdd_r, gravity=STANDARD_GRAVITY):
        """Y_o (3 × 2) with Y_o σ_o = M_o r̈_r + g_o (K 7, K 14); depends on r̈_r alone."""
        return object_model.object_regressor(rdd_r, gravity)


class SpatialTaskSpace(_TaskSpace):
    """3-D: m = 6, r = (p, R), twists (v, ω) and wrenches (f, n) in the world."""

    name = "spatial"
    m = 6
    _grasp_dim = 3
    _S = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
    sigma_o_size = 7

    def grasp_vector(self, R, p_object):
        """p_oci = R_o p_oci^O."""
        return rotation_matrix(R) @ np.asarray(p_object, dtype=float)

    def grasp_block_dot(self, p_oc, omega):
        """d/dt W_i = [[0, 0], [S(ω × p), 0]] as p_oc turns with the object at ω."""
        Wd = np.zeros((6, 6))
        Wd[3:, :3] = hat(np.cross(omega, p_oc))
        return Wd

    @staticmethod
    def _split(pose):
        if isinstance(pose, RigidTransform):
            return pose.translation(), pose.rotation().matrix()
        p, R = pose
        return np.asarray(p, dtype=float), rotation_matrix(R)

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


def _inertia_columns(b):
    """L(b) (3 × 6) with I_b b = L(b) (Ixx, Iyy, Izz, Ixy, Ixz, Iyz)."""
    x, y, z = b
    return np.array([[x, 0, 0, y, z, 0], [0, y, 0, x, 0, z], [0, 0, z, 0, x, y]], dtype=float)


PLANAR = PlanarTaskSpace()
SPATIAL = SpatialTaskSpace()


class ObjectMotion(NamedTuple):
    """One object state read through its task space."""

    pose: object  # planar r (3,); spatial (p, R)
    twist: np.ndarray  # (v, ω), m entries
    R: object  # planar θ; spatial R (3 × 3)
    omega: object  # planar θ̇; spatial ω (3,)


def object_state_size(task_space):
    """Entries of an object state: 6 planar, 12 spatial (module docstring)."""
    return 6 if task_space is PLANAR else 12


def rpy_to_rotation(rpy):
    """R = R_z(yaw) R_y(pitch) R_x(roll) of (roll, pitch, yaw), Drake's RollPitchYaw convention."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def rotation_to_rpy(R):
    """(roll, pitch, yaw) of R (3 × 3), pitch in [−π/2, π/2] (Drake's RollPitchYaw)."""
    return RollPitchYaw(RotationMatrix(np.asarray(R, dtype=float))).vector()


def object_state_vector(task_space, pose, twist):
    """The object state of a pose and twist (the inverse of split_object_state):
    planar pose r (3); spatial (p, R) or a RigidTransform."""
    if task_space is PLANAR:
        return np.concatenate([pose, twist])
    if isinstance(pose, RigidTransform):
        p, R = pose.translation(), pose.rotation().matrix()
    else:
        p, R = pose
    return np.concatenate([p, rotation_to_rpy(rotation_matrix(R)), twist])


def split_object_state(task_space, x):
    """The ObjectMotion of an object state in the layout of ``task_space``.

    Raises:
        ValueError: x does not have object_state_size(task_space) entries.
    """
    x = np.asarray(x, dtype=float)
    if x.shape != (object_state_size(task_space),):
        raise ValueError(f"{task_space}: an object state has {object_state_size(task_space)} entries, "
                         f"not shape {x.shape}")
    if task_space is PLANAR:
        return ObjectMotion(pose=x[:3], twist=x[3:], R=float(x[2]), omega=float(x[5]))
    R = rpy_to_rotation(x[3:6])
    return ObjectMotion(pose=(x[:3], R), twist=x[6:], R=R, omega=x[9:])
