"""Generalized inverses, null-space projectors and the posture objective of a redundant arm (docs/redundant_arms.md).

For a grasp-frame Jacobian J (m × n, n ≥ m, full row rank) and a symmetric
positive definite weight W (n × n):

    J_W⁺ = W⁻¹ Jᵀ (J W⁻¹ Jᵀ)⁻¹        a right inverse: J J_W⁺ = I
    N_W  = I − J_W⁺ J                  J N_W = 0, N_W² = N_W, rank n − m

- W = I: the Moore–Penrose inverse J⁺ = Jᵀ (J Jᵀ)⁻¹; N = I − J⁺J is
  symmetric (the orthogonal projector on null(J)). A torque Nᵀ τ₀ has no
  static task-space wrench: J⁺ᵀ Nᵀ = (N J⁺)ᵀ = 0.
- W = H, the arm's mass matrix: Khatib's dynamically consistent inverse
  J̄ = H⁻¹ Jᵀ Λ, Λ = (J H⁻¹ Jᵀ)⁻¹ the task-space inertia (K 8's M_i when J is
  square). A torque N̄ᵀ τ₀ produces no task-space acceleration,
  J H⁻¹ N̄ᵀ = 0, so on a rigid grasp it leaves the contact wrench as it is
  (the wrench of an arm whose grasp frame is held is Λ (J H⁻¹ (τ − h) + J̇ q̇):
  N̄ᵀ τ₀ adds Λ J H⁻¹ N̄ᵀ τ₀ = 0). The Moore–Penrose N does not have this
  property (J H⁻¹ N ≠ 0 unless H commutes with it).

The rate of the Moore–Penrose inverse along the motion (full row rank, so
J J⁺ = I and (J Jᵀ)⁻¹ = J⁺ᵀ J⁺):

    d/dt J⁺ = −J⁺ J̇ J⁺ + N J̇ᵀ J⁺ᵀ J⁺,    d/dt N = −(d/dt J⁺) J − J⁺ J̇.

For a square J: J⁺ = J⁻¹, N = 0 and d/dt J⁺ = −J⁻¹ J̇ J⁻¹, the rate K 25's
q̈_r = J⁻¹ (r̈_ir − J̇ q̇_r) contains.

Posture objective (``PostureObjective``): ν = −k_ν ∇Φ(q), the gradient
projection of Siciliano et al., *Robotics*, §3.5.1, on

    Φ(q) = ½ Σ_j w_j (q_j − q̄_j)²  +  κ Σ_j [b(q_j − l_j) + b(u_j − q_j)],
    b(d) = (δ − d)³ / (3 δ) for d < δ, else 0,

q̄ the nominal posture (by default the middle of the joint ranges, with
w_j = 1 / (u_j − l_j)²: Siciliano's distance-from-the-limits criterion),
and a barrier that starts δ inside each limit (C²: b'(δ) = b''(δ) = 0), so
the self-motion is pulled to the nominal posture and pushed off the limits.
∇²Φ is diagonal, and ν̇ = −k_ν ∇²Φ(q) q̇ along the measured motion.

Every function takes one configuration (float numpy).
"""

import dataclasses as dc

import numpy as np

# Refused below this reciprocal condition number (Frobenius) of J Jᵀ (taken
# as the square of R's, Jᵀ = Q R): cond(J)² ≳ 1e12, where the normal
# equations keep fewer than about four correct digits. The arm is then at a
# singularity, which the redundant law excludes as K A1 excludes it for a
# square J (the threshold of systems/kawasaki/terms.py's ``checked_inverse``).
MIN_RECIPROCAL_CONDITION = 1e-12


def _checked_inverse(A, what, *, squared=False):
    """A⁻¹, refused below MIN_RECIPROCAL_CONDITION (A's reciprocal condition
    number, squared if ``squared``: that of AᵀA)."""
    A_inv = None
    if np.all(np.isfinite(A)):
        try:
            A_inv = np.linalg.inv(A)
        except np.linalg.LinAlgError:
            A_inv = None
    rcond = 0.0 if A_inv is None else 1.0 / (np.linalg.norm(A) * np.linalg.norm(A_inv))
    if squared:
        rcond = rcond * rcond
    if not rcond >= MIN_RECIPROCAL_CONDITION:
        raise np.linalg.LinAlgError(
            f"{what} ({A.shape[0]} x {A.shape[0]}) is singular to working precision: reciprocal condition "
            f"number {rcond:.3g} < {MIN_RECIPROCAL_CONDITION:g} (J loses rank: a singular configuration)")
    return A_inv


def _check_jacobian(J):
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or J.shape[0] > J.shape[1]:
        raise ValueError(f"a right inverse needs an m x n Jacobian with n >= m, not shape {J.shape}")
    return J


def pseudo_inverse(J):
    """J⁺ = Jᵀ (J Jᵀ)⁻¹ (n × m), the Moore–Penrose inverse of a full-row-rank J.

    Computed as J⁺ = Q R⁻ᵀ from Jᵀ = Q R (reduced QR), so that its error grows
    with cond(J), not with cond(J Jᵀ) = cond(J)² as the normal equations'.

    Raises:
        ValueError: J has more rows than columns.
        numpy.linalg.LinAlgError: J J ᵀ is singular to working precision
            (reciprocal condition number of R squared below
            MIN_RECIPROCAL_CONDITION).
    """
    J = _check_jacobian(J)
    Q, R = np.linalg.qr(J.T)
    R_inv = _checked_inverse(R, "R of Jᵀ = Q R", squared=True)
    return Q @ R_inv.T


def weighted_pseudo_inverse(J, W):
    """J_W⁺ = W⁻¹ Jᵀ (J W⁻¹ Jᵀ)⁻¹ (n × m); with W = H the dynamically consistent J̄.

    Computed as L⁻ᵀ (J L⁻ᵀ)⁺ with W = L Lᵀ (Cholesky).

    Args:
        J: m × n, full row rank.
        W: n × n symmetric positive definite (e.g. the arm's mass matrix H(q)).
    """
    J = _check_jacobian(J)
    L = np.linalg.cholesky(np.asarray(W, dtype=float))
    J_hat = np.linalg.solve(L, J.T).T  # J L⁻ᵀ
    return np.linalg.solve(L.T, pseudo_inverse(J_hat))


def null_space_projector(J, J_inverse):
    """N = I − J_inverse J for a right inverse J_inverse of J (J N = 0)."""
    J = np.asarray(J, dtype=float)
    return np.eye(J.shape[1]) - J_inverse @ J


def pseudo_inverse_rate(J, J_dot, J_pinv):
    """d/dt J⁺ = −J⁺ J̇ J⁺ + (I − J⁺J) J̇ᵀ J⁺ᵀ J⁺ (module docstring), J⁺ = ``pseudo_inverse(J)``."""
    N = null_space_projector(J, J_pinv)
    return -J_pinv @ J_dot @ J_pinv + N @ (J_dot.T @ (J_pinv.T @ J_pinv))


def null_space_projector_rate(J, J_dot, J_pinv, J_pinv_dot):
    """d/dt (I − J⁺J) = −(d/dt J⁺) J − J⁺ J̇."""
    return -(J_pinv_dot @ J + J_pinv @ J_dot)


def task_space_inertia(J, H):
    """Λ = (J H⁻¹ Jᵀ)⁻¹ (m × m): K 8's M_i = J⁻ᵀ H J⁻¹ when J is square.

    With H = L Lᵀ and Ĵ = J L⁻ᵀ, Λ = (Ĵ Ĵᵀ)⁻¹ = Ĵ⁺ᵀ Ĵ⁺.
    """
    J = _check_jacobian(J)
    L = np.linalg.cholesky(np.asarray(H, dtype=float))
    J_hat_pinv = pseudo_inverse(np.linalg.solve(L, J.T).T)
    return J_hat_pinv.T @ J_hat_pinv


def null_space_basis(A, *, rank_tolerance=1e-10):
    """An orthonormal basis Z (n × (n − m)) of null(A), A m × n of full row rank, from the SVD.

    Raises:
        numpy.linalg.LinAlgError: A has less than full row rank (its
            smallest singular value is below ``rank_tolerance`` times its
            largest).
    """
    A = _check_jacobian(A)
    m, n = A.shape
    _, s, Vt = np.linalg.svd(A)
    if not s[-1] > rank_tolerance * s[0]:
        raise np.linalg.LinAlgError(
            f"the {m} x {n} matrix has rank < {m}: singular values {s[-1]:.3g} .. {s[0]:.3g}")
    return Vt[m:].T.copy()


@dc.dataclass(frozen=True)
class PostureObjective:
    """Φ(q) and the self-motion reference ν = −k_ν ∇Φ (module docstring).

    Attributes:
        nominal: q̄ (n), rad.
        weights: w (n), 1/rad² (Φ is then dimensionless).
        gain: k_ν (1/s): ν = −k_ν ∇Φ.
        lower, upper: the joint limits (n each), for the barrier; None: no
            barrier.
        margin: δ (rad), where the barrier starts inside each limit (0: none).
        barrier_weight: κ (1/rad²).
    """

    nominal: np.ndarray
    weights: np.ndarray
    gain: float
    lower: np.ndarray = None
    upper: np.ndarray = None
    margin: float = 0.0
    barrier_weight: float = 0.0

    def __post_init__(self):
        for name in ("nominal", "weights", "lower", "upper"):
            value = getattr(self, name)
            if value is not None:
                value = np.array(value, dtype=float)
                value.setflags(write=False)
                object.__setattr__(self, name, value)
        n = len(self.nominal)
        if self.weights.shape != (n,) or np.any(self.weights < 0) or not np.all(np.isfinite(self.weights)):
            raise ValueError(f"weights must be {n} finite numbers >= 0, not {self.weights.tolist()}")
        if not (np.isfinite(self.gain) and self.gain >= 0):
            raise ValueError(f"gain must be a finite number >= 0, not {self.gain!r}")
        if (self.lower is None) != (self.upper is None):
            raise ValueError("give both lower and upper joint limits, or neither")
        if self.lower is not None and (self.lower.shape != (n,) or self.upper.shape != (n,)
                                       or np.any(self.lower >= self.upper)):
            raise ValueError(f"lower < upper needed on each of {n} joints: {self.lower} {self.upper}")
        if self.margin < 0 or self.barrier_weight < 0:
            raise ValueError(f"margin and barrier_weight must be >= 0, not {self.margin}, {self.barrier_weight}")
        if self.barrier_weight > 0 and (self.lower is None or self.margin <= 0):
            raise ValueError("a barrier needs the joint limits and a margin > 0")

    @classmethod
    def mid_range(cls, lower, upper, *, gain, margin=0.0, barrier_weight=0.0):
        """q̄ the middle of the joint ranges, w_j = 1 / (u_j − l_j)² (Siciliano et al. §3.5.1);
        a joint without both limits has q̄_j = 0 and w_j = 0 (no pull, and no
        barrier at an infinite limit)."""
        lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        limited = np.isfinite(lower) & np.isfinite(upper)
        middle = 0.5 * (np.where(limited, lower, 0.0) + np.where(limited, upper, 0.0))
        width = np.where(limited, upper - lower, np.inf)
        return cls(nominal=middle, weights=1.0 / width**2, gain=gain,
                   lower=lower, upper=upper, margin=margin, barrier_weight=barrier_weight)

    def _barrier_terms(self, q):
        """(b, b', b'') summed per joint over both limits, derivatives in q."""
        if self.barrier_weight == 0.0:
            zero = np.zeros_like(q)
            return zero, zero, zero
        delta = self.margin
        d_lo = np.maximum(delta - (q - self.lower), 0.0)
        d_hi = np.maximum(delta - (self.upper - q), 0.0)
        value = (d_lo**3 + d_hi**3) / (3 * delta)
        slope = (-(d_lo**2) + d_hi**2) / delta
        curvature = 2 * (d_lo + d_hi) / delta
        return value, slope, curvature

    def value(self, q):
        """Φ(q)."""
        q = np.asarray(q, dtype=float)
        b, _, _ = self._barrier_terms(q)
        return 0.5 * float(self.weights @ (q - self.nominal) ** 2) + self.barrier_weight * float(b.sum())

    def gradient(self, q):
        """∇Φ(q) (n)."""
        q = np.asarray(q, dtype=float)
        _, slope, _ = self._barrier_terms(q)
        return self.weights * (q - self.nominal) + self.barrier_weight * slope

    def hessian_diagonal(self, q):
        """The diagonal of ∇²Φ(q) (Φ is separable: the rest is zero)."""
        q = np.asarray(q, dtype=float)
        _, _, curvature = self._barrier_terms(q)
        return self.weights + self.barrier_weight * curvature

    def reference(self, q, v):
        """(ν, ν̇) = (−k_ν ∇Φ(q), −k_ν ∇²Φ(q) q̇)."""
        return -self.gain * self.gradient(q), -self.gain * self.hessian_diagonal(q) * np.asarray(v, dtype=float)
