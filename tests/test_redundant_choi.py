"""Choi's closed chain with redundant arms (systems/choi/redundant_chain.py,
docs/redundant_arms.md): the manifold basis of dimension 6 + Σ(n_i − 6), P and R,
the reduction to today's square chain (two UR5s), and the reduced loop of two Pandas
(and of a UR5 with a Panda) whose self-motion modes are marginal with zero self-motion
gains and stable with positive ones."""

import numpy as np
import pinocchio
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from redundant_arm_models import (
    BOX_CENTRE,
    BOX_MASS,
    LOWER,
    PANDA_STARTS,
    UPPER,
    base_pose,
    box_inertia,
    grasp_pose,
    mass_matrix,
    panda_urdf_text,
    redundant_ik,
)

from coopmanip.diagrams.controllers.choi.schedule import choi_configuration
from coopmanip.diagrams.controllers.choi.wiring import MakeChainModel, choi_gains
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.systems.arms import null_space as ns
from coopmanip.systems.arms import ur5_model
from coopmanip.systems.arms.pinocchio_kinematics import PinocchioArmKinematics
from coopmanip.systems.arms.spatial_ik import UR5_ELBOW_UP_GUESS, SpatialArm
from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi import redundant_chain as rc
from coopmanip.systems.choi import spatial_chain_kinematics as sk
from coopmanip.systems.choi import stability
from coopmanip.systems.choi.controller import gain_matrices
from coopmanip.systems.choi.task_terms import object_gain

# Gains of the Panda pair: the UR5's of spatial_choi_closed with the elbow's row for the
# seventh joint; the self-motion's (N m s/rad, N m/rad) per joint.
ARM_DAMPING = np.array([6.0, 13.0, 5.0, 10.0, 1.5, 1.5, 0.1])
ARM_STIFFNESS = np.array([40.0, 80.0, 30.0, 60.0, 9.0, 9.0, 0.6])
OBJECT_DAMPING = np.diag([150.0, 150.0, 150.0, 12.0, 0.5, 12.0])
OBJECT_STIFFNESS = np.diag([1000.0, 1000.0, 1000.0, 60.0, 2.5, 60.0])


class Arm:
    """One arm of the chain: its kinematics, its own mass matrix and X_OG."""

    def __init__(self, text, X_WB, X_OG):
        self.kinematics = PinocchioArmKinematics(text, X_WB=X_WB)
        self.model = pinocchio.buildModelFromXML(text)
        self.data = self.model.createData()
        self.X_OG = X_OG

    @property
    def n(self):
        return self.model.nv

    def mass_matrix(self, q):
        return mass_matrix(self.model, self.data, q)


def chain_matrices(arms, qs, vs):
    """M, G, α_x, α̇_x, J_i, W_i at (q_1, q_2) (the box through each arm's grasp, C 3–4),
    velocities (v_1, v_2); the box's own block M_0 at its start orientation (identity)."""
    J, W, A, A_dot = [], [], [], []
    for arm, q, v in zip(arms, qs, vs):
        Ji, Ji_dot = arm.kinematics.jacobian(q), arm.kinematics.jacobian_dot(q, v)
        R_i = arm.kinematics.pose(q).rotation().matrix() @ arm.X_OG.rotation().matrix().T
        p = R_i @ arm.X_OG.translation()
        J.append(Ji)
        W.append(sk.grasp_block(p))
        A.append(sk.grasp_constraint_block(Ji, p))
        A_dot.append(sk.grasp_constraint_block_dot(Ji, Ji_dot, p, v))
    n1, n2 = arms[0].n, arms[1].n
    M = np.zeros((n1 + n2 + 6, n1 + n2 + 6))
    M[:n1, :n1], M[n1 : n1 + n2, n1 : n1 + n2] = arms[0].mass_matrix(qs[0]), arms[1].mass_matrix(qs[1])
    M[-6:-3, -6:-3], M[-3:, -3:] = BOX_MASS * np.eye(3), box_inertia()
    alpha_x = rc.constraint_jacobian(A)
    alpha_x_dot = np.zeros_like(alpha_x)
    alpha_x_dot[:6, :n1], alpha_x_dot[6:, n1 : n1 + n2] = A_dot
    return {"M": M, "G": rc.grasp_map(J, W), "alpha_x": alpha_x, "alpha_x_dot": alpha_x_dot, "J": J, "W": W,
            "A": A, "sizes": (n1, n2)}


def start_configuration(arm, guess, objective):
    X_WO = RigidTransform(BOX_CENTRE)
    return redundant_ik(arm.kinematics, X_WO @ arm.X_OG, guess, objective)


@pytest.fixture(scope="module")
def pandas():
    text = panda_urdf_text()
    objective = ns.PostureObjective.mid_range(LOWER, UPPER, gain=1.0, margin=0.3, barrier_weight=5.0)
    arms = [Arm(text, base_pose(i), grasp_pose(i)) for i in range(2)]
    return arms, [start_configuration(arm, guess, objective) for arm, guess in zip(arms, PANDA_STARTS)]


@pytest.fixture(scope="module")
def ur5_and_panda(pandas):
    """Arm A a UR5 where spatial_choi_closed puts it, arm B the Panda of the pair."""
    X_WB = RigidTransform(RotationMatrix.MakeZRotation(np.pi / 2), [0.0, -0.55, 0.0])
    X_OG = RigidTransform(RollPitchYaw(np.pi / 2, 0.0, np.pi), [0.0, -0.15, 0.0])
    text = ur5_model.ur5_urdf_text(visuals=False)
    ur5 = Arm(text, X_WB, X_OG)
    q_ur5 = SpatialArm(text, X_WB=X_WB).inverse_kinematics(RigidTransform(BOX_CENTRE) @ X_OG,
                                                           guess=UR5_ELBOW_UP_GUESS)
    panda, q_panda = pandas[0][1], pandas[1][1]
    return [ur5, panda], [q_ur5, q_panda]


def gains(c, *, self_damping=0.0, self_stiffness=0.0):
    """C 8's K_1, K_2 (arm_arm) for a chain: the arm gains restricted to each J_i's row
    space, the self-motion gains on its null space, the object columns from D_o, K_o."""
    n = c["sizes"]
    damping = [rc.task_projected_gain(J, ARM_DAMPING[:k]) + rc.self_motion_gain(J, np.full(k, self_damping))
               for J, k in zip(c["J"], n)]
    stiffness = [rc.task_projected_gain(J, ARM_STIFFNESS[:k]) + rc.self_motion_gain(J, np.full(k, self_stiffness))
                 for J, k in zip(c["J"], n)]
    return damping, stiffness


def reduced_loop(c, **self_gains):
    basis = rc.manifold_basis(c["A"])
    P, R = rc.constrained_dynamics(c["M"], c["G"], c["alpha_x"], c["alpha_x_dot"])
    damping, stiffness = gains(c, **self_gains)
    K1, K2 = rc.arm_arm_gains(P, R, c["sizes"], 6, damping=damping, stiffness=stiffness,
                              object_damping=rc.object_columns(c["J"], c["W"], OBJECT_DAMPING),
                              object_stiffness=rc.object_columns(c["J"], c["W"], OBJECT_STIFFNESS))
    K_r, D_r, leak = rc.reduced_closed_loop(P, K1, K2, R, basis.N)
    return {"basis": basis, "P": P, "R": R, "K1": K1, "K2": K2, "K_r": K_r, "D_r": D_r, "leak": leak,
            "modes": rc.labelled_modes(K_r, D_r, basis)}


def moving_state(c, seed):
    """ẋ = N ż of a motion on the manifold, and its arms' parts (v_1, v_2)."""
    basis = rc.manifold_basis(c["A"])
    x_dot = basis.N @ (np.random.default_rng(seed).normal(size=basis.dimension) * 0.3)
    n1, n2 = c["sizes"]
    return x_dot, [x_dot[:n1], x_dot[n1 : n1 + n2]]


@pytest.mark.parametrize("pair", ["pandas", "ur5_and_panda"])
def test_manifold_basis_and_constrained_dynamics(pair, request):
    """α_x N = 0, d = 6 + Σ(n_i − 6) (8 for two Pandas, 7 for UR5 + Panda), N of full
    rank; P: α_x P = 0, P G = 0, symmetric, rank d, = N (NᵀMN)⁻¹Nᵀ; α_x R = α̇_x; and
    ẍ = P(u − C) − R ẋ solves the KKT system with R ẋ not negligible (a moving state).
    Rounding: entries ~1 to ~20, so 1e-12 relative."""
    arms, qs = request.getfixturevalue(pair)
    c0 = chain_matrices(arms, qs, [np.zeros(arm.n) for arm in arms])
    x_dot, vs = moving_state(c0, seed=1)
    c = chain_matrices(arms, qs, vs)
    basis = rc.manifold_basis(c["A"])
    d = 6 + sum(arm.n - 6 for arm in arms)
    assert basis.dimension == d and np.linalg.matrix_rank(basis.N) == d
    assert np.abs(c["alpha_x"] @ basis.N).max() < 1e-13
    P, R = rc.constrained_dynamics(c["M"], c["G"], c["alpha_x"], c["alpha_x_dot"])
    scale = np.abs(P).max()
    assert np.abs(c["alpha_x"] @ P).max() < 1e-12 * scale
    assert np.abs(P @ c["G"]).max() < 1e-12 * scale
    assert np.abs(P - P.T).max() < 1e-12 * scale
    sv = np.linalg.svd(P, compute_uv=False)
    assert sv[d - 1] > 1e-4 * sv[0] and sv[d] < 1e-12 * sv[0]
    N = basis.N
    np.testing.assert_allclose(N @ np.linalg.solve(N.T @ c["M"] @ N, N.T), P, atol=1e-12 * scale)
    np.testing.assert_allclose(c["alpha_x"] @ R, c["alpha_x_dot"], atol=1e-12 * np.abs(c["alpha_x_dot"]).max())
    rng = np.random.default_rng(2)
    size = c["M"].shape[0]
    u_minus_C = np.concatenate([rng.normal(size=size - 6) * 2.0, rng.normal(size=6)])
    kkt = np.block([[c["M"], -c["G"]], [c["alpha_x"], np.zeros((12, 12))]])
    sol = np.linalg.solve(kkt, np.concatenate([u_minus_C, -c["alpha_x_dot"] @ x_dot]))
    acc = P @ u_minus_C - R @ x_dot
    assert np.abs(R @ x_dot).max() > 1e-3 * np.abs(acc).max()
    np.testing.assert_allclose(acc, sol[:size], atol=1e-10 * np.abs(acc).max())


def test_the_gains_keep_to_their_subspaces(pandas):
    """The self-motion gain N_iᵀ diag(k) N_i meets the self-motion only (it annihilates
    the row-space motions A_i⁺ ż_o), the restricted arm gain the row space only (it
    annihilates Z_i), and the two add up to the scenario's diag(k) on the Z_i and A_i⁺
    directions they keep."""
    arms, qs = pandas
    c = chain_matrices(arms, qs, [np.zeros(7)] * 2)
    basis = rc.manifold_basis(c["A"])
    k = np.linspace(1.0, 7.0, 7)
    for J, A_pinv, Z in zip(c["J"], basis.A_pinv, basis.Z):
        S, T = rc.self_motion_gain(J, k), rc.task_projected_gain(J, k)
        assert np.abs(S @ A_pinv).max() < 1e-12 and np.abs(A_pinv.T @ S).max() < 1e-12
        assert np.abs(T @ Z).max() < 1e-12
        np.testing.assert_allclose(Z.T @ S @ Z, Z.T @ np.diag(k) @ Z, atol=1e-12)
        np.testing.assert_allclose(A_pinv.T @ T @ A_pinv, A_pinv.T @ np.diag(k) @ A_pinv, atol=1e-11)
        assert np.abs(S + T - np.diag(k)).max() > 0.1  # the cross terms are what is dropped


@pytest.fixture(scope="module")
def ur5_chain():
    scenario = load_scenario(name="spatial_choi_closed")
    chain = MakeChainModel(scenario)
    x = choi_configuration(scenario, chain.layout, np.asarray(scenario.object.initial_pose))
    context = chain.plant.CreateDefaultContext()
    rng = np.random.default_rng(3)
    N = ck.manifold_basis(chain.layout, x)
    x_dot = N @ (0.3 * rng.normal(size=6))
    out = []
    for velocity in (np.zeros(18), x_dot):
        cc.set_choi_state(chain.plant, context, chain.layout, x, velocity)
        out.append(cc.chain_terms(chain.plant, context, chain.layout))
    return scenario, chain, out


def test_square_chain_is_todays(ur5_chain):
    """n_1 = n_2 = m = 6 (two UR5s, spatial_choi_closed): the structured N is
    ck.manifold_basis's [A_1⁻¹; A_2⁻¹; I], P and R are closed_chain's, the gains
    (whatever self-motion gains: they vanish) are controller.gain_matrices', and the
    reduced loop's eigenvalues are stability's, none labelled self-motion. Rounding:
    cond(A_i) ~ 10, gains ~1e3."""
    scenario, chain, terms = ur5_chain
    g = choi_gains(scenario)
    loops = []
    for T in terms:  # at rest, and moving on the manifold
        A = [T.alpha_x[:6, :6], T.alpha_x[6:, 6:12]]
        basis = rc.manifold_basis(A)
        assert basis.dimension == 6
        np.testing.assert_allclose(basis.N, ck.manifold_basis(chain.layout, T.x), atol=1e-12)
        P, R = rc.constrained_dynamics(T.M, T.G, T.alpha_x, T.alpha_x_dot)
        np.testing.assert_allclose(P, T.P, atol=1e-12 * np.abs(T.P).max())
        np.testing.assert_allclose(R, T.R, atol=1e-12 * max(np.abs(T.R).max(), 1e-300))
        W = [-T.G[12:, :6], -T.G[12:, 6:]]
        damping = [rc.task_projected_gain(J, g.arm_damping) + rc.self_motion_gain(J, np.full(6, 3.0)) for J in T.J]
        stiffness = [rc.task_projected_gain(J, g.arm_stiffness) + rc.self_motion_gain(J, np.full(6, 9.0))
                     for J in T.J]
        K1, K2 = rc.arm_arm_gains(P, R, (6, 6), 6, damping=damping, stiffness=stiffness,
                                  object_damping=rc.object_columns(T.J, W, object_gain(T, g.object_damping)),
                                  object_stiffness=rc.object_columns(T.J, W, object_gain(T, g.object_stiffness)))
        K1_today, K2_today = gain_matrices(T, g)
        np.testing.assert_allclose(K1, K1_today, atol=1e-10 * np.abs(K1_today).max())
        np.testing.assert_allclose(K2, K2_today, atol=1e-10 * np.abs(K2_today).max())
        loops.append((T, basis, P, R, K1, K2, K1_today, K2_today))
    # The reduced loop is the linearization at rest (R = 0 there).
    T, basis, P, R, K1, K2, K1_today, K2_today = loops[0]
    K_r, D_r, leak = rc.reduced_closed_loop(P, K1, K2, R, basis.N)
    K_today, D_today, _ = stability.reduced_closed_loop(T, K1_today, K2_today, chain.layout)
    modes = rc.labelled_modes(K_r, D_r, basis)
    np.testing.assert_allclose(modes.eigenvalues, stability.second_order_eigenvalues(K_today, D_today),
                               atol=1e-9 * np.abs(modes.eigenvalues).max())
    assert leak < 1e-12 and not np.any(modes.labels == "self_motion")


@pytest.mark.parametrize("pair", ["pandas", "ur5_and_panda"])
def test_zero_self_motion_gains_leave_the_self_motion_marginal(pair, request):
    """With zero self-motion gains the ζ columns of K_r and D_r vanish (to rounding):
    the self-motion is free, a double zero per self-motion coordinate (4 for two
    Pandas, 2 for UR5 + Panda), all of them labelled self-motion and found marginal by
    stability.verdict_of; the object modes are stable; the arms' own gains drop out of
    the loop on the manifold (the arm columns of P K_2 vanish, as on the square chain,
    docs/choi.md). The double zeros are defective: rounding ε in K_r moves them by ~√ε
    (measured 1.5e-7 1/s), and the participations are 0 or 1 to 1.3e-9 (measured)."""
    arms, qs = request.getfixturevalue(pair)
    c = chain_matrices(arms, qs, [np.zeros(arm.n) for arm in arms])
    loop = reduced_loop(c)
    S = loop["basis"].self_motion_columns
    assert np.abs(loop["K_r"][:, S]).max() < 1e-12 * np.abs(loop["K_r"]).max()
    assert np.abs(loop["D_r"][:, S]).max() < 1e-12 * np.abs(loop["D_r"]).max()
    modes = loop["modes"]
    self_motion = modes.of("self_motion")
    assert len(self_motion) == 2 * len(S) == 2 * sum(arm.n - 6 for arm in arms)
    assert np.abs(self_motion).max() < 1e-5
    np.testing.assert_allclose(modes.self_motion_participation[modes.labels == "self_motion"], 1.0, atol=1e-6)
    np.testing.assert_allclose(modes.self_motion_participation[modes.labels == "object"], 0.0, atol=1e-6)
    assert modes.of("object").real.max() < -1.0
    assert stability.verdict_of(modes.eigenvalues)[0] == "marginally_stable"
    assert loop["leak"] < 1e-12
    arm_columns = (loop["P"] @ loop["K2"])[:, : sum(c["sizes"])]
    assert np.abs(arm_columns).max() < 1e-12 * np.abs(loop["P"] @ loop["K2"]).max()


@pytest.mark.parametrize("pair", ["pandas", "ur5_and_panda"])
def test_positive_self_motion_gains_make_the_self_motion_stable(pair, request):
    """Positive self-motion damping and stiffness move the self-motion modes into the
    left half-plane (asymptotically stable), leaving the object modes where they were
    (the object rows of K_r, D_r do not involve ζ under the arm_arm decoupling). A
    self-motion stiffness without damping leaves them on the imaginary axis."""
    arms, qs = request.getfixturevalue(pair)
    c = chain_matrices(arms, qs, [np.zeros(arm.n) for arm in arms])
    free = reduced_loop(c)["modes"]
    loop = reduced_loop(c, self_damping=5.0, self_stiffness=20.0)
    modes = loop["modes"]
    S = loop["basis"].self_motion_columns
    assert np.abs(loop["K_r"][: 6, S]).max() < 1e-12 * np.abs(loop["K_r"]).max()
    assert len(modes.of("self_motion")) == 2 * len(S)
    assert modes.of("self_motion").real.max() < -1.0
    assert stability.verdict_of(modes.eigenvalues)[0] == "asymptotically_stable"
    np.testing.assert_allclose(modes.of("object"), free.of("object"), atol=1e-9 * np.abs(free.of("object")).max())
    np.testing.assert_allclose(modes.self_motion_participation,
                               np.where(modes.labels == "self_motion", 1.0, 0.0), atol=1e-9)
    undamped = reduced_loop(c, self_damping=0.0, self_stiffness=20.0)["modes"].of("self_motion")
    assert np.abs(undamped.real).max() < 1e-9 and np.abs(undamped.imag).min() > 1.0


def test_the_arms_stay_decoupled_on_the_redundant_chain(pandas):
    """C 10 holds with the generalized C 11 at a moving state: (P K_1 + R)_12,
    (P K_1 + R)_21, (P K_2)_12, (P K_2)_21 vanish to rounding. As on the square chain
    (docs/choi.md) the object's row then has no arm columns; unlike it, the arms'
    diagonal blocks do not vanish: they carry the self-motion gains."""
    arms, qs = pandas
    c0 = chain_matrices(arms, qs, [np.zeros(7)] * 2)
    c = chain_matrices(arms, qs, moving_state(c0, seed=4)[1])
    loop = reduced_loop(c, self_damping=5.0, self_stiffness=20.0)
    A1, A2 = loop["P"] @ loop["K1"] + loop["R"], loop["P"] @ loop["K2"]
    scale = np.abs(A1).max() + np.abs(A2).max()
    for A in (A1, A2):
        assert np.abs(A[:7, 7:14]).max() < 1e-12 * scale and np.abs(A[7:14, :7]).max() < 1e-12 * scale
        assert np.abs(A[14:, :14]).max() < 1e-12 * scale
        assert np.abs(A[:7, :7]).max() > 1e-2 * scale and np.abs(A[7:14, 7:14]).max() > 1e-2 * scale
