"""Rotations and angles: the one home of S(a), log(R), roll-pitch-yaw and angle wrapping.

Conventions (docs/conventions.md):

- S(a) = â, the skew matrix with â b = a × b;
- log(R): the rotation vector, axis times angle, angle in [0, π];
- roll-pitch-yaw as Drake's ``RollPitchYaw``: R = R_z(yaw) R_y(pitch) R_x(roll);
- an angle wrapped into (−π, π];
- a spatial pose vector (x, y, z, roll, pitch, yaw).

Every function takes float numpy arrays; those the closed chain's
linearization needs (``cross``, ``hat``, ``rpy_matrix``, ``rotation_log``,
``wrap_angle``) also take AutoDiffXd ones (numpy ``object`` arrays) and stacks
(leading axes), so the stability analysis evaluates grids in one pass. Single
float arguments take a path on Python floats where the control tick calls
them (a numpy call on a 3-vector costs about a microsecond).
"""

import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

# Below this angle the rotation vector uses the series of θ / sin θ: the
# direct quotient loses digits (and an AutoDiffXd its derivative) as both go
# to zero.
SMALL_ANGLE = 1e-6
# Past this angle sin θ fixes the axis worse (error ~ eps / sin θ) than the
# symmetric part R + Rᵀ does (error ~ eps / (1 − cos θ)): the axis is read there.
LARGE_ANGLE = 0.75 * np.pi
# Below this angle the coefficient of S(φ)² in J_l⁻¹ is its series
# 1/12 + θ²/720 + θ⁴/30240 (next term θ⁶/1209600 < 1e-18): the closed form
# cancels two 1/θ² terms there.
SERIES_ANGLE = 1e-2


def wrap_angle(angle):
    """``angle`` wrapped into (−π, π], elementwise (float or AutoDiffXd).

    An angle already in (−π, π] is returned as it is, to the last bit: the
    small errors of a tracking loop must not lose their low digits to a
    subtraction from π.
    """
    if type(angle) is float and -math.pi < angle <= math.pi:  # one angle inside (the control tick)
        return np.float64(angle)
    a = np.asarray(angle)
    if a.dtype == object:
        turns = np.array([math.floor((math.pi - v.value()) / (2 * math.pi)) for v in a.ravel()]).reshape(a.shape)
        return a + 2 * math.pi * turns
    inside = (a > -np.pi) & (a <= np.pi)
    if a.dtype == np.float64 and inside.all():  # nothing to wrap: the same array np.where would make
        return a.copy()[()]
    return np.where(inside, a, np.pi - np.mod(np.pi - a, 2 * np.pi))[()]


def cross(a, b):
    """a × b along the last axis (float or AutoDiffXd, stacks broadcast)."""
    a, b = np.asarray(a), np.asarray(b)
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def hat(a):
    """S(a) (..., 3, 3), S(a) b = a × b (float or AutoDiffXd, stacks)."""
    a = np.asarray(a)
    if a.ndim == 1 and a.dtype != object:
        return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    zero = 0.0 * a[..., 0]
    return np.stack([np.stack([zero, -a[..., 2], a[..., 1]], axis=-1),
                     np.stack([a[..., 2], zero, -a[..., 0]], axis=-1),
                     np.stack([-a[..., 1], a[..., 0], zero], axis=-1)], axis=-2)


def rotation_matrix(R):
    """The 3 × 3 array of a RotationMatrix, a RigidTransform's rotation, or an array."""
    if isinstance(R, RotationMatrix):
        return R.matrix()
    if isinstance(R, RigidTransform):
        return R.rotation().matrix()
    return np.asarray(R, dtype=float).reshape(3, 3)


def rpy_matrix(rpy):
    """R = R_z(yaw) R_y(pitch) R_x(roll) of (..., 3) angles (float or AutoDiffXd, stacks)."""
    if isinstance(rpy, (tuple, list)) or (isinstance(rpy, np.ndarray) and rpy.shape == (3,) and rpy.dtype != object):
        # tolist: the control tick's path, a tenth of the cost of float() per entry.
        r, p, y = rpy.tolist() if isinstance(rpy, np.ndarray) else (float(v) for v in rpy)
        cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
        return np.array([
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ])
    rpy = np.asarray(rpy)
    cr, cp, cy = np.cos(rpy[..., 0]), np.cos(rpy[..., 1]), np.cos(rpy[..., 2])
    sr, sp, sy = np.sin(rpy[..., 0]), np.sin(rpy[..., 1]), np.sin(rpy[..., 2])
    rows = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def rotation_to_rpy(R):
    """(roll, pitch, yaw) of R (3 × 3), pitch in [−π/2, π/2] (Drake's RollPitchYaw)."""
    return RollPitchYaw(RotationMatrix(rotation_matrix(R))).vector()


def rotation_vector(R):
    """log(R) of one float rotation: axis times angle, angle in [0, π].

    Accurate to a few eps everywhere: near 0 by the series of θ / sin θ,
    past 3π/4 with the axis from the symmetric part,
    R + Rᵀ = 2 cos θ I + 2 (1 − cos θ) a aᵀ, and its sign from the skew part.
    """
    R = rotation_matrix(R)
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # sin θ · a
    s = np.linalg.norm(w)
    c = 0.5 * (np.trace(R) - 1.0)
    theta = np.arctan2(s, c)
    if theta < SMALL_ANGLE:
        return w * (1.0 + theta * theta / 6.0)
    if theta < LARGE_ANGLE:
        return w * (theta / s)
    B = 0.5 * (R + R.T) - c * np.eye(3)  # (1 − cos θ) a aᵀ
    j = int(np.argmax(np.diag(B)))
    axis = B[:, j] / np.sqrt(B[j, j] * (1.0 - c))
    axis /= np.linalg.norm(axis)
    if axis @ w < 0:
        axis = -axis
    return theta * axis


def rotation_log(R):
    """log(R) of (..., 3, 3) rotations, float or AutoDiffXd.

    Float: ``rotation_vector`` of each. AutoDiffXd (angles below 3π/4, what
    an error of a running controller is): w θ / sin θ with w the skew part's
    vector, the series near zero.
    """
    R = np.asarray(R)
    if R.ndim != 2:
        flat = R.reshape(-1, 3, 3)
        return np.array([rotation_log(r) for r in flat]).reshape(R.shape[:-1])
    if R.dtype != object:
        return rotation_vector(R)
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s2 = w @ w
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    s = np.sqrt(s2) if s2.value() > 0 else 0.0 * s2
    theta = np.arctan2(s, c)
    if theta.value() < SMALL_ANGLE:
        return w * (1.0 + s2 / 6.0)
    return w * (theta / s)


def rotation_angles(R):
    """|log(R)| of (..., 3, 3) float rotations: the angle in [0, π] of each.

    From the trace and the skew part (arctan2, accurate near 0 and π), with
    no per-matrix Python loop: the reports evaluate every log sample.
    """
    R = np.asarray(R, dtype=float)
    s = 0.5 * np.linalg.norm(np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                                       R[..., 1, 0] - R[..., 0, 1]], axis=-1), axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(s, c)


def left_jacobian_inverse(phi):
    """J_l⁻¹(φ) of SO(3): φ̇ = J_l⁻¹(φ) w for exp(S(φ))' exp(S(φ))ᵀ = S(w)."""
    phi = np.asarray(phi, dtype=float)
    theta = float(np.linalg.norm(phi))
    if theta < SERIES_ANGLE:
        t2 = theta * theta
        c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    else:
        half = 0.5 * theta
        c = (1.0 - half / np.tan(half)) / (theta * theta)
    P = hat(phi)
    return np.eye(3) - 0.5 * P + c * (P @ P)


def pose_vector(X):
    """(x, y, z, roll, pitch, yaw) of a RigidTransform."""
    return np.concatenate([X.translation(), RollPitchYaw(X.rotation()).vector()])


def X_from_vector(pose):
    """The RigidTransform of (x, y, z, roll, pitch, yaw)."""
    pose = np.asarray(pose, dtype=float)
    return RigidTransform(RotationMatrix(RollPitchYaw(pose[3:6])), pose[:3])
