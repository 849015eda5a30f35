"""Kawasaki et al.'s arm law for a redundant arm (systems/kawasaki/redundancy.py,
systems/arms/null_space.py, docs/redundant_arms.md): the projectors' invariants, which
null-space torque leaves the task space alone, d/dt J⁺, the exact rate q̈_r, the
reduction to K 25–29 on the UR5, and V of K 35 with its null-space part along a run of
a Panda (7 joints, m = 6)."""

import numpy as np
import pinocchio
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from redundant_arm_models import (
    LOWER,
    UPPER,
    UR5,
    arm_kind,
    mass_matrix,
    pinocchio_model,
    random_configurations,
)

from coopmanip.systems.arms import null_space as ns
from coopmanip.systems.arms.pinocchio_regressor import PinocchioArmRegressor
from coopmanip.systems.common.rotations import left_jacobian_inverse
from coopmanip.systems.common.task_space import SPATIAL
from coopmanip.systems.kawasaki import redundancy as rd
from coopmanip.systems.kawasaki.lyapunov import task_space_inertias
from coopmanip.systems.kawasaki.terms import ArmReference, adaptive_law_terms

X_WB = RigidTransform(RotationMatrix.MakeZRotation(np.pi / 2), [0.1, -0.7, 0.05])


@pytest.fixture(scope="module")
def panda():
    model = pinocchio_model()
    return {"model": model, "data": model.createData(), "kinematics": arm_kind(X_WB).kinematics}


def posture(gain=2.0):
    return ns.PostureObjective.mid_range(LOWER, UPPER, gain=gain, margin=0.3, barrier_weight=5.0)


def world_mass_matrix(panda, q):
    """H in the joint coordinates: the base's pose does not change it."""
    return mass_matrix(panda["model"], panda["data"], q)


def test_projector_invariants(panda):
    """J⁺ a right inverse; N = I − J⁺J: J N = 0, idempotent, symmetric, rank n − m;
    the H-weighted N̄: J N̄ = 0, idempotent, H N̄ symmetric. Rounding: entries ~1,
    cond(J) < 50 at these poses, so 1e-13."""
    kin = panda["kinematics"]
    for q in random_configurations(1, 10):
        J = kin.jacobian(q)
        J_pinv = ns.pseudo_inverse(J)
        N = ns.null_space_projector(J, J_pinv)
        np.testing.assert_allclose(J @ J_pinv, np.eye(6), atol=1e-13)
        np.testing.assert_allclose(J @ N, 0, atol=1e-13)
        np.testing.assert_allclose(N @ N, N, atol=1e-13)
        np.testing.assert_allclose(N, N.T, atol=1e-13)
        assert np.linalg.matrix_rank(N, tol=1e-8) == 1
        np.testing.assert_allclose(J_pinv, np.linalg.pinv(J), atol=1e-12)
        H = world_mass_matrix(panda, q)
        N_bar = ns.null_space_projector(J, ns.weighted_pseudo_inverse(J, H))
        np.testing.assert_allclose(J @ N_bar, 0, atol=1e-13)
        np.testing.assert_allclose(N_bar @ N_bar, N_bar, atol=1e-12)
        np.testing.assert_allclose(H @ N_bar, (H @ N_bar).T, atol=1e-13)
        # The two projectors differ (H does not commute with N).
        assert np.abs(N_bar - N).max() > 1e-2


def constrained_contact_wrench(H, J, h_bias, J_dot_v, tau):
    """F of an arm whose grasp frame is held (J q̈ + J̇ q̇ = 0), the arm feeling −F:
    H q̈ + h = τ − Jᵀ F (the KKT system, solved as it is)."""
    n, m = H.shape[0], J.shape[0]
    kkt = np.block([[H, J.T], [J, np.zeros((m, m))]])
    return np.linalg.solve(kkt, np.concatenate([tau - h_bias, -J_dot_v]))[n:]


def test_self_motion_torque_leaves_the_grasp_wrench_alone(panda):
    """A torque N̄ᵀ τ₀ (N̄ from J̄ = H⁻¹JᵀΛ) gives no task-space acceleration (J H⁻¹ N̄ᵀ = 0)
    and, with the grasp frame held, no change of the contact wrench; the Moore–Penrose Nᵀ τ₀
    has no static wrench (J⁺ᵀ Nᵀ τ₀ = 0) but does change the held arm's wrench."""
    kin, model, data = panda["kinematics"], panda["model"], panda["data"]
    rng = np.random.default_rng(2)
    for q in random_configurations(3, 6):
        v, tau0 = rng.normal(size=7), 10 * rng.normal(size=7)
        J, J_dot = kin.jacobian(q), kin.jacobian_dot(q, v)
        H = world_mass_matrix(panda, q)
        h_bias = pinocchio.rnea(model, data, q, v, np.zeros(7))
        N = ns.null_space_projector(J, ns.pseudo_inverse(J))
        N_bar = ns.null_space_projector(J, ns.weighted_pseudo_inverse(J, H))
        tau = rng.normal(size=7)
        F = constrained_contact_wrench(H, J, h_bias, J_dot @ v, tau)
        scale = np.abs(ns.task_space_inertia(J, H) @ J @ np.linalg.solve(H, tau0)).max()
        dF_bar = constrained_contact_wrench(H, J, h_bias, J_dot @ v, tau + N_bar.T @ tau0) - F
        dF_mp = constrained_contact_wrench(H, J, h_bias, J_dot @ v, tau + N.T @ tau0) - F
        np.testing.assert_allclose(J @ np.linalg.solve(H, N_bar.T @ tau0), 0, atol=1e-11 * np.abs(tau0).max())
        assert np.abs(dF_bar).max() < 1e-11 * scale
        np.testing.assert_allclose(ns.pseudo_inverse(J).T @ (N.T @ tau0), 0, atol=1e-12 * np.abs(tau0).max())
        assert np.abs(dF_mp).max() > 1e-2 * scale
        # ... while both move the arm: the held arm's self-motion accelerates.
        assert np.abs(N_bar.T @ tau0).max() > 1e-2 * np.abs(tau0).max()


def test_pseudo_inverse_rate_against_a_central_difference(panda):
    """d/dt J⁺ and d/dt N along q̇ against central differences (h = 1e-6: O(h²) ~ 1e-12
    truncation, ~1e-10 round-off on entries ~1)."""
    kin = panda["kinematics"]
    rng = np.random.default_rng(4)
    h = 1e-6
    for q in random_configurations(5, 8):
        v = rng.normal(size=7)
        J, J_dot = kin.jacobian(q), kin.jacobian_dot(q, v)
        J_pinv = ns.pseudo_inverse(J)
        J_pinv_dot = ns.pseudo_inverse_rate(J, J_dot, J_pinv)

        def at(t, q=q, v=v):
            Jt = kin.jacobian(q + t * v)
            P = ns.pseudo_inverse(Jt)
            return P, ns.null_space_projector(Jt, P)

        (P_plus, N_plus), (P_minus, N_minus) = at(h), at(-h)
        np.testing.assert_allclose(J_pinv_dot, (P_plus - P_minus) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(ns.null_space_projector_rate(J, J_dot, J_pinv, J_pinv_dot),
                                   (N_plus - N_minus) / (2 * h), atol=1e-8)
        # Only N J̇ᵀ J⁺ᵀ J⁺ separates it from the square-case form −J⁺ J̇ J⁺: not small.
        assert np.abs(J_pinv_dot + J_pinv @ J_dot @ J_pinv).max() > 1e-2 * np.abs(J_pinv_dot).max()


def test_reference_acceleration_is_the_rate_of_the_reference_velocity(panda):
    """q̈_r = d/dt q̇_r along q(t) = q₀ + q̇ t + ½ q̈ t², ṙ_ir(t) = ṙ₀ + r̈ t, with the
    posture's ν(q): a central difference in time (O(h²) ~ 1e-10 at h = 1e-5)."""
    kin = panda["kinematics"]
    P = posture()
    rng = np.random.default_rng(6)
    h = 1e-5
    for q0 in random_configurations(7, 6, inset=0.05):
        v, a, rd0, rdd = rng.normal(size=(4, 7))[:, :7]
        rd0, rdd = rd0[:6], rdd[:6]

        def qd_r(t, q0=q0, v=v, a=a, rd0=rd0, rdd=rdd):
            q, qd = q0 + v * t + 0.5 * a * t * t, v + a * t
            nu, nu_dot = P.reference(q, qd)
            ref = ArmReference(rd_r=rd0 + rdd * t, rdd_r=rdd)
            return rd.joint_reference(kin.jacobian(q), kin.jacobian_dot(q, qd), ref, nu, nu_dot)[:2]

        _, qdd_r = qd_r(0.0)
        np.testing.assert_allclose(qdd_r, (qd_r(h)[0] - qd_r(-h)[0]) / (2 * h), atol=1e-7)


@pytest.fixture(scope="module")
def ur5():
    kind = arm_kind(RigidTransform(RotationMatrix.MakeZRotation(np.pi / 2), [0, -0.55, 0]), UR5)
    regressor = kind.regressor
    return {"kinematics": kind.kinematics, "regressor": regressor,
            "model": regressor.model, "data": regressor.model.createData()}


def ur5_states(seed, count):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        # Elbow up about the spatial start (docs/scenarios.md): well conditioned.
        q = np.array([0.0, -1.0, 1.5, -0.5, np.pi / 2, 0.0]) + rng.uniform(-0.4, 0.4, 6)
        yield q, rng.normal(size=6), ArmReference(rd_r=rng.normal(size=6), rdd_r=rng.normal(size=6))


def test_square_case_is_exactly_K25_to_K29_on_the_ur5(ur5):
    """n = m: J⁺ = J⁻¹ and N = 0, so whatever the posture, K_n and the projector's weight,
    the redundant law is ``adaptive_law_terms`` (K 25–29) to rounding, clipped or not, and
    V's arm part is ½ sᵀ J⁻ᵀHJ⁻¹ s with a null-space part of zero. Rounding: cond(J) ≲ 20,
    torques ~100 N m."""
    kin, reg = ur5["kinematics"], ur5["regressor"]
    rng = np.random.default_rng(8)
    K = np.array([500.0, 500, 500, 5, 5, 5])
    P = ns.PostureObjective.mid_range(-np.pi * np.ones(6), np.pi * np.ones(6), gain=3.0)
    for q, v, ref in ur5_states(9, 8):
        F_d, sigma = rng.normal(size=6) * 10, reg.true_parameters() * rng.uniform(0.5, 1.5, reg.num_parameters)
        H = mass_matrix(ur5["model"], ur5["data"], q)
        for limit in (None, np.full(6, 2.0)):
            square = adaptive_law_terms(kin, reg, q, v, ref, F_d, sigma, K=K, Gamma=0.01, torque_limit=limit)
            for options in ({}, {"K_null": 30.0, "posture": P}, {"K_null": 30.0, "posture": P, "mass_matrix": H}):
                law = rd.redundant_adaptive_law(kin, reg, q, v, ref, F_d, sigma, K=K, Gamma=0.01,
                                                torque_limit=limit, **options)
                scale = np.abs(square.tau).max()
                np.testing.assert_allclose(law.s, square.s, atol=1e-12)
                np.testing.assert_allclose(law.tau, square.tau, atol=1e-11 * scale)
                np.testing.assert_allclose(law.adaptation_rate, square.adaptation_rate,
                                           atol=1e-11 * np.abs(square.adaptation_rate).max())
                assert (law.undelivered is None) == (square.undelivered is None)
                if square.undelivered is not None:
                    np.testing.assert_allclose(law.undelivered, square.undelivered,
                                               atol=1e-10 * np.abs(square.undelivered).max())
                J = kin.jacobian(q)
                np.testing.assert_allclose(law.s_q, np.linalg.solve(J, square.s), atol=1e-11)
                assert np.abs(law.s_null).max() < 1e-12
            task, null = rd.arm_lyapunov_parts(H, J, law.s_q)
            M_i = task_space_inertias(H[None], J[None])[0]
            assert task == pytest.approx(0.5 * square.s @ M_i @ square.s, rel=1e-11)
            assert abs(null) < 1e-12 * task
        # Clipping did happen in the second case.
        assert square.undelivered is not None


def test_the_mid_range_posture_leaves_an_unlimited_joint_alone():
    """A joint without limits (continuous, or a model that gives none) has no middle: no
    pull and no barrier on it (q̄_j = 0, w_j = 0); the limited joints keep theirs."""
    lower, upper = np.array([-1.0, -np.inf, 0.0]), np.array([3.0, np.inf, 2.0])
    P = ns.PostureObjective.mid_range(lower, upper, gain=2.0, margin=0.3, barrier_weight=5.0)
    np.testing.assert_array_equal(P.nominal, [1.0, 0.0, 1.0])
    np.testing.assert_array_equal(P.weights, [1 / 16, 0.0, 1 / 4])
    q = np.array([2.9, 123.0, 1.0])  # joint 1 inside its barrier, joint 2 far out
    grad = P.gradient(q)
    assert grad[1] == 0.0 and np.all(np.isfinite(P.hessian_diagonal(q)))
    assert grad[0] == pytest.approx(1.9 / 16 + 5.0 * 0.2**2 / 0.3) and grad[2] == 0.0


def test_lyapunov_parts_split_the_joint_space_energy(panda):
    """½ s_qᵀ H s_q = ½ s_iᵀ Λ s_i + ½ s_nᵀ H s_n (the H-orthogonal split): a pure
    self-motion residual (J s_q = 0) is all null-space part, which a square-J
    monitor (K 35's ½ s_iᵀ M_i s_i) would miss; a residual J̄ f all task part."""
    rng = np.random.default_rng(10)
    kin = panda["kinematics"]
    for q in random_configurations(11, 6):
        J, H = kin.jacobian(q), world_mass_matrix(panda, q)
        s_q = rng.normal(size=7)
        task, null = rd.arm_lyapunov_parts(H, J, s_q)
        assert task + null == pytest.approx(0.5 * s_q @ H @ s_q, rel=1e-12)
        assert task > 0 and null > 0
        self_motion = ns.null_space_projector(J, ns.pseudo_inverse(J)) @ s_q
        task, null = rd.arm_lyapunov_parts(H, J, self_motion)
        assert abs(task) < 1e-12 * null and null == pytest.approx(0.5 * self_motion @ H @ self_motion, rel=1e-12)
        task, null = rd.arm_lyapunov_parts(H, J, ns.weighted_pseudo_inverse(J, H) @ rng.normal(size=6))
        assert abs(null) < 1e-12 * task


class InertialOnly:
    """The regressor's inertial and viscous columns (no Coulomb column: sign(q̇) jumps,
    which an RK4 energy balance cannot resolve; the law does not depend on which columns)."""

    def __init__(self, regressor):
        self._r = regressor
        self.p = regressor.num_inertial_parameters + regressor.num_velocities

    def joint_regressor(self, q, v, v_r, a_r):
        return self._r.joint_regressor(q, v, v_r, a_r)[:, : self.p]

    def true_parameters(self):
        return self._r.true_parameters()[: self.p]


def free_panda_run(panda, *, K_null, mutant=None, Gamma=0.5, duration=0.3, h=5e-4, kick=0.5):
    """A free Panda (no object: F = F^d = 0) tracking a grasp-frame path with the
    redundant law, adaptive, integrated by RK4 with Pinocchio's ABA (and the URDF's
    joint damping D, which the regressor's viscous column models). The dissipation
    s_iᵀK s_i + s_nᵀK_n s_n + s_qᵀ D s_q is integrated with the state, so
    V(t) + ∫₀ᵗ dissipation is constant to RK4's error (O(h⁴)).

    ``mutant`` plants a bug: "negative_null_gain" (the null-space term with
    −K_n), "task_adaptation" (σ̂' = −Γ Y_qᵀ J⁺ s_i, the adaptation of the
    square law written with J⁺: it ignores the null-space part of s_q).

    Returns:
        {"V": V = ½ s_qᵀ H s_q + ½ Δσᵀ Γ⁻¹ Δσ, "dissipated": ∫₀ᵗ dissipation,
         "tracking": ½ s_qᵀ H s_q, "s_null": |s_n|} at every step.
    """
    model, data = panda["model"], panda["data"]
    regressor = InertialOnly(PinocchioArmRegressor(model, R_WB=X_WB.rotation().matrix()))
    kin = panda["kinematics"]
    sigma_true = regressor.true_parameters()
    damping = np.asarray(model.damping)
    K, rho, P = np.array([400.0, 400, 400, 10, 10, 10]), 5.0, posture()
    gain = -K_null if mutant == "negative_null_gain" else K_null
    q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.9, 0.7])
    X0 = kin.pose(q0)
    R_d = X0.rotation().matrix()
    # Pinocchio's gravity is along the base's −z: the base is only turned about z.

    def desired(t):
        w = 2 * np.pi / 0.8
        c, s = np.cos(w * t), np.sin(w * t)
        p = X0.translation() + 0.03 * np.array([s, 1 - c, 0.5 * s])
        return p, 0.03 * w * np.array([c, s, 0.5 * c]), 0.03 * w * w * np.array([-s, c, -0.5 * s])

    def law(t, q, v, sigma):
        p_d, v_d, a_d = desired(t)
        X = kin.pose(q)
        e = SPATIAL.pose_error((p_d, R_d), X)
        twist = kin.jacobian(q) @ v
        E = R_d @ X.rotation().matrix().T
        # K 13's form, with its exact rate along the motion (terms.py's ė_R).
        rd_r = np.concatenate([v_d, np.zeros(3)]) + rho * e
        rdd_r = np.concatenate([a_d + rho * (v_d - twist[:3]),
                                rho * left_jacobian_inverse(e[3:]) @ (-E @ twist[3:])])
        out = rd.redundant_adaptive_law(kin, regressor, q, v, ArmReference(rd_r, rdd_r), np.zeros(6), sigma,
                                        K=K, Gamma=Gamma, K_null=gain, posture=P,
                                        mass_matrix=mass_matrix(model, data, q))
        if mutant == "task_adaptation":
            Y_q = regressor.joint_regressor(q, v, out.qd_r, out.qdd_r)
            out = out._replace(adaptation_rate=-Gamma * (Y_q.T @ (ns.pseudo_inverse(kin.jacobian(q)) @ out.s)))
        return out

    def f(t, x):
        q, v, sigma = x[:7], x[7:14], x[14:-1]
        out = law(t, q, v, sigma)
        a = pinocchio.aba(model, data, q, v, out.tau - damping * v)
        # What the monitor knows: the configured gains, not a mutant's.
        dissipation = rd.arm_dissipation(out, K=K, K_null=K_null, viscous=damping)
        return np.concatenate([v, a, out.adaptation_rate, [dissipation]]), out

    J0 = kin.jacobian(q0)
    N0 = ns.null_space_projector(J0, ns.pseudo_inverse(J0))
    rng = np.random.default_rng(12)
    # A start off the reference: a self-motion and a task-space velocity error.
    v0 = kick * (N0 @ np.ones(7) + 0.3 * rng.normal(size=7))
    sigma0 = sigma_true * rng.uniform(0.9, 1.1, len(sigma_true))
    x = np.concatenate([q0, v0, sigma0, [0.0]])
    out = {"V": [], "dissipated": [], "tracking": [], "s_null": []}
    t = 0.0
    for _ in range(round(duration / h) + 1):
        k1, terms = f(t, x)
        H = mass_matrix(model, data, x[:7])
        ds = x[14:-1] - sigma_true
        out["tracking"].append(0.5 * terms.s_q @ H @ terms.s_q)
        out["V"].append(out["tracking"][-1] + 0.5 * ds @ ds / Gamma)
        out["dissipated"].append(x[-1])
        out["s_null"].append(np.linalg.norm(terms.s_null))
        k2, _ = f(t + h / 2, x + h / 2 * k1)
        k3, _ = f(t + h / 2, x + h / 2 * k2)
        k4, _ = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return {k: np.array(v) for k, v in out.items()}


def energy_balance_residual(run):
    """max |V(t) + ∫₀ᵗ dissipation − V(0)| / max(the tracking part ½ s_qᵀ H s_q)."""
    return np.abs(run["V"] + run["dissipated"] - run["V"][0]).max() / run["tracking"].max()


@pytest.fixture(scope="module")
def damped_run(panda):
    return free_panda_run(panda, K_null=NULL_DAMPING)


# N m s/rad: light enough that the self-motion residual lives for the whole run
# (it falls ~10 times in 0.3 s), so a wrong null-space term has time to show.
NULL_DAMPING = 2.0
# RK4 at 0.5 ms: the balance holds to 2.6e-5 of the largest tracking energy
# (measured; 16 times that at 1 ms, the h⁴ of RK4).
BALANCE_TOLERANCE = 2e-4


def test_lyapunov_function_along_a_panda_run(damped_run):
    """V̇ = −(s_iᵀK s_i + s_nᵀK_n s_n + s_qᵀ D s_q) along the run (docs/redundant_arms.md):
    V falls by exactly what the dissipation integrates to, so it never grows; the
    tracking part ½ s_qᵀ H s_q (started off the reference) falls by orders."""
    run = damped_run
    assert energy_balance_residual(run) < BALANCE_TOLERANCE
    assert np.all(np.diff(run["V"]) <= 0.0)
    assert run["tracking"][-1] < 1e-2 * run["tracking"][0]


def test_the_null_space_damping_settles_the_self_motion(panda, damped_run):
    """With K_n the self-motion residual s_n decays; with K_n = 0 the initial
    self-motion stays (only the URDF's 0.003 N m s/rad damps it: it wanders as the
    adaptation and the posture term move it), and V still does not grow (V̇ needs
    no K_n)."""
    undamped = free_panda_run(panda, K_null=0.0)
    assert damped_run["s_null"][-1] < 0.15 * damped_run["s_null"][0]
    assert undamped["s_null"][-1] > 0.5 * undamped["s_null"][0]
    assert energy_balance_residual(undamped) < BALANCE_TOLERANCE


@pytest.mark.parametrize("mutant", ["negative_null_gain", "task_adaptation"])
def test_planted_bugs_break_the_balance(panda, mutant):
    """The balance is sharp: a null-space term of the wrong sign, or the adaptation
    written with the task residual (−Γ Y_qᵀ J⁺ s_i, blind to the null-space part of
    s_q, which meets Y_q Δσ in V̇), leaves V + ∫ dissipation off by far more than
    the integration error (measured 5e-3 and more); the wrong sign also makes V grow."""
    run = free_panda_run(panda, K_null=NULL_DAMPING, mutant=mutant, duration=0.2)
    assert energy_balance_residual(run) > 10 * BALANCE_TOLERANCE
    if mutant == "negative_null_gain":
        assert run["V"].max() > 10 * run["V"][0]
