"""A flat pad's friction cone: how much of it a contact wrench uses (docs/friction_grasp.md).

A pad presses a face of the object. Its frame P has its origin at the pad's
centre on the contact plane and its z axis along the inward normal n (into
the object: the wrist sensor frame of docs/conventions.md, tool z into the
box). With F = (f, τ) the wrench the pad applies to the object, f the force
and τ the moment about the pad's centre, both in the world frame, and the
normal force N = f·n, the contact holds without slip while (Coulomb's law
with the soft-finger torsional term; Murray, Li & Sastry, *A Mathematical
Introduction to Robotic Manipulation*, 1994, ch. 5, its contact models):

    tangential   u_t = ‖f − (f·n) n‖ / (μ N)      ≤ 1,
    torsional    u_τ = |τ·n| / (μ_t N)             ≤ 1,
    tilt         the centre of pressure r = (n × τ) / N inside the pad.

r follows from the moment of the normal pressure alone: the tangential
tractions lie in the plane through the centre, so their moment is along n,
and the part of τ across n is r × N n, whence n × τ = N r for r ⊥ n. A pad
with N ≤ 0 has lost contact (or would have to pull): its utilizations are
infinite.

μ_t, the torsional coefficient, is the largest |τ·n| / N the patch resists
when it turns about its centre under pressure p: μ_t = μ ∫ p ρ dA / ∫ p dA,
μ times the pressure-weighted mean distance ρ from the centre. For uniform
pressure it is μ times the mean distance of the patch:

- a disk of radius a: ∫₀ᵃ ρ · 2πρ dρ / (π a²) = 2a/3, so μ_t = 2 μ a / 3;
- a rectangle of half-sides a, b (d = √(a² + b²)): one quadrant gives
  ∫₀ᵃ∫₀ᵇ √(x² + y²) dy dx = [2abd + a³ ln((b + d)/a) + b³ ln((a + d)/b)] / 6,
  divided by its area ab; a square of side s (a = b = s/2) has the mean
  distance s (√2 + ln(1 + √2)) / 6 = 0.3826 s, so μ_t = 0.3826 μ s (the
  inscribed disk, a = s/2, gives 0.3333 μ s: the corners add 15 %).

A patch loaded in both at once resists less than either condition alone
says (its limit surface; Howe & Cutkosky, "Practical force-motion models
for sliding manipulation", IJRR 15(6), 1996, approximate it by the
ellipsoid u_t² + u_τ² ≤ 1): ``combined`` reports that measure beside the
two, and the rule that chooses the squeeze (systems/kawasaki/squeeze.py)
checks it, because measured, the two one at a time were not enough.
"""

import dataclasses as dc
import math
from typing import NamedTuple

import numpy as np


def mean_distance_rectangle(half_x, half_y):
    """The mean distance from the centre of a rectangle of half-sides
    ``half_x``, ``half_y`` (module docstring)."""
    a, b = float(half_x), float(half_y)
    if a <= 0 or b <= 0:
        raise ValueError(f"a rectangle needs positive half-sides, not ({half_x}, {half_y})")
    d = math.hypot(a, b)
    quadrant = (2 * a * b * d + a**3 * math.log((b + d) / a) + b**3 * math.log((a + d) / b)) / 6.0
    return quadrant / (a * b)


@dc.dataclass(frozen=True)
class DiskPad:
    """A disk pad of ``radius`` (m), uniform pressure: μ_t = 2 μ a / 3."""

    radius: float

    def __post_init__(self):
        if not self.radius > 0:
            raise ValueError(f"a disk pad needs a positive radius, not {self.radius}")

    @property
    def mean_distance(self):
        return 2.0 * self.radius / 3.0

    def torsional_coefficient(self, mu):
        """μ_t = 2 μ a / 3."""
        return mu * self.mean_distance

    def cop_ratio(self, r_P):
        """|r| / a for centres of pressure r_P (..., 2 or 3) in the pad frame:
        below 1 inside the pad."""
        r = np.asarray(r_P, dtype=float)
        return np.hypot(r[..., 0], r[..., 1]) / self.radius

    def cop_bound(self, m_P):
        """The smallest N with the centre of pressure m_P / N (the in-plane
        n × τ in the pad frame, ..., 2 or 3) inside c = 1 of the pad: ‖m‖ / a."""
        m = np.asarray(m_P, dtype=float)
        return np.hypot(m[..., 0], m[..., 1]) / self.radius


@dc.dataclass(frozen=True)
class RectanglePad:
    """A rectangular pad of half-sides ``half_x``, ``half_y`` (m) along the
    pad frame's x and y, uniform pressure (module docstring)."""

    half_x: float
    half_y: float

    def __post_init__(self):
        mean_distance_rectangle(self.half_x, self.half_y)

    @property
    def mean_distance(self):
        return mean_distance_rectangle(self.half_x, self.half_y)

    def torsional_coefficient(self, mu):
        """μ_t = μ × the mean distance of the rectangle."""
        return mu * self.mean_distance

    def cop_ratio(self, r_P):
        """max(|r_x| / a, |r_y| / b) for centres of pressure r_P (..., 2 or 3)
        in the pad frame: below 1 inside the pad."""
        r = np.asarray(r_P, dtype=float)
        return np.maximum(np.abs(r[..., 0]) / self.half_x, np.abs(r[..., 1]) / self.half_y)

    def cop_bound(self, m_P):
        """The smallest N with the centre of pressure m_P / N inside the pad
        (``DiskPad.cop_bound``): max(|m_x| / a, |m_y| / b)."""
        m = np.asarray(m_P, dtype=float)
        return np.maximum(np.abs(m[..., 0]) / self.half_x, np.abs(m[..., 1]) / self.half_y)


class Utilization(NamedTuple):
    """One pad's use of its friction cone (module docstring), per sample."""

    # N = f·n (N); ≤ 0 means no contact.
    normal: np.ndarray
    # u_t = ‖f_t‖ / (μ N).
    tangential: np.ndarray
    # u_τ = |τ·n| / (μ_t N).
    torsional: np.ndarray
    # √(u_t² + u_τ²), the ellipsoidal limit surface (module docstring).
    combined: np.ndarray
    # r in the pad frame (..., 2): x and y of the centre of pressure (m).
    cop: np.ndarray
    # The pad's cop_ratio of r (< 1 inside), or NaN without a pad shape.
    cop_ratio: np.ndarray


def utilization(f, tau, R_WP, *, mu, mu_t, pad=None):
    """The friction utilization of a pad from its contact wrench (module docstring).

    Broadcasts over leading axes: a log of N samples passes (N, 3) arrays.

    Args:
        f: force the pad applies to the object (..., 3), world frame.
        tau: moment about the pad's centre (..., 3), world frame.
        R_WP: the pad frame's rotation (..., 3, 3); its z column is n.
        mu: the friction coefficient μ (> 0).
        mu_t: the torsional coefficient μ_t (m, > 0).
        pad: a DiskPad or RectanglePad for the centre-of-pressure check, or None.

    Returns:
        Utilization.
    """
    if not (mu > 0 and mu_t > 0):
        raise ValueError(f"mu and mu_t must be positive, not {mu}, {mu_t}")
    f = np.asarray(f, dtype=float)
    tau = np.asarray(tau, dtype=float)
    R = np.asarray(R_WP, dtype=float)
    n = R[..., :, 2]
    N = np.sum(f * n, axis=-1)
    f_t = f - N[..., None] * n
    tau_n = np.sum(tau * n, axis=-1)
    # The moment across n in the pad frame: (n × τ)_P = e_z × τ_P.
    tau_P = np.einsum("...ji,...j->...i", R, tau)
    m_P = np.stack([-tau_P[..., 1], tau_P[..., 0]], axis=-1)
    contact = N > 0
    N_safe = np.where(contact, N, 1.0)
    u_t = np.where(contact, np.linalg.norm(f_t, axis=-1) / (mu * N_safe), np.inf)
    u_tau = np.where(contact, np.abs(tau_n) / (mu_t * N_safe), np.inf)
    cop = np.where(contact[..., None], m_P / N_safe[..., None], np.nan)
    ratio = pad.cop_ratio(cop) if pad is not None else np.full(N.shape, np.nan)
    return Utilization(normal=N, tangential=u_t, torsional=u_tau, combined=np.hypot(u_t, u_tau),
                       cop=cop, cop_ratio=ratio)


def shift_moment(tau_A, f, p_A, p_B):
    """The moment about B of a wrench (f, τ_A about A): τ_B = τ_A + (p_A − p_B) × f.

    Drake reports a hydroelastic contact's force at the centroid of its
    contact surface; the utilization takes it about the pad's centre.
    """
    lever = np.asarray(p_A, dtype=float) - np.asarray(p_B, dtype=float)
    return np.asarray(tau_A, dtype=float) + np.cross(lever, np.asarray(f, dtype=float))
