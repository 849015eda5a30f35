"""Kawasaki et al.'s arm law for a redundant arm, n > m (K 25–29 extended; docs/redundant_arms.md).

The paper inverts a square J (K 25–26, A1). For n > m joints on an
m-dimensional task the reference joint motion takes the Moore–Penrose
inverse J⁺ with a self-motion term (Slotine & Li, *Applied Nonlinear
Control*, §9.3; Siciliano et al., *Robotics*, §3.5), and the torque law
controls the self-motion with a joint-space damping on the null-space part of
the sliding variable. ṙ_ir, r̈_ir are K 23 as they are (systems/kawasaki/terms.py,
``arm_reference_terms``); N = I − J⁺J (systems/arms/null_space.py):

    q̇_r = J⁺ ṙ_ir + N ν
    q̈_r = J⁺ r̈_ir + (d/dt J⁺) ṙ_ir + Ṅ ν + N ν̇      (the exact rate of q̇_r)
    s_q = q̇ − q̇_r,   s_i = J s_q = J q̇ − ṙ_ir          (J N = 0, J J⁺ = I)
    s_n = N_W s_q,   N_W = I − J_W⁺ J
    τ   = Y_q(q, q̇, q̇_r, q̈_r) σ̂ + Jᵀ (F_i^d − K_i s_i) − N_Wᵀ K_n s_n
    σ̂'  = −Γ_i Y_qᵀ s_q

ν is the posture reference (``PostureObjective.reference``, ν = −k_ν ∇Φ) or
zero; K_n = diag(K_null) ≥ 0; W the weight of the null-space torque: None
for the Moore–Penrose N (the torque then has no static task-space wrench), or
the arm's mass matrix H(q) (Khatib's dynamically consistent N̄: the torque
produces no task-space acceleration, so on a rigid grasp no change of the
contact wrench). The adaptation must use the whole joint-space s_q: its
null-space part meets Y_q Δσ in V̇ too.

Arm part of K 35 (docs/redundant_arms.md), with Λ = (J H⁻¹ Jᵀ)⁻¹ and
N̄ = I − J̄ J, s_q = J̄ s_i + N̄ s_q splitting H-orthogonally:

    ½ s_qᵀ H s_q = ½ s_iᵀ Λ s_i + ½ (N̄ s_q)ᵀ H (N̄ s_q),
    V̇ = −s_oᵀ K_o s_o − Σ_i [s_iᵀ K_i s_i + s_nᵀ K_n s_n + s_qᵀ D s_q] − ΔFᵀ Ω ΔF

(D the true viscous friction the regressor's viscous column leaves as a
residue, as today). For n = m: J⁺ = J⁻¹, N = N_W = 0, s_q = J⁻¹ s_i,
q̈_r = J⁻¹(r̈_ir − J̇ q̇_r), τ = Y_q σ̂ + Jᵀ(F_i^d − K_i s_i),
σ̂' = −Γ Y_qᵀ J⁻¹ s_i and ½ s_qᵀ H s_q = ½ s_iᵀ J⁻ᵀ H J⁻¹ s_i: exactly
``terms.adaptive_law_terms`` and K 35 (tests/test_redundant_kawasaki.py, on
the UR5, to rounding).

Torque limits (back-calculation as systems/hardware/fault_handling.py says):
the law is τ = Y_q σ̂ + Jᵀ F_i^d − K_q s_q with K_q = Jᵀ K_i J + N_Wᵀ K_n N_W,
so the delivered sat(τ) is the law at s̃_q = s_q + K_q⁺ (τ − sat(τ)), and K 28
adapts on s̃_q. For n = m, K_q⁻¹ = J⁻¹ K_i⁻¹ J⁻ᵀ and s̃_q = J⁻¹ s̃_i: today's
rule. The undelivered task-space wrench is K_i J (s̃_q − s_q) (J⁻ᵀ (τ − sat τ)
for n = m).
"""

import dataclasses as dc
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from coopmanip.systems.arms import null_space as ns

# K_q's pseudo-inverse drops eigenvalues below this fraction of its largest:
# with K_n = 0 the n − m null-space eigenvalues are rounding (~1e-13 of the
# largest), the smallest task one K_min σ_min(J)² (≳ 1e-6 of the largest for
# the gains and arms here: 5 against 500 N m/rad, σ_min/σ_max ≳ 0.03).
_STIFFNESS_RCOND = 1e-9


class RedundantAdaptiveLaw(NamedTuple):
    """The redundant K 26–29 at one instant (module docstring); the first
    three fields mean what ``terms.AdaptiveLaw``'s do."""

    s: np.ndarray  # s_i = J q̇ − ṙ_ir (m)
    tau: np.ndarray  # τ (n)
    adaptation_rate: np.ndarray  # −Γ Y_qᵀ s_q (of s̃_q when clipped)
    s_q: np.ndarray  # q̇ − q̇_r (n)
    s_null: np.ndarray  # N_W s_q (n)
    qd_r: np.ndarray
    qdd_r: np.ndarray
    undelivered: object = None  # K_i J (s̃_q − s_q), or None (nothing clipped)


def joint_reference(J, J_dot, reference, nu=None, nu_dot=None):
    """(q̇_r, q̈_r, J⁺, N) of the module docstring.

    Args:
        J, J_dot: the grasp frame's Jacobian and its rate (m × n).
        reference: ``terms.ArmReference`` (ṙ_ir, r̈_ir).
        nu, nu_dot: the self-motion reference and its rate (n each), or None
            (zero).
    """
    J = np.asarray(J, dtype=float)
    J_dot = np.asarray(J_dot, dtype=float)
    J_pinv = ns.pseudo_inverse(J)
    N = ns.null_space_projector(J, J_pinv)
    J_pinv_dot = ns.pseudo_inverse_rate(J, J_dot, J_pinv)
    qd_r = J_pinv @ reference.rd_r
    qdd_r = J_pinv @ reference.rdd_r + J_pinv_dot @ reference.rd_r
    if nu is not None:
        N_dot = ns.null_space_projector_rate(J, J_dot, J_pinv, J_pinv_dot)
        qd_r = qd_r + N @ nu
        qdd_r = qdd_r + N_dot @ nu + N @ nu_dot
    return qd_r, qdd_r, J_pinv, N


@dc.dataclass(frozen=True)
class SelfMotionGains:
    """What one arm's law needs beyond K 26–29 for its self-motion (module docstring).

    Attributes:
        damping: K_n (n), N m s/rad, ≥ 0 (zeros: no null-space torque).
        posture: a ``null_space.PostureObjective`` (ν = −k_ν ∇Φ), or None (ν = 0).
        mass_matrix: q ↦ H(q) of the arm's own model, for the dynamically
            consistent N̄; None: the Moore–Penrose N.

    Raises:
        ValueError: a damping entry negative or not finite, or a posture of
            another number of joints.
    """

    damping: np.ndarray
    posture: ns.PostureObjective = None
    mass_matrix: Callable = None

    def __post_init__(self):
        damping = np.array(self.damping, dtype=float)
        if damping.ndim != 1 or not np.all(np.isfinite(damping)) or np.any(damping < 0):
            raise ValueError(f"SelfMotionGains.damping must be finite numbers >= 0, one per joint, "
                             f"not {self.damping!r}")
        damping.flags.writeable = False
        object.__setattr__(self, "damping", damping)
        if self.posture is not None and len(self.posture.nominal) != len(damping):
            raise ValueError(f"the posture has {len(self.posture.nominal)} joints, the damping {len(damping)}")

    @property
    def num_joints(self):
        return len(self.damping)

    def law(self, kinematics, regressor, q, v, reference, F_d, sigma, *, K, Gamma, torque_limit=None,
            jacobians=None):
        """``redundant_adaptive_law`` with these gains (H evaluated at q)."""
        H = None if self.mass_matrix is None else self.mass_matrix(q)
        return redundant_adaptive_law(kinematics, regressor, q, v, reference, F_d, sigma, K=K, Gamma=Gamma,
                                      K_null=self.damping, posture=self.posture, mass_matrix=H,
                                      torque_limit=torque_limit, jacobians=jacobians)


def redundant_adaptive_law(kinematics, regressor, q, v, reference, F_d, sigma, *, K, Gamma, K_null=0.0,
                           posture=None, mass_matrix=None, torque_limit=None, jacobians=None):
    """K 25–29 for one arm with n ≥ m joints at one instant (module docstring).

    Args:
        kinematics: has ``jacobian(q)`` and ``jacobian_dot(q, v)`` (m × n,
            twists linear first in the world), e.g. PinocchioArmKinematics.
        regressor: has ``joint_regressor(q, v, v_r, a_r)`` (n × p).
        q, v: joint positions and velocities.
        reference: ``terms.ArmReference`` (ṙ_ir, r̈_ir of K 23).
        F_d: F_i^d.  sigma: σ̂_i.
        K: diagonal of K_i (m).  Gamma: the scalar of Γ_i.
        K_null: K_n, the null-space damping (scalar or n), ≥ 0.
        posture: a ``null_space.PostureObjective`` (ν = −k_ν ∇Φ), or None (ν = 0).
        mass_matrix: H(q) of the arm's own model for the dynamically
            consistent N̄, or None for the Moore–Penrose N.
        torque_limit: the joints' limits (inf: none), or None.
        jacobians: (J, J̇) at (q, v) when the caller has them (the
            controller keeps them once per plant sample), or None.
    """
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    if jacobians is None:
        jacobians = kinematics.jacobian(q), kinematics.jacobian_dot(q, v)
    J, J_dot = (np.asarray(M, dtype=float) for M in jacobians[:2])
    nu, nu_dot = (None, None) if posture is None else posture.reference(q, v)
    qd_r, qdd_r, _, N = joint_reference(J, J_dot, reference, nu, nu_dot)
    N_W = N if mass_matrix is None else ns.null_space_projector(J, ns.weighted_pseudo_inverse(J, mass_matrix))
    s_q = v - qd_r
    s = J @ v - reference.rd_r
    s_null = N_W @ s_q
    K = np.asarray(K, dtype=float)
    K_null = np.broadcast_to(np.asarray(K_null, dtype=float), v.shape)
    Y_q = regressor.joint_regressor(q, v, qd_r, qdd_r)
    tau = Y_q @ sigma + J.T @ (F_d - K * s) - N_W.T @ (K_null * s_null)
    law = RedundantAdaptiveLaw(s=s, tau=tau, adaptation_rate=-Gamma * (Y_q.T @ s_q), s_q=s_q, s_null=s_null,
                               qd_r=qd_r, qdd_r=qdd_r)
    if torque_limit is None:
        return law
    limit = np.asarray(torque_limit, dtype=float)
    excess = tau - np.clip(tau, -limit, limit)
    if not excess.any():
        return law
    K_q = J.T @ (K[:, None] * J) + N_W.T @ (K_null[:, None] * N_W)
    ds_q = np.linalg.pinv(K_q, rcond=_STIFFNESS_RCOND, hermitian=True) @ excess
    return law._replace(adaptation_rate=-Gamma * (Y_q.T @ (s_q + ds_q)), undelivered=K * (J @ ds_q))


def arm_lyapunov_parts(H, J, s_q):
    """(½ s_iᵀ Λ s_i, ½ s_nᵀ H s_n) with s_i = J s_q, s_n = N̄ s_q (module
    docstring); their sum is ½ s_qᵀ H s_q, the arm's part of V (K 35 with its
    null-space part). H: the true mass matrix (the monitor's, not the
    controller's)."""
    H = np.asarray(H, dtype=float)
    s_q = np.asarray(s_q, dtype=float)
    s = J @ s_q
    J_bar = ns.weighted_pseudo_inverse(J, H)
    s_n = s_q - J_bar @ s
    return 0.5 * float(s @ ns.task_space_inertia(J, H) @ s), 0.5 * float(s_n @ H @ s_n)


def arm_dissipation(law, *, K, K_null, viscous=None):
    """s_iᵀ K_i s_i + s_nᵀ K_n s_n (+ s_qᵀ D s_q): one arm's share of −V̇."""
    K_null = np.broadcast_to(np.asarray(K_null, dtype=float), law.s_null.shape)
    D = float(law.s @ (np.asarray(K) * law.s) + law.s_null @ (K_null * law.s_null))
    if viscous is not None:
        D += float(law.s_q @ (np.asarray(viscous) * law.s_q))
    return D


def self_motion_distance(J, q, nominal):
    """|N (q − q̄)|, N = I − J⁺J: how far the arm's posture is from the nominal
    q̄ along its self-motion (rad), the drift the posture term bounds
    (docs/redundant_arms.md). 0 for n = m."""
    J = np.asarray(J, dtype=float)
    N = ns.null_space_projector(J, ns.pseudo_inverse(J))
    return float(np.linalg.norm(N @ (np.asarray(q, dtype=float) - np.asarray(nominal, dtype=float))))
