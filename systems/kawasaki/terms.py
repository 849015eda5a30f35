"""Kawasaki et al.'s control terms written once against the task space (K 13–16, K 21–29).

Pure functions of one instant, for either instance of systems/common/task_space.py
(``PLANAR``, m = 3, or ``SPATIAL``, m = 6); the LeafSystems of
object_reference_model.py and adaptive_arm_controller.py call them (the
planar systems keep their hand-unrolled fast paths, which
tests/test_kawasaki_spatial_systems.py checks against these to 1e-12).

Object reference model (K 13–16):

    e_o    = r_o^d ⊖ r_o                    (task_space.pose_error)
    ṙ_or   = ṙ_o^d + ρ e_o                  (K 13)
    r̈_or   = r̈_o^d + ρ ė_o                  (its rate along the measured motion)
    s_o    = ṙ_o − ṙ_or                     (K 16)
    F_o^d  = Y_o(R_o, ω_o, ṙ_or, r̈_or) σ̂_o − K_o s_o   (K 14; K 40 drops K_o s_o)
    σ̂_o'   = −Γ_o Y_oᵀ s_o                  (K 15)

ė_o: in the plane ṙ_o^d − ṙ_o exactly. Spatially the orientation error is
e_R = log(E), E = R_d R_oᵀ, whose rate is not ω_d − ω_o away from e_R = 0:
Ė Eᵀ = S(ω_d − E ω_o), so

    ė_R = J_l⁻¹(e_R) (ω_d − E ω_o),
    J_l⁻¹(φ) = I − ½ S(φ) + (1 − (θ/2) cot(θ/2)) / θ² S(φ)²,  θ = |φ|,

with J_l the left Jacobian of SO(3). This exact form is what r̈_or uses, so
r̈_or = d/dt ṙ_or along the measured motion and the error equation K 33 (and
V̇ of K 36) hold with no extra term; it is valid for |e_R| < π (J_l⁻¹ grows
without bound at π; the errors of a tracking run are milliradians). The
first-order form ω_d − ω_o differs by O(|e_R| |ω|).

Arm reference (K 21–24), with p_oci = R_o p_oci^O and W_i = W_i(p_oci) (K 4):

    ṙ_ir = W_iᵀ ṙ_or + Ω ΔF + Ψ η                                   (K 23)
    r̈_ir = W_iᵀ r̈_or + Ẇ_iᵀ ṙ_or + Ω ΔḞ_filtered + Ψ ΔF

(ṙ_or = ṙ_o^d + ρ e_o is W_iᵀ's argument in K 21–23; Ẇ_i from
task_space.grasp_block_dot at the measured ω_o.)

Adaptive law (K 25–29): q̇_r = J⁻¹ ṙ_ir, q̈_r = J⁻¹(r̈_ir − J̇ q̇_r),
Y_i = J⁻ᵀ Y_q(q, q̇, q̇_r, q̈_r), s_i = J q̇ − ṙ_ir, u_i = Y_i σ̂ + F_i^d − K_i s_i,
τ = Jᵀ u_i = Y_q σ̂ + Jᵀ(F_i^d − K_i s_i), σ̂' = −Γ_i Y_iᵀ s_i = −Γ_i Y_qᵀ J⁻¹ s_i.

Object state layouts (the ``object.estimated_state`` and ``desired_state`` ports):
planar (x, z, θ, ẋ, ż, θ̇), 6 numbers; spatial (p (3), roll, pitch, yaw of
R_WO (3), v (3), ω (3)), 12 numbers: the pose vector of the spatial station
(systems/common/rotations.py: R = R_z(yaw) R_y(pitch) R_x(roll), Drake's
RollPitchYaw) followed by the twist (v, ω) of the object frame in the world,
linear first (docs/conventions.md), not the angles' rates. The angles only
carry R; every error is taken on rotation matrices (the angles' singularity
at pitch = ±π/2 is far from the reference motion, a yaw).
"""

from typing import NamedTuple

import numpy as np

from coopmanip.systems.common.arrays import contiguous
from coopmanip.systems.common.object_model import STANDARD_GRAVITY
from coopmanip.systems.kawasaki import law_kernel


class ObjectReferenceTerms(NamedTuple):
    """K 13–16 at one instant."""

    e_o: np.ndarray
    s_o: np.ndarray
    rd_or: np.ndarray
    rdd_or: np.ndarray
    Y_o: np.ndarray
    F_o_desired: np.ndarray


class ArmReference(NamedTuple):
    """The task-space reference motion of one arm (K 23)."""

    rd_r: np.ndarray  # ṙ_ir (K 23)
    rdd_r: np.ndarray  # r̈_ir


class AdaptiveLaw(NamedTuple):
    """K 26–29 of one arm at one instant."""

    s: np.ndarray  # s_i = ṙ_i − ṙ_ir (K 26)
    tau: np.ndarray  # τ_i = Jᵀ u_i (K 26, K 29)
    adaptation_rate: np.ndarray  # −Γ_i Y_iᵀ s_i (K 28), of s̃_i when clipped
    # J⁻ᵀ (τ − sat(τ)): the task-space wrench the actuators do not deliver
    # (None without limits or when nothing is clipped).
    undelivered: object = None


# --- K 13–16 --------------------------------------------------------------------


def object_reference_motion(task_space, measured, desired, desired_acceleration, *, rho):
    """(e_o, ṙ_or, r̈_or) of K 13 and its rate along the measured motion
    (the task space's: planar on floats, spatial with the exact rate of e_R)."""
    return task_space.object_reference_motion(measured, desired, desired_acceleration, rho)


def object_reference_terms(task_space, measured, desired, desired_acceleration, sigma_hat, *, rho, K_o,
                           gravity=STANDARD_GRAVITY, feedback=True):
    """K 13–16 at one instant, for either task space.

    Args:
        measured, desired: ObjectMotion of the measured and desired object
            states (split_object_state).
        desired_acceleration: r̈_o^d (m).
        sigma_hat: σ̂_o (planar (m, I); spatial (m, Ixx, Iyy, Izz, Ixy, Ixz, Iyz)).
        rho: the scalar of K 13.  K_o: diagonal of the object gain (K 14).
        feedback: False for K 40 (known parameters: no K_o s_o term).
    """
    e_o, rd_or, rdd_or = object_reference_motion(task_space, measured, desired, desired_acceleration, rho=rho)
    s_o = measured.twist - rd_or
    Y_o = task_space.object_regressor(measured.R, measured.omega, rd_or, rdd_or, gravity)
    F = Y_o @ sigma_hat
    if feedback:
        F = F - K_o * s_o
    return ObjectReferenceTerms(e_o=e_o, s_o=s_o, rd_or=rd_or, rdd_or=rdd_or, Y_o=Y_o, F_o_desired=F)


def object_adaptation_rate(Gamma_o, terms):
    """−Γ_o Y_oᵀ s_o (K 15), Γ_o the diagonal."""
    return -np.asarray(Gamma_o) * (terms.Y_o.T @ terms.s_o)


# --- K 21–24 --------------------------------------------------------------------


def arm_reference_terms(task_space, measured, desired, desired_acceleration, p_oc_object, *, rho,
                        force_term=None, force_term_rate=None):
    """ṙ_ir and r̈_ir of K 23 (module docstring), for either task space.

    Args:
        measured, desired: ObjectMotion of the measured and desired object.
        desired_acceleration: r̈_o^d (m).
        p_oc_object: p_oci^O, the grasp point in the object frame (2 or 3).
        rho: the scalar of K 13.
        force_term: Ω ΔF + Ψ η (None for the force-sensorless variant).
        force_term_rate: its time derivative, Ω ΔḞ + Ψ ΔF.
    """
    # W_iᵀ and d/dt(W_iᵀ) applied by the task space (planar in one pass on Python floats).
    rd_r, rdd_r = task_space.arm_reference_motion(measured, desired, desired_acceleration, p_oc_object, rho)
    if force_term is not None:
        rd_r = rd_r + force_term
        rdd_r = rdd_r + force_term_rate
    return ArmReference(rd_r=rd_r, rdd_r=rdd_r)


def force_mode(*, with_force_terms, blending, use_force, hold):
    """How K 23 takes the force loop this tick (law_kernel's modes): every
    term (blended in by the return ramp: GIVEN_FORCE_TERMS, formed outside),
    the correction held (a faulty reading under "hold_integral": eta_i paused
    and no term of the reading, so no step in r'_ir at the switch), or none."""
    if with_force_terms:
        return law_kernel.GIVEN_FORCE_TERMS if blending else law_kernel.FORCE_TERMS
    return law_kernel.HELD_FORCE_TERMS if use_force and hold else law_kernel.NO_FORCE_TERMS


def force_terms(force_mode, *, Omega, Psi, dF, dF_rate, eta, given_term=None, given_rate=None):
    """(Ω ΔF + Ψ η, Ω ΔḞ + Ψ ΔF) of K 23 as ``force_mode`` says
    (law_kernel.FORCE_TERMS; HELD_FORCE_TERMS: Ψ η and 0, the correction
    held; GIVEN_FORCE_TERMS: the given pair; NO_FORCE_TERMS: (None, None))."""
    if force_mode == law_kernel.FORCE_TERMS:
        return Omega * dF + Psi * eta, Omega * dF_rate + Psi * dF
    if force_mode == law_kernel.HELD_FORCE_TERMS:
        return Psi * eta, np.zeros(len(eta))
    if force_mode == law_kernel.GIVEN_FORCE_TERMS:
        return given_term, given_rate
    return None, None


# --- K 25–29 --------------------------------------------------------------------


def arm_jacobians(kinematics, q, v):
    """(J, J̇, J⁻¹) of an arm at (q, v): the kinematics' own (a planar arm's
    closed forms; one inverse serves the three solves of K 25-29, and K A1
    makes J square and invertible, the conditioning checked)."""
    J, J_dot = kinematics.jacobian_and_derivative(q, v)
    return J, J_dot, kinematics.inverse(J)


def adaptive_law_terms(kinematics, regressor, q, v, reference, F_d, sigma, *, K, Gamma, torque_limit=None,
                       jacobians=None, compiled=True):
    """K 25–29 in joint space for one arm at one instant, any square J (module docstring).

    Args:
        kinematics: has ``jacobian_and_derivative(q, v)`` (J and J̇, m × n,
            n = m, twists linear first in the world) and ``inverse(J)`` (J⁻¹,
            refused near a singularity): an arm kind's kinematics
            (systems/arms/).
        regressor: has ``joint_regressor(q, v, v_r, a_r)`` (n × p).
        q, v: joint positions and velocities.
        reference: ArmReference (ṙ_ir, r̈_ir).
        F_d: F_i^d.  sigma: σ̂_i.
        K: diagonal of K_i.  Gamma: the scalar of Γ_i.
        torque_limit: the joints' limits (inf: none), or None. When τ is
            clipped, the adaptation rate is that of the error the delivered
            torque answers, s̃ = s + K⁻¹ J⁻ᵀ (τ − sat(τ)) (back-calculation,
            systems/kawasaki/arm_controller.py).
        jacobians: (J, J̇, J⁻¹) at (q, v) when the caller has them (the
            controller keeps them once per plant sample), or None.
        compiled: with a regressor that has a compiled form (``compiled``,
            systems/arms/regressor_kernel.py), take the compiled law of
            law_kernel.py; False: this numpy form (what the kernel is tested
            against).
    """
    if jacobians is None:
        jacobians = arm_jacobians(kinematics, q, v)
    J, J_dot, J_inv = jacobians
    kernel = getattr(regressor, "compiled", None) if compiled else None
    if kernel is not None:
        s, tau, rate, Y_q = law_kernel.square_law(kernel, q, v, jacobians, reference.rd_r, reference.rdd_r, F_d,
                                                  sigma, K, Gamma)
    else:
        s = J @ v - reference.rd_r
        qd_r = J_inv @ reference.rd_r
        qdd_r = J_inv @ (reference.rdd_r - J_dot @ qd_r)
        Y_q = regressor.joint_regressor(q, v, qd_r, qdd_r)
        tau = Y_q @ sigma + J.T @ (F_d - K * s)
        rate = None
    if torque_limit is not None:
        excess = tau - np.clip(tau, -np.asarray(torque_limit), np.asarray(torque_limit))
        if excess.any():
            undelivered = J_inv.T @ excess
            s_delivered = s + undelivered / K
            return AdaptiveLaw(s=s, tau=tau, adaptation_rate=-Gamma * (Y_q.T @ (J_inv @ s_delivered)),
                               undelivered=undelivered)
    if rate is None:
        rate = -Gamma * (Y_q.T @ (J_inv @ s))
    return AdaptiveLaw(s=s, tau=tau, adaptation_rate=rate)



def arm_law(task_space, kinematics, regressor, q, v, jacobians, measured, desired, desired_acceleration, p_oc_object,
            *, rho, force_mode, Omega, Psi, dF, dF_rate, eta, given_term=None, given_rate=None, F_d, sigma, K, Gamma,
            torque_limit=None, compiled=True):
    """K 23 and K 25–29 of one square arm at one instant: ``arm_reference_terms``
    with the force terms of ``force_terms``, then ``adaptive_law_terms``.

    With a compiled regressor, no torque limit and a task space whose
    reference has a compiled form that law_kernel.py takes inside its call
    (``arm_reference_kernel``, law_kernel.has_square_step), the whole is one
    compiled call, the same arithmetic in the same order; otherwise (or
    ``compiled=False``) the two functions as they are.
    """
    kernel = getattr(regressor, "compiled", None) if compiled else None
    if kernel is not None and torque_limit is None and law_kernel.has_square_step(task_space.arm_reference_kernel):
        s, tau, rate = law_kernel.square_step(
            kernel, task_space.arm_reference_kernel, q, v, jacobians or arm_jacobians(kinematics, q, v), measured,
            desired, desired_acceleration, contiguous(p_oc_object), rho, force_mode, Omega, Psi, dF, dF_rate, eta,
            _NO_TERM if given_term is None else given_term, _NO_TERM if given_rate is None else given_rate, F_d,
            sigma, K, Gamma)
        return AdaptiveLaw(s=s, tau=tau, adaptation_rate=rate)
    force_term, force_term_rate = force_terms(force_mode, Omega=Omega, Psi=Psi, dF=dF, dF_rate=dF_rate, eta=eta,
                                              given_term=given_term, given_rate=given_rate)
    reference = arm_reference_terms(task_space, measured, desired, desired_acceleration, p_oc_object, rho=rho,
                                    force_term=force_term, force_term_rate=force_term_rate)
    return adaptive_law_terms(kinematics, regressor, q, v, reference, F_d, sigma, K=K, Gamma=Gamma,
                              torque_limit=torque_limit, jacobians=jacobians, compiled=compiled)


# Placeholder for the kernel's unused given terms (one float64 type for numba).
_NO_TERM = np.zeros(0)
