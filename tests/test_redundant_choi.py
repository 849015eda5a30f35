"""Choi's closed chain with redundant arms (issue 18, docs/redundant_arms.md): two Franka Pandas
(7 joints, m = 6) and a UR5 with a Panda (6 and 7) holding the 2 kg box, through the same chain,
controller and analysis as the square arms (systems/choi/): the manifold basis of dimension
6 + Σ(n_i − 6), P and R, the self-motion gains, ``coop stability``'s labelled modes (marginal with
zero self-motion gains, stable with positive ones) and Drake's ``Linearize`` of the simulated
diagram against them. The Pandas are the station's, from their model file through their arm kind
(base welded, one actuator per joint, the fingers welded), and the numbers those of the shipped
scenarios panda_choi_closed and panda_choi_open."""

import copy

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractValue, InitializeAutoDiff
from pydrake.math import RollPitchYaw
from redundant_arm_models import mass_matrix, pinocchio_model
from test_spatial_choi import turned

from coopmanip.diagrams.analysis.stability import Analyzer
from coopmanip.diagrams.analysis.stability_report import table
from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.controllers.choi.schedule import choi_configuration
from coopmanip.diagrams.controllers.choi.wiring import CHOI, MakeChainModel, choi_gains
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.systems.arms import null_space as ns
from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi.controller import ChoiDecouplingController, ChoiGains
from coopmanip.systems.choi.decoupling import closed_loop_matrices, decoupling_residuals, gain_matrices
from coopmanip.systems.choi.redundant_chain import arm_gain, labelled_modes
from coopmanip.systems.choi.stability import reduced_closed_loop, verdict_of
from coopmanip.systems.common.rotations import rpy_matrix


def without_self_motion_gains(scenario):
    s = copy.deepcopy(scenario)
    s.controller.choi.self_motion_damping, s.controller.choi.self_motion_stiffness = [], []
    return s


@pytest.fixture(scope="module")
def pandas():
    """(scenario, chain, x): two Pandas holding the box at its start, x by the schedule's inverse kinematics."""
    scenario = load_scenario(name="panda_choi_closed")
    chain = MakeChainModel(scenario)
    return scenario, chain, choi_configuration(scenario, chain.layout, np.asarray(scenario.object.initial_pose))


@pytest.fixture(scope="module")
def ur5_and_panda(pandas):
    """Arm A the UR5 of spatial_choi_closed, arm B the Panda of the pair."""
    scenario = copy.deepcopy(pandas[0])
    scenario.arms[0] = load_scenario(name="spatial_choi_closed").arms[0]
    chain = MakeChainModel(scenario)
    return scenario, chain, choi_configuration(scenario, chain.layout, np.asarray(scenario.object.initial_pose))


@pytest.fixture(scope="module")
def analyses(pandas):
    """The closed chain at the start analysed with the scenario's self-motion gains and with none,
    and the open chain (``coop stability``'s Analyzer, Drake's Linearize included)."""
    scenario = pandas[0]
    pose = np.asarray(scenario.object.initial_pose)
    with_gains = Analyzer(scenario)
    zero = Analyzer(without_self_motion_gains(scenario))
    return {"gains": with_gains.analyze_pose(pose, True), "zero": zero.analyze_pose(pose, True),
            "open": Analyzer(load_scenario(name="panda_choi_open")).analyze_pose(pose, False)}


def moved(layout, x, dx, eps):
    """x moved by eps along the velocity coordinates dx (the box turned by exp(eps w^))."""
    a = layout.num_arm_joints
    y = x.copy()
    y[: a + 3] += eps * dx[: a + 3]
    y[a + 3 :] = RollPitchYaw(turned(rpy_matrix(x[a + 3 :]), eps * dx[a + 3 :])).vector()
    return y


def terms_at(chain, x, xdot):
    context = chain.plant.CreateDefaultContext()
    cc.set_choi_state(chain.plant, context, chain.layout, x, xdot)
    return cc.chain_terms(chain.plant, context, chain.layout)


def test_layout_and_mass_matrix(pandas, ur5_and_panda):
    """The layout holds arms of any size: 7 + 7 + 6 and 6 + 7 + 6 velocity coordinates; the
    Pandas' blocks of the chain's M are Pinocchio's CRBA of the arm's own model, to rounding."""
    _, chain, x = pandas
    layout = chain.layout
    assert layout.arm_sizes == (7, 7) and layout.size() == 20 and layout.size(False) == 14
    assert ur5_and_panda[1].layout.arm_sizes == (6, 7) and ur5_and_panda[1].layout.size() == 19
    with pytest.raises(ValueError, match="6 and 7 joints"):
        ur5_and_panda[1].layout.n  # noqa: B018 - the property raises
    T = terms_at(chain, x, np.zeros(20))
    model = pinocchio_model()
    data = model.createData()
    for q, o in zip(ck.split_arms(layout, x), ((0, 7), (7, 14))):
        H = mass_matrix(model, data, q)
        np.testing.assert_allclose(T.M[o[0] : o[1], o[0] : o[1]], H, atol=1e-12 * np.abs(H).max())


@pytest.mark.parametrize("pair", ["pandas", "ur5_and_panda"])
def test_constraint_manifold_and_constrained_dynamics(pair, request):
    """alpha = 0 at the configuration; alpha_x is its Jacobian and alpha_x' the rate of alpha_x
    (central differences in velocity coordinates); alpha_x N = 0 with d = 6 + Σ(n_i − 6) (8 for two
    Pandas, 7 for UR5 + Panda), N of full rank; P: alpha_x P = 0, P G = 0, symmetric, rank d,
    = N (NᵀMN)⁻¹Nᵀ; alpha_x R = alpha_x'; and x'' = P (u − C) − R x' solves the KKT system with
    R x' not negligible (a moving state). Rounding: entries ~1 to ~20, so 1e-12 relative; the
    differences (eps 1e-6) to 1e-8."""
    _, chain, x = request.getfixturevalue(pair)
    layout = chain.layout
    d = 6 + sum(n - 6 for n in layout.arm_sizes)
    assert np.abs(ck.alpha(layout, x)).max() < 1e-11
    N0 = ck.manifold_basis(layout, x)
    x_dot = N0 @ (0.3 * np.random.default_rng(1).normal(size=d))
    T = terms_at(chain, x, x_dot)
    size, eps = layout.size(), 1e-6
    fd = np.column_stack([(ck.alpha(layout, moved(layout, x, e, eps)) - ck.alpha(layout, moved(layout, x, e, -eps)))
                          / (2 * eps) for e in np.eye(size)])
    np.testing.assert_allclose(T.alpha_x, fd, atol=1e-8)
    fd_dot = (ck.constraint_jacobian(layout, moved(layout, x, x_dot, eps))
              - ck.constraint_jacobian(layout, moved(layout, x, x_dot, -eps))) / (2 * eps)
    np.testing.assert_allclose(T.alpha_x_dot, fd_dot, atol=1e-8)
    N = ck.manifold_basis(layout, x, J=T.J, p=T.p_oc)
    assert N.shape == (size, d) and np.linalg.matrix_rank(N) == d
    assert np.abs(T.alpha_x @ N).max() < 1e-13
    P, R, G, M = T.P, T.R, T.G, T.M
    scale = np.abs(P).max()
    assert np.abs(T.alpha_x @ P).max() < 1e-12 * scale and np.abs(P @ G).max() < 1e-12 * scale
    assert np.abs(P - P.T).max() < 1e-12 * scale
    sv = np.linalg.svd(P, compute_uv=False)
    assert sv[d - 1] > 1e-4 * sv[0] and sv[d] < 1e-12 * sv[0]
    np.testing.assert_allclose(N @ np.linalg.solve(N.T @ M @ N, N.T), P, atol=1e-12 * scale)
    np.testing.assert_allclose(T.alpha_x @ R, T.alpha_x_dot, atol=1e-12 * np.abs(T.alpha_x_dot).max())
    rng = np.random.default_rng(2)
    u_minus_C = np.concatenate([rng.normal(size=size - 6) * 2.0, rng.normal(size=6)])
    kkt = np.block([[M, -G], [T.alpha_x, np.zeros((12, 12))]])
    sol = np.linalg.solve(kkt, np.concatenate([u_minus_C, -T.alpha_x_dot @ x_dot]))
    acc = P @ u_minus_C - R @ x_dot
    assert np.abs(R @ x_dot).max() > 1e-3 * np.abs(acc).max()
    np.testing.assert_allclose(acc, sol[:size], atol=1e-10 * np.abs(acc).max())


def test_square_arms_keep_the_inverse_basis():
    """For n_i = m (two UR5s, spatial_choi_closed) the structured basis [[A_1⁺, Z_1, 0], …] is
    [A_1⁻¹; A_2⁻¹; I] (A⁺ = A⁻¹, no Z): the redundant formula gives the square one's N to
    rounding (cond(A_i) ~ 10), and no mode is labelled self-motion."""
    scenario = load_scenario(name="spatial_choi_closed")
    chain = MakeChainModel(scenario)
    x = choi_configuration(scenario, chain.layout, np.asarray(scenario.object.initial_pose))
    Ax = ck.constraint_jacobian(chain.layout, x)
    N_redundant = ck._structured_basis([Ax[:6, :6], Ax[6:, 6:12]], chain.layout.offsets(), 6)
    np.testing.assert_allclose(N_redundant, ck.manifold_basis(chain.layout, x), atol=1e-12)
    r = Analyzer(scenario).analytic(scenario.object.initial_pose, True)
    assert set(r["mode_labels"]) == {"object"}


def test_the_gains_keep_to_their_subspaces(pandas):
    """The self-motion gain N_iᵀ diag(k) N_i meets the self-motion only (it annihilates the
    row-space motions A_i⁺ z_o), the restricted arm gain the row space only (it annihilates Z_i),
    and the two add up to diag(k) on the Z_i and A_i⁺ directions they keep; for a square J the
    arm gain is diag(k) itself. The AutoDiffXd gains equal the float ones."""
    _, chain, x = pandas
    T = terms_at(chain, x, np.zeros(20))
    k = np.linspace(1.0, 7.0, 7)
    m = 6
    for i, J in enumerate(T.J):
        A = T.alpha_x[i * m : (i + 1) * m, 7 * i : 7 * (i + 1)]
        A_pinv, Z = ns.pseudo_inverse(A), ns.null_space_basis(A)
        S, R = arm_gain(J, np.zeros(7), k), arm_gain(J, k)
        assert np.abs(S @ A_pinv).max() < 1e-12 and np.abs(A_pinv.T @ S).max() < 1e-12
        assert np.abs(R @ Z).max() < 1e-12
        np.testing.assert_allclose(Z.T @ S @ Z, Z.T @ np.diag(k) @ Z, atol=1e-12)
        np.testing.assert_allclose(A_pinv.T @ R @ A_pinv, A_pinv.T @ np.diag(k) @ A_pinv, atol=1e-11)
        assert np.abs(S + R - np.diag(k)).max() > 0.1  # the cross terms are what is dropped
        J_ad = InitializeAutoDiff(J.ravel()).reshape(J.shape)
        np.testing.assert_allclose(ExtractValue(arm_gain(J_ad, k, 2 * k)).reshape(7, 7), arm_gain(J, k, 2 * k),
                                   atol=1e-12)
    assert np.array_equal(arm_gain(np.eye(6), k[:6], ()), np.diag(k[:6]))


def test_zero_self_motion_gains_leave_the_self_motion_marginal(analyses):
    """coop stability with the self-motion gains empty: the zeta columns of K_r and D_r vanish (to
    rounding), so the self-motion is free: a double zero per self-motion coordinate, 4 modes
    labelled self-motion, within 1e-5 of zero (defective double zeros: rounding eps in K_r moves
    them by ~sqrt(eps), measured 1.5e-7 1/s), and the analysis finds the loop marginally stable on
    its own; so does Drake's Linearize (its slow modes there within 2e-4 1/s of zero, measured,
    against the verdict's floor of 1e-2). The object modes stay stable (slowest -1.99 1/s)."""
    r = analyses["zero"]
    S = np.arange(6, 8)
    assert np.abs(r["K_r"][:, S]).max() < 1e-12 * np.abs(r["K_r"]).max()
    assert np.abs(r["D_r"][:, S]).max() < 1e-12 * np.abs(r["D_r"]).max()
    labels, eig = np.array(r["mode_labels"]), np.asarray(r["eigenvalues_analytic"])
    assert (labels == "self_motion").sum() == 4 and np.abs(eig[labels == "self_motion"]).max() < 1e-5
    assert eig[labels == "object"].real.max() == pytest.approx(-1.989, abs=1e-3)  # measured -1.9892
    assert r["verdict"] == "marginally_stable" and r["verdict_drake"] == "marginally_stable"
    drake_slow = np.asarray(r["eigenvalues_drake"]["slow"])
    assert np.abs(drake_slow[labels == "self_motion"]).max() < 1e-3


def test_positive_self_motion_gains_make_the_self_motion_stable(analyses):
    """The scenario's self-motion gains (5 N m s/rad, 20 N m/rad per joint) move the self-motion
    modes into the left half-plane (-5.27 to -16.6 1/s, measured) and leave the object modes where
    they were (the object rows of K_r, D_r do not involve zeta under the arm_arm decoupling);
    asymptotically stable, and Drake's Linearize of the simulated discrete diagram agrees: every
    slow mode within 1 % (0.93 % measured at h = 0.5 ms: the difference is the sampling's, 1.9 %
    at 1 ms, 0.46 % at 0.25 ms), the weld's modes 80 times faster."""
    r, zero = analyses["gains"], analyses["zero"]
    labels, eig = np.array(r["mode_labels"]), np.asarray(r["eigenvalues_analytic"])
    assert np.abs(r["K_r"][:6, 6:]).max() < 1e-12 * np.abs(r["K_r"]).max()
    self_motion = eig[labels == "self_motion"]
    assert len(self_motion) == 4 and self_motion.real.max() < -5.0 and self_motion.real.min() > -17.0
    zero_eig = np.asarray(zero["eigenvalues_analytic"])[np.array(zero["mode_labels"]) == "object"]
    np.testing.assert_allclose(eig[labels == "object"], zero_eig, atol=1e-9 * np.abs(zero_eig).max())
    assert r["verdict"] == r["verdict_drake"] == "asymptotically_stable"
    drake = r["eigenvalues_drake"]
    assert drake["max_relative_error"] < 0.01 and drake["separation"] > 50


def test_self_motion_stiffness_alone_is_undamped(pandas):
    """Self-motion stiffness without damping: the self-motion modes on the imaginary axis
    (|Re| < 1e-9), oscillating (|Im| > 1 rad/s); the reduced loop from the chain at rest."""
    scenario, chain, x = pandas
    T = terms_at(chain, x, np.zeros(20))
    gains = ChoiGains(arm_damping=scenario.controller.choi.arm_damping,
                      arm_stiffness=scenario.controller.choi.arm_stiffness,
                      object_damping=scenario.controller.choi.object_damping,
                      object_stiffness=scenario.controller.choi.object_stiffness,
                      self_motion_stiffness=[20.0] * 7)
    K1, K2 = gain_matrices(T, gains)
    K_r, D_r, leak = reduced_closed_loop(T, K1, K2, chain.layout)
    modes = labelled_modes(K_r, D_r, np.concatenate(ck.self_motion_columns(chain.layout)))
    undamped = modes.of("self_motion")
    assert leak < 1e-12 and len(undamped) == 4
    assert np.abs(undamped.real).max() < 1e-9 and np.abs(undamped.imag).min() > 1.0
    assert verdict_of(modes.eigenvalues)[0] == "marginally_stable"


def test_the_open_chain_of_free_pandas(analyses):
    """panda_choi_open: the free arms' joint-space gains act whole (28 modes, -0.675 +- 2.7j to
    -7.7 +- 5.7j 1/s, measured), asymptotically stable, Drake within 0.5 % (0.32 % measured at
    h = 0.5 ms)."""
    r = analyses["open"]
    eig = np.asarray(r["eigenvalues_analytic"])
    assert len(eig) == 28 and set(r["mode_labels"]) == {"arm"}
    assert eig.real.max() == pytest.approx(-0.675, abs=1e-3) and eig.real.min() > -8.0  # measured -0.6748
    assert r["verdict"] == r["verdict_drake"] == "asymptotically_stable"
    assert r["eigenvalues_drake"]["max_relative_error"] < 0.005


def test_the_arms_stay_decoupled_on_the_redundant_chain(pandas):
    """C 10 holds with C 11 for any block sizes at a moving state: (P K_1 + R)_12, _21, (P K_2)_12,
    _21 vanish to rounding, absolute and relative. As on the square chain (docs/choi.md) the
    object's row then has no arm columns; unlike it, the arms' diagonal blocks do not vanish: they
    carry the self-motion gains."""
    scenario, chain, x = pandas
    x_dot = ck.manifold_basis(chain.layout, x) @ (0.3 * np.random.default_rng(4).normal(size=8))
    T = terms_at(chain, x, x_dot)
    K1, K2 = gain_matrices(T, choi_gains(scenario, chain.layout))
    res = decoupling_residuals(T, K1, K2)
    for key in ("K1_12", "K1_21", "K2_12", "K2_21"):
        assert res[key] < 1e-12 * res["scale"] and res[key] < 1e-10
    A1, A2 = closed_loop_matrices(T, K1, K2)
    scale = np.abs(A1).max() + np.abs(A2).max()
    for A in (A1, A2):
        assert np.abs(A[14:, :14]).max() < 1e-12 * scale
        assert np.abs(A[:7, :7]).max() > 1e-2 * scale and np.abs(A[7:14, 7:14]).max() > 1e-2 * scale


def test_the_controller_system_runs_the_redundant_chain(pandas):
    """ChoiDecouplingController on the Panda chain: 7 torques per arm; its AutoDiffXd copy (what
    Linearize converts) gives the double system's torques at a moving state off the desired one."""
    scenario, chain, x = pandas
    system = ChoiDecouplingController(chain.plant, chain.layout, choi_gains(scenario, chain.layout),
                                      model_owner=chain)
    x_dot = ck.manifold_basis(chain.layout, x) @ (0.2 * np.random.default_rng(5).normal(size=8))
    desired = np.concatenate([x, np.zeros(20)])
    desired[:14] += 0.01
    outputs = []
    for s in (system, system.ToAutoDiffXd()):
        context = s.CreateDefaultContext()
        for i, name in enumerate(chain.layout.arm_names):
            q, v = ck.split_arms(chain.layout, x)[i], ck.split_arms(chain.layout, x_dot)[i]
            s.GetInputPort(f"{name}.estimated_state").FixValue(context, np.concatenate([q, v]))
        s.GetInputPort("object.estimated_state").FixValue(context, np.concatenate([x[14:], x_dot[14:]]))
        s.GetInputPort("desired_state").FixValue(context, desired)
        u = [s.GetOutputPort(f"{name}.actuation").Eval(context) for name in chain.layout.arm_names]
        outputs.append(np.concatenate([ExtractValue(ui).ravel() if ui.dtype == object else ui for ui in u]))
    assert outputs[0].shape == (14,) and np.abs(outputs[0]).max() > 0.1
    np.testing.assert_allclose(outputs[1], outputs[0], rtol=1e-10, atol=1e-10)


def test_self_motion_gains_are_checked_against_the_arms(pandas):
    """controller.choi.self_motion_*: for n = m (two UR5s) they must be empty, refused when the
    station is built (the loader cannot know the arms' joints) naming the field; for the Pandas
    one per joint; the arm_object decoupling (C 12) is refused for redundant arms."""
    ur5 = load_scenario(name="spatial_choi_closed",
                        text="{controller: {choi: {self_motion_damping: [1, 1, 1, 1, 1, 1]}}}")
    chain = MakeChainModel(load_scenario(name="spatial_choi_closed"))
    with pytest.raises(ScenarioError) as info:
        CHOI.check_path(ur5, chain.model)
    assert info.value.field == "controller.choi.self_motion_damping" and "n = m = 6" in str(info.value)
    scenario, panda_chain, _ = pandas
    for change, field in (({"self_motion_stiffness": [1.0] * 6}, "controller.choi.self_motion_stiffness"),
                          ({"decoupling": "arm_object"}, "controller.choi.decoupling")):
        s = copy.deepcopy(scenario)
        for key, value in change.items():
            setattr(s.controller.choi, key, value)
        with pytest.raises(ScenarioError) as info:
            choi_gains(s, panda_chain.layout)
        assert info.value.field == field
    assert choi_gains(scenario, panda_chain.layout).self_motion_damping == (5.0,) * 7


def test_coop_stability_table_labels_the_self_motion(analyses, pandas):
    """The printed table lists, under a redundant chain's line, the object and the self-motion
    modes apart (their number and slowest); a square chain's has no such lines."""
    report = {"at": "pose", "pose_names": ["x", "y", "z", "roll", "pitch", "yaw"], "elapsed_s": 0.0,
              "results": [analyses["gains"]]}
    text = table(report)
    assert "self_motion modes (4): max Re -5.2" in text and "object modes (12): max Re -1.9892" in text
    square = Analyzer(load_scenario(name="spatial_choi_closed")).analytic(pandas[0].object.initial_pose, True)
    assert "self_motion modes" not in table({**report, "results": [square]})
