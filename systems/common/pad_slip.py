"""How far a pad has slipped on the object's face since the grasp closed (docs/friction_grasp.md).

From two poses in the world, the object's X_WO and the pad's X_WP (the pad
frame P of systems/common/friction_cone.py: origin at the pad's centre, z
along the inward normal), the pad's pose on the object is
X_OP = X_WO⁻¹ X_WP. With X_OP⁰ = (p⁰, R⁰) its value when the grasp closed,
everything is measured in the pad's initial frame P⁰, which is fixed in the
object:

    d = R⁰ᵀ (p_OP − p⁰)             the displacement of the pad's centre,
    slip = (d_x, d_y), ‖slip‖       its tangential part (slip on the face),
    d_z                             its normal part (the pad pressing in or
                                    lifting off: not slip),
    R = R⁰ᵀ R_OP                    the rotation since the closing, split as
                                    R = R_swing R_twist (twist about z):
    twist ψ = atan2(R₁₀ − R₀₁, R₀₀ + R₁₁)   the rotation about the normal
                                    (torsional slip), in (−π, π];
    tilt = atan2(‖(R₀₂, R₁₂)‖, R₂₂)  the angle the normal has turned through
                                    (the pad rocking on the face: not slip).

The twist angle is the swing–twist split's: with R's unit quaternion
(w, x, y, z), R₁₀ − R₀₁ = 4wz and R₀₀ + R₁₁ = 2(w² − z²), so ψ = 2 atan2(z, w),
the angle of the twist quaternion (w, 0, 0, z) / √(w² + z²); the swing moves
the z axis and the twist does not, so the tilt is the swing's angle.

Pure numpy on arrays of positions (..., 3) and rotation matrices (..., 3, 3):
a log's samples pass at once.
"""

from typing import NamedTuple

import numpy as np


class PadSlip(NamedTuple):
    """The slip of a pad since the grasp closed (module docstring), per sample."""

    # (d_x, d_y) in P⁰ (..., 2), metres.
    tangential: np.ndarray
    # ‖(d_x, d_y)‖ (m).
    distance: np.ndarray
    # d_z (m): positive when the pad has moved into the face.
    normal: np.ndarray
    # ψ (rad), the rotation about the normal.
    twist: np.ndarray
    # The normal's turn (rad), in [0, π].
    tilt: np.ndarray


def pad_on_object(p_WO, R_WO, p_WP, R_WP):
    """X_OP = X_WO⁻¹ X_WP as (p_OP (..., 3), R_OP (..., 3, 3))."""
    R_WO = np.asarray(R_WO, dtype=float)
    R_OW = np.swapaxes(R_WO, -1, -2)
    p_OP = np.einsum("...ij,...j->...i", R_OW, np.asarray(p_WP, dtype=float) - np.asarray(p_WO, dtype=float))
    return p_OP, R_OW @ np.asarray(R_WP, dtype=float)


def pad_slip(closed, now):
    """The slip of a pad between the grasp closing and now.

    Args:
        closed: (p_WO, R_WO, p_WP, R_WP) when the grasp closed (one sample).
        now: (p_WO, R_WO, p_WP, R_WP) now (one sample or (..., 3), (..., 3, 3)).

    Returns:
        PadSlip.
    """
    p0, R0 = pad_on_object(*closed)
    p, R = pad_on_object(*now)
    R0T = np.swapaxes(R0, -1, -2)
    d = np.einsum("...ij,...j->...i", R0T, p - p0)
    R_rel = R0T @ R
    twist = np.arctan2(R_rel[..., 1, 0] - R_rel[..., 0, 1], R_rel[..., 0, 0] + R_rel[..., 1, 1])
    tilt = np.arctan2(np.hypot(R_rel[..., 0, 2], R_rel[..., 1, 2]), R_rel[..., 2, 2])
    tangential = d[..., :2]
    return PadSlip(tangential=tangential, distance=np.linalg.norm(tangential, axis=-1), normal=d[..., 2],
                   twist=twist, tilt=tilt)
