"""The closed-chain model of C 1-7 (systems/choi/closed_chain.py) against Drake."""

import copy

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from coopmanip.diagrams.controllers.choi.schedule import choi_configuration
from coopmanip.diagrams.controllers.choi.wiring import MakeChainModel, chain_layout_of
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.station.station import AddPlantWithArmsAndObject
from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi.task_terms import configuration_error


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(name="choi_closed")


@pytest.fixture(scope="module")
def chain(scenario):
    return MakeChainModel(scenario)


def random_states(scenario, layout, count, seed, *, speed=0.3):
    """(x, x') on the manifold: object poses about the start, x' = N z'."""
    rng = np.random.default_rng(seed)
    r0 = np.asarray(scenario.object.initial_pose)
    out = []
    while len(out) < count:
        pose = r0 + rng.uniform(-1, 1, 3) * np.array([0.025, 0.025, 0.25])
        x = choi_configuration(scenario, layout, pose)
        N = ck.manifold_basis(layout, x)
        out.append((x, N @ (speed * rng.normal(size=3) * np.array([0.1, 0.1, 1.0]))))
    return out


def terms_at(chain, x, xdot, closed=True):
    context = chain.plant.CreateDefaultContext()
    cc.set_choi_state(chain.plant, context, chain.layout, x, xdot)
    return cc.chain_terms(chain.plant, context, chain.layout, closed=closed)


def test_layout_of_the_reference_station(chain):
    layout = chain.layout
    assert layout.arm_names == ("arm_a", "arm_b")
    assert [list(q) for q in layout.arm_q] == [[0, 1, 2], [3, 4, 5]]
    assert list(layout.object_q) == [6, 7, 8]
    np.testing.assert_allclose(layout.joint_damping[0], 0.005)


def test_angles_count_modulo_two_pi(scenario, chain):
    """alpha and C 8's configuration error take every angle modulo 2 pi (the task space's
    wrapping): a joint or the object turned by a whole turn is where it was; a small offset
    across the +-pi cut stays small. Float and AutoDiffXd alike."""
    layout = chain.layout
    (x, xdot), = random_states(scenario, layout, 1, seed=7)
    T = terms_at(chain, x, xdot)
    turned = x.copy()
    turned[1] += 2 * np.pi
    turned[8] -= 4 * np.pi
    assert np.abs(ck.alpha(layout, turned)).max() < 1e-12
    np.testing.assert_allclose(configuration_error(T, turned), 0.0, atol=1e-12)
    x_ad = InitializeAutoDiff(turned).flatten()
    np.testing.assert_allclose(ExtractValue(ck.alpha(layout, x_ad)).ravel(), 0.0, atol=1e-12)
    # Across the cut: the object at theta and its desired angle at theta + 2 pi - 0.01.
    desired = x.copy()
    desired[8] += 2 * np.pi - 0.01
    assert configuration_error(T, desired)[8] == pytest.approx(0.01, abs=1e-12)


def test_constraint_and_its_jacobians_against_finite_differences(scenario, chain):
    layout = chain.layout
    for x, xdot in random_states(scenario, layout, 4, seed=1):
        assert np.abs(ck.alpha(layout, x)).max() < 1e-12
        eps = 1e-6
        fd = np.column_stack([
            (ck.alpha(layout, x + eps * e) - ck.alpha(layout, x - eps * e)) / (2 * eps) for e in np.eye(9)
        ])
        Ax = ck.constraint_jacobian(layout, x)
        np.testing.assert_allclose(Ax, fd, atol=1e-8)
        # alpha_x' = d/dt alpha_x along x' (C 5).
        fd_dot = (ck.constraint_jacobian(layout, x + eps * xdot)
                  - ck.constraint_jacobian(layout, x - eps * xdot)) / (2 * eps)
        np.testing.assert_allclose(ck.constraint_jacobian_dot(layout, x, xdot), fd_dot, atol=1e-7)
        # alpha_x = blockdiag(L_1^{-1}, L_2^{-1}) G^T: the grasp map is the
        # constraint's (ideal constraint forces).
        G = ck.grasp_map(layout, x)
        for i in range(2):
            W = -G[6:, 3 * i : 3 * i + 3]
            np.testing.assert_allclose(W.T @ Ax[3 * i : 3 * i + 3], G[:, 3 * i : 3 * i + 3].T, atol=1e-14)


def test_projector_rank_and_null_space(scenario, chain):
    """alpha_x P = 0, rank P = n, P symmetric, P G = 0 (docs/choi.md).

    Rounding level here is ~1e-10 of max |P|: the formula of C 7 subtracts
    two terms of the size of M^{-1}, whose object-rotation entry is
    1 / I_o = 1.3e5 (kg m^2)^-1, to leave entries of order 10."""
    for x, xdot in random_states(scenario, chain.layout, 6, seed=2):
        T = terms_at(chain, x, xdot)
        scale = np.abs(T.P).max()
        assert np.abs(T.alpha_x @ T.P).max() < 1e-8 * scale
        assert np.abs(T.P @ T.G).max() < 1e-8 * scale
        assert np.abs(T.P - T.P.T).max() < 1e-8 * scale
        sv = np.linalg.svd(T.P, compute_uv=False)
        assert sv[2] > 1e-3 * sv[0] and sv[3] < 1e-8 * sv[0]
        # P = N (N^T M N)^{-1} N^T with N a basis of null(alpha_x).
        N = ck.manifold_basis(chain.layout, x)
        np.testing.assert_allclose(N @ np.linalg.inv(N.T @ T.M @ N) @ N.T, T.P, atol=1e-9 * scale)


def test_mass_matrix_and_bias(scenario, chain):
    x = choi_configuration(scenario, chain.layout, scenario.object.initial_pose)
    T = terms_at(chain, x, np.zeros(9))
    assert np.all(T.M[:3, 3:] == 0) and np.all(T.M[3:6, 6:] == 0)
    m, g = scenario.object.mass, 9.81
    np.testing.assert_allclose(np.diag(T.M[6:, 6:]), [m, m, scenario.object.inertia_tensor()[1, 1]], rtol=1e-12)
    # At rest C is the weight: the object's is (0, m g, 0) (C 1c, Drake's gravity).
    np.testing.assert_allclose(T.C[6:], [0, m * g, 0], atol=1e-12)
    # Reflected rotor inertia 0.02 kg m^2 is on the diagonal of H_i.
    assert np.all(np.diag(T.M[:6, :6]) > 0.02)


def test_accelerations_match_the_lagrange_multiplier_solution(scenario, chain):
    """x'' = P (u - C) - R x' (C 7 corrected) solves the KKT system
    M x'' - G F = u - C, alpha_x x'' = -alpha_x' x'."""
    rng = np.random.default_rng(3)
    for x, xdot in random_states(scenario, chain.layout, 4, seed=3, speed=1.0):
        T = terms_at(chain, x, xdot)
        u = np.concatenate([rng.normal(size=6) * 0.2, np.zeros(3)])
        kkt = np.block([[T.M, -T.G], [T.alpha_x, np.zeros((6, 6))]])
        sol = np.linalg.solve(kkt, np.concatenate([u - T.C, -T.alpha_x_dot @ xdot]))
        acc = T.accelerations(u[:6])
        assert np.abs(T.R @ xdot).max() > 1e-3 * np.abs(acc).max()  # R matters here
        np.testing.assert_allclose(acc, sol[:9], atol=1e-9 * np.abs(acc).max())


@pytest.mark.parametrize("speed", [0.0, 0.3])
def test_reproduces_the_constrained_drake_plant(scenario, speed):
    """P (u - C) - R x' against the discrete SAP plant with its weld
    constraints under a test torque. The compliant weld rings (~100 Hz) about
    the rigid solution, so the velocity change over 120 steps (60 ms) is
    compared with the model's accelerations summed along the same steps
    (over 20 steps the ringing alone leaves up to 5 %)."""
    s = copy.deepcopy(scenario)
    builder = DiagramBuilder()
    model = AddPlantWithArmsAndObject(builder, s)
    diagram = builder.Build()
    plant = model.plant
    layout = chain_layout_of(s, model)
    model_context = plant.CreateDefaultContext()
    rng = np.random.default_rng(4 + int(10 * speed))
    x, xdot = random_states(s, layout, 1, seed=5, speed=speed)[0]
    u = rng.normal(size=6) * 0.3
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    cc.set_choi_state(plant, context, layout, x, xdot)
    plant.get_actuation_input_port().FixValue(context, u)
    simulator.Initialize()
    h, steps = plant.time_step(), 120
    model_acc = []
    for k in range(steps):
        q, v = plant.GetPositions(context), plant.GetVelocities(context)
        plant.SetPositions(model_context, q)
        plant.SetVelocities(model_context, v)
        model_acc.append(cc.chain_terms(plant, model_context, layout).accelerations(u))
        simulator.AdvanceTo((k + 1) * h)
    _, v_end = cc.choi_state(layout, plant.GetPositions(context), plant.GetVelocities(context))
    drake = (v_end - xdot) / (steps * h)
    model = np.mean(model_acc, axis=0)
    assert np.linalg.norm(drake - model) < 2e-3 * np.linalg.norm(model)


def test_open_chain_terms(scenario, chain):
    x = choi_configuration(scenario, chain.layout, scenario.object.initial_pose)
    T = terms_at(chain, x, np.ones(9) * 0.1, closed=False)
    assert T.M.shape == (6, 6) and T.G is None
    np.testing.assert_allclose(T.P, np.linalg.inv(T.M), rtol=1e-12)
    assert np.all(T.R == 0)


def test_autodiff_terms(scenario, chain):
    """The same functions on an AutoDiffXd plant: values equal, dP/dq by
    AutoDiff equals central differences."""
    x, xdot = random_states(scenario, chain.layout, 1, seed=6)[0]
    plant_ad = chain.plant.ToAutoDiffXd()
    context = plant_ad.CreateDefaultContext()
    x_ad = InitializeAutoDiff(x).flatten()
    cc.set_choi_state(plant_ad, context, chain.layout, x_ad, xdot.astype(object) * 1.0)
    T_ad = cc.chain_terms(plant_ad, context, chain.layout)
    T = terms_at(chain, x, xdot)
    np.testing.assert_allclose(ExtractValue(T_ad.P), T.P, rtol=0, atol=1e-8 * np.abs(T.P).max())
    np.testing.assert_allclose(ExtractValue(T_ad.R), T.R, rtol=0, atol=1e-8 * max(np.abs(T.R).max(), 1))
    # P carries ~1e-8 of rounding (test above): a step of 1e-4 keeps the
    # differences' noise near 1e-4 of the derivative.
    k, eps = 1, 1e-4
    e = np.eye(9)[k]
    fd = (terms_at(chain, x + eps * e, xdot).P - terms_at(chain, x - eps * e, xdot).P) / (2 * eps)
    grad = ExtractGradient(T_ad.P.flatten())[:, k].reshape(9, 9)
    np.testing.assert_allclose(grad, fd, rtol=0, atol=1e-3 * np.abs(fd).max())


def test_stacks_of_states_give_each_state_s_terms(scenario, chain):
    """chain_terms_from on a stack (the stability analysis' grid) equals it
    state by state, closed and open, and so do the kinematic functions."""
    states = random_states(scenario, chain.layout, 5, seed=7, speed=1.0)
    X = np.stack([x for x, _ in states])
    Xdot = np.stack([xdot for _, xdot in states])
    context = chain.plant.CreateDefaultContext()
    for closed in (True, False):
        m = 9 if closed else 6
        M = cc.mass_matrices(chain.plant, context, chain.layout, X[:, :m], closed=closed)
        stack = cc.chain_terms_from(chain.layout, X[:, :m], Xdot[:, :m], M, closed=closed)
        for k, (x, xdot) in enumerate(states):
            one = terms_at(chain, x, xdot, closed=closed)
            np.testing.assert_array_equal(stack.M[k], one.M)
            for name in ("P", "R") + (("G", "alpha_x", "alpha_x_dot", "W_pinv") if closed else ()):
                np.testing.assert_allclose(getattr(stack, name)[k], getattr(one, name), rtol=1e-13,
                                           atol=1e-13 * np.abs(getattr(one, name)).max())
    N = ck.manifold_basis(chain.layout, X)
    for k, (x, _) in enumerate(states):
        np.testing.assert_allclose(N[k], ck.manifold_basis(chain.layout, x), rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(ck.alpha(chain.layout, X)[k], ck.alpha(chain.layout, x), atol=1e-15)
