"""Choi's scheme on the spatial chain (two UR5 arms and a box, docs/conventions.md (the spatial case)): the
closed-chain model against finite differences, Drake's plant and Pinocchio;
the decoupling; the reduced loop against M_eff made without the chain code;
Drake's Linearize against the analysis; short runs of both chains."""

import dataclasses
import json
import math

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize

from coopmanip.diagrams.analysis import linearization as L
from coopmanip.diagrams.analysis.stability import Analyzer, analyze, trajectory_poses
from coopmanip.diagrams.analysis.stability_report import jsonable, write_report
from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.controllers.choi.schedule import ChoiReference, choi_configuration, make_schedule
from coopmanip.diagrams.controllers.choi.wiring import MakeChainModel, chain_layout_of, choi_gains
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.diagrams.station.station import AddPlantWithArmsAndObject
from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi.controller import ChoiDecouplingController
from coopmanip.systems.choi.decoupling import (
    closed_loop_matrices,
    control,
    decoupling_residuals,
    feedforward,
    gain_matrices,
)
from coopmanip.systems.choi.product_of_exponentials import ProductOfExponentials
from coopmanip.systems.choi.task_terms import object_gain
from coopmanip.systems.common.desired_trajectory import minimum_jerk
from coopmanip.systems.common.rotations import rotation_vector, rpy_matrix


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(name="spatial_choi_closed")


@pytest.fixture(scope="module")
def chain(scenario):
    return MakeChainModel(scenario)


@pytest.fixture(scope="module")
def analyzer(scenario):
    return Analyzer(scenario)


def turned(R, w):
    """exp(w^) R."""
    angle = np.linalg.norm(w)
    return (RotationMatrix(AngleAxis(angle, w / angle)).matrix() if angle > 0 else np.eye(3)) @ R


def moved(layout, x, dx, eps):
    """x moved by eps along the velocity coordinates dx: the arms and the
    box's position by eps dx, its orientation by exp(eps w^)."""
    n = layout.n
    y = x.copy()
    y[: 2 * n + 3] += eps * dx[: 2 * n + 3]
    y[2 * n + 3 :] = RollPitchYaw(turned(rpy_matrix(x[2 * n + 3 :]), eps * dx[2 * n + 3 :])).vector()
    return y


def random_states(scenario, layout, count, seed, *, speed=0.3):
    """(x, x') on the manifold: box poses about the start (25 mm, 0.25 rad),
    x' = N z'."""
    rng = np.random.default_rng(seed)
    r0 = np.asarray(scenario.object.initial_pose)
    out = []
    for _ in range(count):
        pose = r0 + rng.uniform(-1, 1, 6) * np.array([0.025] * 3 + [0.25] * 3)
        x = choi_configuration(scenario, layout, pose)
        N = ck.manifold_basis(layout, x)
        out.append((x, N @ (speed * rng.normal(size=6) * np.array([0.1] * 3 + [1.0] * 3))))
    return out


def terms_at(chain, x, xdot, closed=True):
    context = chain.plant.CreateDefaultContext()
    cc.set_choi_state(chain.plant, context, chain.layout, x, xdot)
    return cc.chain_terms(chain.plant, context, chain.layout, closed=closed)


def test_layout(chain):
    layout = chain.layout
    assert (layout.n, layout.m, layout.size(), layout.size(False)) == (6, 6, 18, 12)
    # The RpyFloatingJoint stores (rpy, p) and (w, v): Choi's x_0 is (p, rpy), x_0' (v, w).
    assert list(layout.object_q) == [15, 16, 17, 12, 13, 14]
    assert list(layout.object_v) == [15, 16, 17, 12, 13, 14]


def test_product_of_exponentials_is_the_station_kinematics(chain):
    """The AutoDiffXd kinematics (read once from the station's Pinocchio
    arm at q = 0) give the station's pose, J and J' anywhere, to rounding,
    and AutoDiffXd values equal the float ones."""
    rng = np.random.default_rng(1)
    for kin, arm in zip(chain.layout.kinematics, chain.layout.chains):
        poe = arm.product_of_exponentials
        assert isinstance(poe, ProductOfExponentials)
        for _ in range(5):
            q, v = rng.uniform(-3, 3, 6), rng.normal(size=6)
            R, p = poe.pose(q)
            X = kin.pose(q)
            J, Jdot = poe.jacobian_and_dot(q, v)
            np.testing.assert_allclose(R, X.rotation().matrix(), atol=1e-14)
            np.testing.assert_allclose(p, X.translation(), atol=1e-14)
            np.testing.assert_allclose(J, kin.jacobian(q), atol=1e-14)
            np.testing.assert_allclose(Jdot, kin.jacobian_dot(q, v), atol=1e-13)
            J_ad, Jdot_ad = poe.jacobian_and_dot(InitializeAutoDiff(q).flatten(), v)
            np.testing.assert_allclose(ExtractValue(J_ad), J, atol=1e-14)
            np.testing.assert_allclose(ExtractValue(Jdot_ad), Jdot, atol=1e-14)
            # dJ/dq by AutoDiffXd contracted with v is J'.
            dJ = ExtractGradient(J_ad.flatten()).reshape(6, 6, 6)
            np.testing.assert_allclose(dJ @ v, Jdot, atol=1e-13)


def test_constraint_and_its_jacobians_against_finite_differences(scenario, chain):
    """alpha = 0 on the manifold; alpha_x is its Jacobian in velocity
    coordinates (the box turned by exp(eps w^)); alpha_x' the rate of alpha_x
    along x'; alpha_x = blockdiag(W_i^{-T}) G^T."""
    layout = chain.layout
    eps = 1e-6
    for x, xdot in random_states(scenario, layout, 3, seed=2):
        assert np.abs(ck.alpha(layout, x)).max() < 1e-12
        fd = np.column_stack([(ck.alpha(layout, moved(layout, x, e, eps)) - ck.alpha(layout, moved(layout, x, e, -eps)))
                              / (2 * eps) for e in np.eye(18)])
        Ax = ck.constraint_jacobian(layout, x)
        np.testing.assert_allclose(Ax, fd, atol=1e-8)
        fd_dot = (ck.constraint_jacobian(layout, moved(layout, x, xdot, eps))
                  - ck.constraint_jacobian(layout, moved(layout, x, xdot, -eps))) / (2 * eps)
        np.testing.assert_allclose(ck.constraint_jacobian_dot(layout, x, xdot), fd_dot, atol=1e-8)
        G = ck.grasp_map(layout, x)
        for i in range(2):
            W = -G[12:, 6 * i : 6 * i + 6]
            np.testing.assert_allclose(W.T @ Ax[6 * i : 6 * i + 6], G[:, 6 * i : 6 * i + 6].T, atol=1e-14)


def test_projector_rank_and_null_space(scenario, chain):
    """alpha_x P = 0, rank P = n = 6, P G = 0, P symmetric, P = N (N^T M N)^{-1} N^T,
    alpha_x R = alpha_x'. Rounding: ~1e-15 of max |P| (measured 3e-15)."""
    for x, xdot in random_states(scenario, chain.layout, 4, seed=3):
        T = terms_at(chain, x, xdot)
        scale = np.abs(T.P).max()
        assert np.abs(T.alpha_x @ T.P).max() < 1e-12 * scale
        assert np.abs(T.P @ T.G).max() < 1e-12 * scale
        assert np.abs(T.P - T.P.T).max() < 1e-12 * scale
        sv = np.linalg.svd(T.P, compute_uv=False)
        assert sv[5] > 1e-3 * sv[0] and sv[6] < 1e-12 * sv[0]
        N = ck.manifold_basis(chain.layout, x)
        assert np.abs(T.alpha_x @ N).max() < 1e-13
        np.testing.assert_allclose(N @ np.linalg.inv(N.T @ T.M @ N) @ N.T, T.P, atol=1e-12 * scale)
        np.testing.assert_allclose(T.alpha_x @ T.R, T.alpha_x_dot, atol=1e-12)


def test_accelerations_solve_the_constrained_dynamics(scenario, chain):
    """x'' = P (u - C) - R x' (C 7 corrected) solves M x'' - G F = u - C,
    alpha_x x'' = -alpha_x' x', with R x' not negligible."""
    rng = np.random.default_rng(4)
    for x, xdot in random_states(scenario, chain.layout, 3, seed=4, speed=1.0):
        T = terms_at(chain, x, xdot)
        u = np.concatenate([rng.normal(size=12) * 2.0, np.zeros(6)])
        kkt = np.block([[T.M, -T.G], [T.alpha_x, np.zeros((12, 12))]])
        sol = np.linalg.solve(kkt, np.concatenate([u - T.C, -T.alpha_x_dot @ xdot]))
        acc = T.accelerations(u[:12])
        assert np.abs(T.R @ xdot).max() > 1e-3 * np.abs(acc).max()
        np.testing.assert_allclose(acc, sol[:18], atol=1e-10 * np.abs(acc).max())


def test_reproduces_the_constrained_drake_plant(scenario):
    """P (u - C) - R x' against the SAP plant with its two welds under a test
    torque, the box moving: the velocity change over 100 steps (0.1 s)
    against the model's accelerations summed along the same steps (the
    compliant welds ring about the rigid solution; measured 0.05 %)."""
    builder = DiagramBuilder()
    model = AddPlantWithArmsAndObject(builder, scenario)
    diagram = builder.Build()
    plant = model.plant
    layout = chain_layout_of(scenario, model)
    model_context = plant.CreateDefaultContext()
    x, xdot = random_states(scenario, layout, 1, seed=5, speed=0.3)[0]
    u = np.random.default_rng(5).normal(size=12) * 2.0
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    cc.set_choi_state(plant, context, layout, x, xdot)
    plant.get_actuation_input_port().FixValue(context, u)
    simulator.Initialize()
    h, steps = plant.time_step(), 100
    model_acc = []
    for k in range(steps):
        plant.SetPositions(model_context, plant.GetPositions(context))
        plant.SetVelocities(model_context, plant.GetVelocities(context))
        model_acc.append(cc.chain_terms(plant, model_context, layout).accelerations(u))
        simulator.AdvanceTo((k + 1) * h)
    _, v_end = cc.choi_state(layout, plant.GetPositions(context), plant.GetVelocities(context))
    drake = (v_end - xdot) / (steps * h)
    expected = np.mean(model_acc, axis=0)
    assert np.linalg.norm(drake - expected) < 5e-3 * np.linalg.norm(expected)


def test_decoupled_blocks_vanish(scenario, chain):
    """C 10 (arm_arm) and C 12 (arm_object) blocks vanish to rounding, at rest
    and moving (R != 0); moving, leaving the r_ij terms out breaks C 10."""
    base = choi_gains(scenario)
    for decoupling, keys in (("arm_arm", ("K1_12", "K1_21", "K2_12", "K2_21")),
                             ("arm_object", ("K1_13", "K1_31", "K2_13", "K2_31"))):
        gains = dataclasses.replace(base, decoupling=decoupling)
        for x, xdot in random_states(scenario, chain.layout, 3, seed=6, speed=1.0):
            for v in (xdot, np.zeros(18)):
                T = terms_at(chain, x, v)
                res = decoupling_residuals(T, *gain_matrices(T, gains))
                for key in keys:
                    assert res[key] < 1e-13 * res["scale"], (decoupling, key, res)
            if decoupling == "arm_arm":
                T = terms_at(chain, x, xdot)
                res = decoupling_residuals(T, *gain_matrices(T, gains))
                K1_no_r, _ = gain_matrices(dataclasses.replace(T, R=np.zeros_like(T.R)), gains)
                assert np.linalg.norm((T.P @ K1_no_r + T.R)[:6, 6:12]) > 1e3 * res["K1_12"]


def test_open_chain_gains_are_block_diagonal(scenario, chain):
    x, xdot = random_states(scenario, chain.layout, 1, seed=7)[0]
    T = terms_at(chain, x, xdot, closed=False)
    gains = choi_gains(scenario)
    K1, K2 = gain_matrices(T, gains)
    assert K1.shape == (12, 12)
    for K in (K1, K2):
        assert np.all(K[:6, 6:] == 0) and np.all(K[6:, :6] == 0)
    np.testing.assert_array_equal(np.diag(K2), list(gains.arm_stiffness) * 2)
    np.testing.assert_allclose(T.P, np.linalg.inv(T.M), rtol=1e-12)
    assert np.all(T.R == 0)


def test_feedforward_carries_the_box(scenario, chain):
    """C_hat - C in range(G) = null(P), and W F' = C_0 (the weight and
    w x I_w w)."""
    for x, xdot in random_states(scenario, chain.layout, 2, seed=8, speed=1.0):
        T = terms_at(chain, x, xdot)
        d = feedforward(T) - T.C
        assert np.abs(T.P @ d).max() < 1e-12 * np.abs(T.P).max() * np.abs(d).max()
        F = np.linalg.lstsq(T.G, d, rcond=None)[0]
        np.testing.assert_allclose(T.G @ F, d, atol=1e-11)
        np.testing.assert_allclose(-T.G[12:] @ F, T.C[12:], atol=1e-11)
        assert T.C[14] == pytest.approx(scenario.object.mass * 9.81, rel=1e-12)


def effective_object_inertia(scenario, x, *, maps=False):
    """M_eff = M_0 + sum_i G_i^T H_i G_i, G_i = J_i^{-1} T_i (q_i' = G_i r_o'),
    made without the chain code: M_0 = blockdiag(m I, R I_b R^T) from the
    scenario's box, H_i and J_i (the wrist sensor frame, rows reordered
    linear first) from Drake's plant, T_i = [[I, -p^], [0, I]] the grasp's
    twist map, p = R p_oci^O. With ``maps``, (M_eff, [G_1, G_2])."""
    builder = DiagramBuilder()
    model = AddPlantWithArmsAndObject(builder, scenario)
    plant = model.plant
    context = plant.CreateDefaultContext()
    for i, arm in enumerate(scenario.arms):
        plant.SetPositions(context, model.arm_instances[arm.name], x[6 * i : 6 * i + 6])
    M = plant.CalcMassMatrix(context)
    o = scenario.object
    R = RollPitchYaw(x[15:18]).ToRotationMatrix().matrix()
    M_eff = np.zeros((6, 6))
    M_eff[:3, :3] = o.mass * np.eye(3)
    M_eff[3:, 3:] = R @ o.inertia_tensor() @ R.T
    Gs = []
    for arm in scenario.arms:
        instance = model.arm_instances[arm.name]
        frame = plant.GetFrameByName("wrist_sensor", instance)
        Jw = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame, np.zeros(3),
                                               plant.world_frame(), plant.world_frame())
        v = plant.GetVelocitiesFromArray(instance, np.arange(plant.num_velocities(), dtype=float)).astype(int)
        J = np.vstack([Jw[3:], Jw[:3]])[:, v]
        p = R @ np.asarray(arm.grasp.position)
        S = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
        T = np.block([[np.eye(3), -S], [np.zeros((3, 3)), np.eye(3)]])
        G = np.linalg.solve(J, T)
        M_eff += G.T @ M[np.ix_(v, v)] @ G
        Gs.append(G)
    return (M_eff, Gs) if maps else M_eff


def test_arm_gains_cancel_on_the_spatial_manifold(scenario):
    """The planar finding carries over: with C 11 the arm columns of P K_2
    vanish, diagonal blocks included, and the reduced loop is
    M_eff z'' + D_o z' + K_o z = 0 (K_o, D_o with their rotational rows about
    the box's axes), M_eff made from Drake's arm dynamics alone; the
    eigenvalues do not depend on the arm gains."""
    K_o, D_o = [900.0, 1100.0, 1300.0, 50.0, 3.0, 70.0], [140.0, 160.0, 120.0, 10.0, 0.6, 14.0]
    texts = [f"{{controller: {{choi: {{object_stiffness: {K_o}, object_damping: {D_o}, "
             f"arm_stiffness: {arm_k}, arm_damping: {arm_d}}}}}}}"
             for arm_k, arm_d in (([40, 80, 30, 9, 9, 0.6], [6, 13, 5, 1.5, 1.5, 0.1]),
                                  ([5, 200, 1, 30, 0.5, 3], [20, 1, 9, 0.1, 4, 1]))]
    eigenvalues = []
    for text in texts:
        s = load_scenario(name="spatial_choi_closed", text=text)
        a = Analyzer(s)
        r0 = np.asarray(s.object.initial_pose)
        poses = [r0, r0 + [0.01, -0.02, 0.015, 0.1, -0.05, 0.2]]
        for pose, r in zip(poses, a.analytic_batch(poses, True)):
            x = np.asarray(r["configuration"])
            T = terms_at(a.chain, x, np.zeros(18))
            _, A2 = closed_loop_matrices(T, *gain_matrices(T, a.gains))
            assert np.abs(A2[:, :12]).max() < 1e-12 * np.abs(A2).max()
            M_eff = effective_object_inertia(s, x)
            R = RollPitchYaw(x[15:18]).ToRotationMatrix().matrix()

            def about_the_box_axes(k, R=R):
                G = np.diag(k)
                G[3:, 3:] = R @ np.diag(k[3:]) @ R.T
                return G

            K = np.linalg.solve(M_eff, about_the_box_axes(K_o))
            D = np.linalg.solve(M_eff, about_the_box_axes(D_o))
            np.testing.assert_allclose(object_gain(T, K_o), about_the_box_axes(K_o), rtol=1e-14, atol=1e-12)
            # Rounding: the chain's P to ~1e-15 of its largest entry.
            np.testing.assert_allclose(r["K_r"], K, rtol=0, atol=1e-10 * np.abs(K).max())
            np.testing.assert_allclose(r["D_r"], D, rtol=0, atol=1e-10 * np.abs(D).max())
            assert r["manifold_leak"] < 1e-12
        eigenvalues.append(np.array([r["eigenvalues_analytic"] for r in a.analytic_batch(poses, True)]))
    np.testing.assert_allclose(eigenvalues[1], eigenvalues[0], rtol=1e-10)


def test_arm_object_decoupling_leaves_arm_2_s_gains(scenario):
    """C 12 on the spatial chain, as in the plane: the object's row keeps its
    arm 2 column only, so K_r = M_eff^{-1} G_2^T g_22 G_2 (arm 2's joint
    stiffness seen through its grasp), D_r likewise; the object gains drop
    out, and the 21 block of C 10 vanishes without being imposed (the
    block-row structure, docs/choi.md). Measured at the start: slowest mode
    -0.193 +- 1.54j 1/s, Drake within 0.4 %."""
    text = "{controller: {choi: {decoupling: arm_object, object_stiffness: %s}}}"
    results = []
    for K_o in ("[1000, 1000, 1000, 60, 2.5, 60]", "[300, 2000, 700, 5, 1, 90]"):
        s = load_scenario(name="spatial_choi_closed", text=text % K_o)
        a = Analyzer(s)
        r = a.analytic(s.object.initial_pose, True)
        if not results:
            d = a.add_drake(r)["eigenvalues_drake"]
            assert d["max_relative_error"] < 0.01 and r["verdict_drake"] == r["verdict"] == "asymptotically_stable"
        x = np.asarray(r["configuration"])
        M_eff, (_, G_2) = effective_object_inertia(s, x, maps=True)
        g = choi_gains(s)
        np.testing.assert_allclose(r["K_r"], np.linalg.solve(M_eff, G_2.T @ np.diag(g.arm_stiffness) @ G_2),
                                   rtol=0, atol=1e-10 * np.abs(r["K_r"]).max())
        np.testing.assert_allclose(r["D_r"], np.linalg.solve(M_eff, G_2.T @ np.diag(g.arm_damping) @ G_2),
                                   rtol=0, atol=1e-10 * np.abs(r["D_r"]).max())
        assert r["residuals"]["K2_21"] < 1e-13 * r["residuals"]["scale"]
        assert r["residuals"]["K2_12"] > 0.1 * r["residuals"]["scale"]
        results.append(r["eigenvalues_analytic"])
    np.testing.assert_allclose(results[1], results[0], rtol=1e-10)
    slowest = results[0][np.argmax(results[0].real)]
    assert slowest.real == pytest.approx(-0.193, abs=1e-3) and abs(slowest.imag) == pytest.approx(1.540, abs=1e-3)


def test_drake_linearize_agrees_with_the_analysis(analyzer):
    """The 12 reduced eigenvalues on the closed chain (the start, and on the
    path turned by the yaw) and the 24 of the open chain against the slow
    modes of Drake's linearization of the simulated discrete loop (36
    states): within 1 % (measured 0.62 % closed, 0.73 % open: h |lambda|
    with |lambda| up to 10 1/s), verdicts equal, the weld modes fast and
    stable, the AutoDiffXd Jacobian equal to central differences of the
    update and to Drake's own ``Linearize`` of the reused diagram."""
    s = analyzer.scenario
    lin = analyzer.linearization
    for pose, closed in ((s.object.initial_pose, True), (trajectory_poses(s, 4)[1], True),
                         (s.object.initial_pose, False)):
        r = analyzer.analyze_pose(pose, closed, drake=True, finite_difference=True)
        d = r["eigenvalues_drake"]
        assert len(r["eigenvalues_analytic"]) == (12 if closed else 24)
        assert d["max_relative_error"] < 0.01, d["relative_error"]
        assert d["linearize_vs_finite_difference"] < 1e-7
        assert r["verdict"] == r["verdict_drake"] == "asymptotically_stable"
        if closed:
            assert d["separation"] > 30 and d["fast_max_real_part"] < -100
            assert len(d["slow"]) + len(d["fast"]) == 36
        else:
            assert d["fixture_coupling"] == 0.0 and len(d["fixture"]) == 12
        reference = Linearize(lin.diagram, lin.context, InputPortSelection.kNoInput,
                              OutputPortSelection.kNoOutput, equilibrium_check_tolerance=math.inf).A()
        assert reference.shape == (36, 36)
        A = L.update_jacobian(lin)[0]
        np.testing.assert_allclose(A, reference, rtol=1e-14, atol=1e-14 * np.abs(reference).max())


@pytest.mark.parametrize("object_stiffness, object_damping, verdict, max_real", [
    ("[0, 0, 0, 0, 0, 0]", "[0, 0, 0, 0, 0, 0]", "marginally_stable", 0.0),
    ("[-200, 1000, 1000, 60, 2.5, 60]", "[150, 150, 150, 12, 0.5, 12]", "unstable", 1.171),
])
def test_object_gains_decide_the_closed_chain(object_stiffness, object_damping, verdict, max_real):
    """The arm gains cancel on the manifold, so the object gains alone decide:
    none leave every reduced mode at zero (Drake's within 1e-3 1/s: the
    settled compliant welds), a negative stiffness along x a real mode at
    +1.171 1/s; Drake's verdict the same."""
    s = load_scenario(name="spatial_choi_closed", text=(
        f"{{controller: {{choi: {{object_stiffness: {object_stiffness}, object_damping: {object_damping}}}}}}}"))
    r = Analyzer(s).analyze_pose(s.object.initial_pose, True, drake=True)
    assert r["verdict"] == r["verdict_drake"] == verdict
    assert r["max_real_part"] == pytest.approx(max_real, abs=1e-3)
    assert r["eigenvalues_drake"]["max_real_part"] == pytest.approx(max_real, abs=0.01)
    if verdict == "marginally_stable":
        assert np.abs(r["eigenvalues_analytic"]).max() < 1e-4
        assert np.abs(r["eigenvalues_drake"]["slow"]).max() < 1e-3


def test_open_chain_with_positive_gains_is_asymptotically_stable():
    """P = M^{-1}: the arms' PD loops about the grasp configuration, stable
    for positive gains whatever their sizes; zero stiffness on one joint
    leaves it marginal."""
    for arm_k, expected in (("[40, 80, 30, 9, 9, 0.6]", "asymptotically_stable"),
                            ("[1, 300, 0.5, 20, 0.1, 2]", "asymptotically_stable"),
                            ("[40, 80, 30, 9, 9, 0]", "marginally_stable")):
        s = load_scenario(name="spatial_choi_open", text=f"{{controller: {{choi: {{arm_stiffness: {arm_k}}}}}}}")
        r = Analyzer(s).analytic(s.object.initial_pose, False)
        assert len(r["eigenvalues_analytic"]) == 24
        assert r["verdict"] == expected, r["max_real_part"]


def test_stability_report_has_the_planar_shape(tmp_path):
    s = load_scenario(name="spatial_choi_closed")
    report = analyze(s, at="pose", chains=["closed", "open"])
    out = write_report(report, tmp_path / "st")
    data = json.loads((out / "stability.json").read_text())
    planar = jsonable(analyze(load_scenario(name="choi_closed"), at="pose", drake=False))
    assert set(data) == set(planar)
    for r in data["results"]:
        assert set(planar["results"][0]) <= set(r)
        assert len(r["pose"]) == 6 and len(r["configuration"]) == 18
        assert len(r["eigenvalues_drake"]["fast"]) + len(r["eigenvalues_drake"]["slow"]) == (
            36 if r["chain"] == "closed" else 24)
    assert data["summary"]["closed"]["verdicts"] == {"asymptotically_stable": 1}
    assert data["summary"]["open"]["verdicts"] == {"asymptotically_stable": 1}
    # The Lyapunov condition is only sufficient: lambda_2 = 88 against
    # Lambda_2 = 0.25 at the start.
    assert data["summary"]["closed"]["certified"] == 0
    with pytest.raises(ScenarioError) as info:
        analyze(s, at="pose", pose=[0.0, 0.4, 0.0])
    assert info.value.field == "pose"


def test_controller_system_contract_and_autodiff(scenario, chain):
    """Ports sized from the chain (12, 12, 12, 36), the output equal to
    ``control``, feed-through without state; the AutoDiffXd copy's values
    equal and its gradients equal central differences, moving."""
    gains = choi_gains(scenario)
    system = ChoiDecouplingController(chain.plant, chain.layout, gains)
    assert [system.get_input_port(i).size() for i in range(4)] == [12, 12, 12, 36]
    assert [system.get_output_port(i).size() for i in range(2)] == [6, 6]
    x, xdot = random_states(scenario, chain.layout, 1, seed=9)[0]
    x_d = choi_configuration(scenario, chain.layout, scenario.object.initial_pose)
    desired = np.concatenate([x_d, np.zeros(18)])

    def fix(sys, context, x, xdot, desired):
        for i, name in enumerate(chain.layout.arm_names):
            sys.GetInputPort(f"{name}.estimated_state").FixValue(
                context, np.concatenate([x[6 * i : 6 * i + 6], xdot[6 * i : 6 * i + 6]]))
        sys.GetInputPort("object.estimated_state").FixValue(context, np.concatenate([x[12:], xdot[12:]]))
        sys.GetInputPort("desired_state").FixValue(context, desired)

    def u_of(sys, context):
        return np.concatenate([sys.GetOutputPort(f"{a}.actuation").Eval(context) for a in chain.layout.arm_names])

    context = system.CreateDefaultContext()
    assert context.num_discrete_state_groups() == 0 and context.num_continuous_states() == 0
    fix(system, context, x, xdot, desired)
    u = u_of(system, context)
    np.testing.assert_allclose(u, control(terms_at(chain, x, xdot), gains, x_d, np.zeros(18)), rtol=1e-12, atol=1e-12)
    ad = system.ToAutoDiffXd()
    state = np.concatenate([x, xdot])
    s_ad = InitializeAutoDiff(state).flatten()
    context_ad = ad.CreateDefaultContext()
    fix(ad, context_ad, s_ad[:18], s_ad[18:], np.array([0 * s_ad[0] + v for v in desired]))
    u_ad = u_of(ad, context_ad)
    np.testing.assert_allclose(ExtractValue(u_ad).ravel(), u, rtol=1e-10, atol=1e-10)

    def u_at(y):
        c = system.CreateDefaultContext()
        fix(system, c, y[:18], y[18:], desired)
        return u_of(system, c)

    # Both differentiate with respect to the ports' entries (the box's rpy
    # angles among them, not its rotation vector).
    eps = 1e-6
    fd = np.column_stack([(u_at(state + eps * e) - u_at(state - eps * e)) / (2 * eps) for e in np.eye(36)])
    np.testing.assert_allclose(ExtractGradient(u_ad), fd, rtol=0, atol=1e-6 * np.abs(fd).max())


def test_choi_reference_on_the_spatial_path(scenario, chain):
    """36 entries; x_d on the manifold along the spatial reference scenario's path; x_d' the rate
    of x_d in velocity coordinates (joints and position by differences, the
    box's w from R_d(t + h) R_d(t - h)^T)."""
    reference = ChoiReference(make_schedule(scenario, chain.layout))
    port = reference.GetOutputPort("desired_state")
    assert port.size() == 36
    context = reference.CreateDefaultContext()
    h = 1e-6
    for t in (0.0, 0.9, 2.0, 3.3):
        values = []
        for dt in (-h, 0.0, h):
            context.SetTime(t + dt)
            values.append(port.Eval(context).copy())
        x, xd = values[1][:18], values[1][18:]
        np.testing.assert_allclose(ck.alpha(chain.layout, x), 0.0, atol=1e-11)
        np.testing.assert_allclose(xd[:15], (values[2][:15] - values[0][:15]) / (2 * h), atol=1e-6)
        R_plus, R_minus = (RollPitchYaw(v[15:18]).ToRotationMatrix().matrix() for v in (values[2], values[0]))
        np.testing.assert_allclose(xd[15:], rotation_vector(R_plus @ R_minus.T) / (2 * h), atol=1e-6)
    # At t = 1 s: phi = 2 pi s(1/4) of the minimum-jerk profile, the box on
    # the 50 mm circle in x-z, turned about z by 0.2 sin(phi) (the spatial reference scenario (docs/scenarios.md)).
    context.SetTime(1.0)
    x = port.Eval(context)[:18]
    phi = 2 * math.pi * minimum_jerk(0.25)[0]
    r0 = np.asarray(scenario.object.initial_pose)
    expected = r0 + [0.05 * (math.cos(phi) - 1), 0.0, 0.05 * math.sin(phi), 0.0, 0.0, 0.2 * math.sin(phi)]
    np.testing.assert_allclose(x[12:], expected, atol=1e-12)


def test_spatial_fields_are_validated():
    for text, field in (
        ("{controller: {choi: {object_stiffness: [1, 1, 1]}}}", "controller.choi.object_stiffness"),
        (("{controller: {choi: {mode: switch, schedule: {approach_offset: {arm_a: [0, 0, 0, 0, 0, 0], "
          "arm_b: [0, 0, 0, 0, 0, 0]}, goal_pose: [0, 0.4, 0]}}}}"), "controller.choi.schedule.goal_pose"),
    ):
        with pytest.raises(ScenarioError) as info:
            load_scenario(name="spatial_choi_closed", text=text)
        assert info.value.field == field


def test_per_joint_fields_are_checked_against_the_arms_models():
    """One entry per joint of the arm's model, checked when the station is
    built (the loader cannot know the models' joints): a planar-sized gain or
    offset on the UR5s is refused by name, before anything runs."""
    for text, field in (
        ("{controller: {choi: {arm_damping: [1, 2, 3]}}}", "controller.choi.arm_damping"),
        (("{controller: {choi: {mode: open, schedule: {approach_offset: {arm_a: [0.1, 0.1, 0.1], "
          "arm_b: [0, 0, 0, 0, 0, 0]}}}}}"), "controller.choi.schedule.approach_offset.arm_a"),
    ):
        with pytest.raises(ScenarioError) as info:
            MakeCooperativeDiagram(load_scenario(name="spatial_choi_closed", text=text))
        assert info.value.field == field, info.value


def test_closed_chain_run_holds_the_grasp():
    """spatial_choi_closed, the first 0.6 s of the path (coop simulate's
    wiring): the welds hold to a micrometre (measured 0.35 um over the whole
    4 s), the box follows the moving path within 2 mm and 0.01 rad there
    (the law has no x_d'' feedforward: the lag is M_eff x_d'' / K_o)."""
    s = load_scenario(name="spatial_choi_closed", text="{duration: 0.6}")
    log, summary, _ = run(s)
    assert summary["max_grasp_violation_m"] < 1e-6
    assert summary["max_grasp_angle_violation_rad"] < 1e-6
    assert summary["closed_chain_max_object_error_m"] < 2e-3
    assert summary["closed_chain_max_object_angle_error_rad"] < 1e-2
    desired = log["choi.reference.desired_state"]
    assert np.linalg.norm(desired[-1, 12:15] - desired[0, 12:15]) > 5e-3  # the path moved
    assert abs(desired[-1, 17]) > 0.02  # and turned


def test_open_chain_run_reaches_the_grasp_with_the_box_locked():
    """spatial_choi_open shortened: free arms from the offset start to the
    grasp in 0.6 s, then held; the box stays in its locked fixture. The
    slowest modes (-1.5403 +- 4.0411j 1/s, damping ratio 0.36) overshoot after the
    approach: measured 0.036 rad at its end, 0.091 at 0.8 s, 0.030 at 1.6 s."""
    s = load_scenario(name="spatial_choi_open",
                      text="{duration: 1.6, controller: {choi: {schedule: {approach_time: 0.6}}}}")
    log, summary, _ = run(s)
    assert summary["open_chain_object_drift_m"] == 0.0
    assert summary["max_grasp_violation_m"] is None
    t = log["time"]
    desired = log["choi.reference.desired_state"]
    q = np.hstack([log[f"{arm}.state_estimated"][:, :6] for arm in s.arm_names()])
    error = np.abs(q - desired[:, :12]).max(axis=1)
    assert np.abs(q[0] - desired[-1, :12]).max() > 0.25  # the offset start
    hold = t >= 0.6
    assert error[hold].max() < 0.12
    assert summary["open_chain_final_joint_error_rad"] == pytest.approx(error[-1])
    assert error[-1] < 0.05 and error[-1] < 0.4 * error[hold].max()
