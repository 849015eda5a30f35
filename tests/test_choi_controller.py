"""Choi's decoupling controller (C 8-12): gains, residuals, system contract."""

import copy
import dataclasses

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from test_closed_chain import random_states, terms_at

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import named_scenarios
from coopmanip.diagrams.controllers.choi.schedule import ChoiReference, choi_configuration, make_schedule
from coopmanip.diagrams.controllers.choi.wiring import CHOI, MakeChainModel, choi_gains
from coopmanip.diagrams.controllers.registry import controller_for
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi.controller import ChoiDecouplingController, ChoiGains
from coopmanip.systems.choi.decoupling import (
    closed_loop_matrices,
    control,
    decoupling_residuals,
    feedforward,
    gain_matrices,
)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(name="choi_closed")


@pytest.fixture(scope="module")
def chain(scenario):
    return MakeChainModel(scenario)


def test_arm_arm_residuals_vanish_at_random_states(scenario, chain):
    """(P K_1 + R)_12 = (P K_1 + R)_21 = (P K_2)_12 = (P K_2)_21 = 0 (C 10)
    with the corrected C 11, moving (R != 0) and at rest."""
    gains = ChoiGains()
    for x, xdot in random_states(scenario, chain.layout, 5, seed=11, speed=1.0):
        T = terms_at(chain, x, xdot)
        K1, K2 = gain_matrices(T, gains)
        res = decoupling_residuals(T, K1, K2)
        for key in ("K1_12", "K1_21", "K2_12", "K2_21"):
            assert res[key] < 1e-12 * res["scale"], (key, res)
        # The r_ij terms are not negligible here: leaving them out breaks C 10.
        K1_no_r, _ = gain_matrices(dataclasses.replace(T, R=np.zeros_like(T.R)), gains)
        A1 = T.P @ K1_no_r + T.R
        assert np.linalg.norm(A1[:3, 3:6]) > 1e3 * res["K1_12"]


def test_paper_g_formulas_would_not_decouple(scenario, chain):
    """The printed g_12 = -p_11^{-1} p_12 k_22 (with k, not g) leaves
    (P K_2)_12 != 0: docs/choi.md's correction is needed."""
    x, xdot = random_states(scenario, chain.layout, 1, seed=12)[0]
    T = terms_at(chain, x, xdot)
    gains = ChoiGains(arm_damping=(0.3, 0.4, 0.5), arm_stiffness=(2.0, 2.5, 3.0))
    _, K2 = gain_matrices(T, gains)
    P = T.P
    K2[:3, 3:6] = -np.linalg.inv(P[:3, :3]) @ P[:3, 3:6] @ np.diag(gains.arm_damping)
    assert np.linalg.norm((P @ K2)[:3, 3:6]) > 0.1


def test_arm_object_residuals_vanish(scenario, chain):
    """C 12: the 13 and 31 blocks vanish; the 21 block then cannot (k_21 is
    spent on the 31 block), which is why C 10 and C 12 exclude each other."""
    gains = ChoiGains(decoupling="arm_object")
    for x, xdot in random_states(scenario, chain.layout, 4, seed=13, speed=1.0):
        T = terms_at(chain, x, xdot)
        K1, K2 = gain_matrices(T, gains)
        res = decoupling_residuals(T, K1, K2)
        for key in ("K1_13", "K1_31", "K2_13", "K2_31"):
            assert res[key] < 1e-12 * res["scale"], (key, res)
        assert res["K2_21"] > 1e-6 * res["scale"] or res["K2_12"] > 1e-6 * res["scale"]


def test_open_chain_off_diagonal_gains_exactly_zero(scenario, chain):
    for x, xdot in random_states(scenario, chain.layout, 2, seed=14):
        T = terms_at(chain, x, xdot, closed=False)
        K1, K2 = gain_matrices(T, ChoiGains(arm_damping=(0.1, 0.2, 0.3)))
        assert K1.shape == (6, 6)
        for K in (K1, K2):
            assert np.all(K[:3, 3:] == 0) and np.all(K[3:, :3] == 0)
        np.testing.assert_array_equal(np.diag(K1), [0.1, 0.2, 0.3] * 2)
        res = decoupling_residuals(T, K1, K2)
        assert res["K1_12"] == 0 and res["K2_21"] == 0


def test_arm_arm_decoupling_leaves_only_the_object_gains_on_the_manifold(scenario, chain):
    """With C 11, P K_2 has its arm columns zero (so do its diagonal arm
    blocks) and the loop on the manifold is M_eff z'' + D_o z' + K_o z = 0,
    M_eff = N^T M N: the arms' own gains cancel exactly."""
    x, _ = random_states(scenario, chain.layout, 1, seed=15)[0]
    T = terms_at(chain, x, np.zeros(9))
    for arm_stiffness in ((2.0, 2.0, 2.0), (7.0, 0.5, 3.0)):
        gains = ChoiGains(arm_stiffness=arm_stiffness, object_stiffness=(300.0, 700.0, 4.0))
        K1, K2 = gain_matrices(T, gains)
        A1, A2 = closed_loop_matrices(T, K1, K2)
        assert np.abs(A2[:, :6]).max() < 1e-12 * np.abs(A2).max()
        N = ck.manifold_basis(chain.layout, x)
        M_eff = N.T @ T.M @ N
        np.testing.assert_allclose(M_eff @ (np.linalg.pinv(N) @ A2 @ N), np.diag([300.0, 700.0, 4.0]),
                                   atol=1e-8 * 700)
        np.testing.assert_allclose(M_eff @ (np.linalg.pinv(N) @ A1 @ N), np.diag(gains.object_damping),
                                   atol=1e-8 * 80)


def test_feedforward_carries_the_object_weight(scenario, chain):
    """C_hat - C is in range(G) = null(P): P (C_hat - C) = 0 at every state,
    and the arms' extra torques are J_i^T F'_i with W F' = object weight."""
    for x, xdot in random_states(scenario, chain.layout, 3, seed=16, speed=1.0):
        T = terms_at(chain, x, xdot)
        d = feedforward(T) - T.C
        assert np.abs(T.P @ d).max() < 1e-8 * np.abs(T.P).max() * np.abs(d).max()
        F = np.linalg.lstsq(T.G, d, rcond=None)[0]
        np.testing.assert_allclose(T.G @ F, d, atol=1e-12)
        W = -T.G[6:]
        np.testing.assert_allclose(W @ F, [0, scenario.object.mass * 9.81, 0], atol=1e-12)


def _fix_inputs(system, context, scenario, chain, x, xdot, desired):
    layout = chain.layout
    for name, qi in zip(layout.arm_names, (slice(0, 3), slice(3, 6))):
        system.GetInputPort(f"{name}.estimated_state").FixValue(context, np.concatenate([x[qi], xdot[qi]]))
    system.GetInputPort("object.estimated_state").FixValue(context, np.concatenate([x[6:], xdot[6:]]))
    system.GetInputPort("desired_state").FixValue(context, desired)


def test_system_contract(scenario, chain):
    gains = choi_gains(scenario)
    system = ChoiDecouplingController(chain.plant, chain.layout, gains)
    assert [system.get_input_port(i).get_name() for i in range(system.num_input_ports())] == [
        "arm_a.estimated_state", "arm_b.estimated_state", "object.estimated_state", "desired_state"]
    assert [system.get_input_port(i).size() for i in range(4)] == [6, 6, 6, 18]
    assert [system.get_output_port(i).get_name() for i in range(2)] == ["arm_a.actuation", "arm_b.actuation"]
    context = system.CreateDefaultContext()
    assert context.num_continuous_states() == 0 and context.num_discrete_state_groups() == 0
    assert context.num_abstract_states() == 0
    assert system.HasDirectFeedthrough(0, 0)
    x, xdot = random_states(scenario, chain.layout, 1, seed=17)[0]
    x_d = choi_configuration(scenario, chain.layout, scenario.object.initial_pose)
    desired = np.concatenate([x_d, np.zeros(9)])
    _fix_inputs(system, context, scenario, chain, x, xdot, desired)
    u = np.concatenate([system.GetOutputPort(f"{a}.actuation").Eval(context) for a in ("arm_a", "arm_b")])
    expected = control(terms_at(chain, x, xdot), gains, x_d, np.zeros(9))
    np.testing.assert_allclose(u, expected, rtol=1e-12, atol=1e-12)
    # The grasp switch: the parameter selects the open-chain gains.
    assert system.is_closed(context)
    system.set_closed(context, False)
    u_open = np.concatenate([system.GetOutputPort(f"{a}.actuation").Eval(context) for a in ("arm_a", "arm_b")])
    T_open = terms_at(chain, x, xdot, closed=False)
    np.testing.assert_allclose(u_open, control(T_open, gains, x_d[:6], np.zeros(6)), rtol=1e-12, atol=1e-12)
    assert np.abs(u_open - u).max() > 1e-3


def test_model_context_is_a_cache_entry_per_context(scenario, chain):
    """The model plant's context lives in ``plant_context_cache``, one per
    context of the controller (as Drake's InverseDynamics), never a member:
    after evaluating two contexts, each one's model context still holds its
    own measured state, and a clone gets its own."""
    system = ChoiDecouplingController(chain.plant, chain.layout, choi_gains(scenario))
    entry = system.plant_context_cache()
    assert entry.description() == "plant_context_cache"
    states = random_states(scenario, chain.layout, 2, seed=19)
    desired = np.concatenate([states[0][0], np.zeros(9)])
    contexts = []
    for x, xdot in states:
        context = system.CreateDefaultContext()
        _fix_inputs(system, context, scenario, chain, x, xdot, desired)
        system.GetOutputPort("arm_a.actuation").Eval(context)
        contexts.append(context)
    for context, (x, xdot) in zip(contexts, states):
        q, v = cc.choi_state(chain.layout, *[f(entry.Eval(context)) for f in (chain.plant.GetPositions,
                                                                             chain.plant.GetVelocities)])
        np.testing.assert_array_equal(q, x)
        np.testing.assert_array_equal(v, xdot)
    clone = contexts[0].Clone()
    assert entry.Eval(clone) is not entry.Eval(contexts[0])
    assert not any(type(value).__name__.endswith("Context") for value in vars(system).values())


def test_autodiff_conversion(scenario, chain):
    """The TemplateSystem converts; AutoDiffXd outputs equal the double ones
    and their gradients equal central differences."""
    gains = choi_gains(scenario)
    system = ChoiDecouplingController(chain.plant, chain.layout, gains)
    ad = system.ToAutoDiffXd()
    x, xdot = random_states(scenario, chain.layout, 1, seed=18)[0]
    desired = np.concatenate([choi_configuration(scenario, chain.layout, scenario.object.initial_pose),
                              np.zeros(9)])
    s = InitializeAutoDiff(np.concatenate([x, xdot])).flatten()
    x_ad, xdot_ad = s[:9], s[9:]
    context = ad.CreateDefaultContext()
    zero = 0 * s[0]
    _fix_inputs(ad, context, scenario, chain, x_ad, xdot_ad, np.array([zero + v for v in desired]))
    u_ad = np.concatenate([ad.GetOutputPort(f"{a}.actuation").Eval(context) for a in ("arm_a", "arm_b")])

    def u_of(state):
        c = system.CreateDefaultContext()
        _fix_inputs(system, c, scenario, chain, state[:9], state[9:], desired)
        return np.concatenate([system.GetOutputPort(f"{a}.actuation").Eval(c) for a in ("arm_a", "arm_b")])

    state = np.concatenate([x, xdot])
    np.testing.assert_allclose(ExtractValue(u_ad).ravel(), u_of(state), rtol=1e-10, atol=1e-12)
    eps = 1e-6
    fd = np.column_stack([(u_of(state + eps * e) - u_of(state - eps * e)) / (2 * eps) for e in np.eye(18)])
    np.testing.assert_allclose(ExtractGradient(u_ad), fd, rtol=0, atol=1e-6 * np.abs(fd).max())


def test_a_gain_per_joint_is_checked_against_the_arm(scenario):
    """Checked when the station is built: the planar arms have 3 joints."""
    with pytest.raises(ScenarioError) as info:
        MakeCooperativeDiagram(load_scenario(name="choi_closed", text="{controller: {choi: {arm_damping: [1, 2]}}}"))
    assert info.value.field == "controller.choi.arm_damping"


def test_scenario_fields_are_validated(scenario):
    for text, field in (
        ("{controller: {type: choi, choi: {decoupling: arm_leg}}}", "controller.choi.decoupling"),
        ("{controller: {type: choi, choi: {mode: half}}}", "controller.choi.mode"),
        ("{controller: {type: choi, choi: {object_stiffness: [1, .nan, 2]}}}",
         "controller.choi.object_stiffness"),
        ("{controller: {type: choi, choi: {schedule: {grasp_time: 0.5, approach_time: 1.0}}}}",
         "controller.choi.schedule.grasp_time"),
    ):
        with pytest.raises(ScenarioError) as info:
            load_scenario(name="choi_closed", text=text)
        assert info.value.field == field
    # The entry's validation runs as the scenario loads, and again at the
    # build for a scenario changed in code.
    with pytest.raises(ScenarioError) as info:
        load_scenario(name="three_arms_hold", text="{controller: {type: choi}}")
    assert info.value.field == "arms"
    three = load_scenario(name="three_arms_hold")
    three.controller.type = "choi"
    with pytest.raises(ScenarioError) as info:
        controller_for(three)
    assert info.value.field == "arms"


def test_gains_check_themselves():
    """ChoiGains refuses what no gain block can be made of; negative values
    pass (the analysis crosses the stability boundary on purpose)."""
    for kwargs in ({"arm_damping": (1.0, 2.0)}, {"object_stiffness": (1.0, float("nan"), 2.0)},
                   {"object_damping": "fast"}, {"decoupling": "arm_leg"}):
        with pytest.raises(ValueError):
            ChoiGains(**kwargs)
    gains = ChoiGains(object_stiffness=[-100, 500, 5])
    assert gains.object_stiffness == (-100.0, 500.0, 5.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        gains.arm_damping = (1.0, 1.0, 1.0)


def test_registry_object(scenario):
    assert CHOI.label(scenario) == "choi/closed/arm_arm"
    switch = load_scenario(name="choi_mode_switch")
    assert CHOI.label(switch) == "choi/switch/arm_arm"
    # A goal out of reach is refused before anything runs: the carry towards
    # it is checked every 10 ms, and arm A stretches past the conditioning
    # bound on the way (at 2.41 s), before the goal is out of its reach.
    far = load_scenario(name="choi_mode_switch", text="{controller: {choi: {schedule: {goal_pose: [0.5, 0.5, 0]}}}}")
    with pytest.raises(ScenarioError, match=r"'controller.choi.schedule' = \{'goal_pose': \[0.5, 0.5, 0.0\].*"
                       r"arms\[0\] \(arm_a\) cannot follow this path at t = 2\.410 s.*near-singular"):
        CHOI.check_path(far, MakeChainModel(switch).model)


def test_named_choi_scenarios_load():
    names = [n for n in named_scenarios() if n.startswith("choi_")]
    assert set(names) >= {"choi_closed", "choi_open", "choi_mode_switch"}
    modes = {load_scenario(name=n).controller.choi.mode for n in names}
    assert modes == {"closed", "open", "switch"}


def test_closed_chain_run_holds_the_grasp_and_tracks(scenario):
    """choi_closed, the first 0.4 s of the circle (coop simulate's wiring)."""
    s = copy.deepcopy(scenario)
    s.duration = 0.4
    log, summary, _ = run(s)
    assert summary["max_grasp_violation_m"] < 2e-4
    r_o = log["object.state_estimated"][:, :3]
    desired = log["choi.reference.desired_state"]
    assert np.linalg.norm(r_o[-1, :2] - desired[-1, 6:8]) < 2e-3
    assert np.linalg.norm(desired[-1, 6:8] - desired[0, 6:8]) > 1e-3  # the reference moved


def test_open_chain_run_reaches_the_grasp_with_the_block_held(scenario):
    """choi_open shortened: free arms from the offset start to the grasp."""
    s = load_scenario(name="choi_open", text="{duration: 0.7, controller: {choi: {schedule: {approach_time: 0.5}}}}")
    log, summary, _ = run(s)
    assert summary["open_chain_object_drift_m"] == 0.0
    q0 = log["arm_a.state_estimated"][0, :3]
    assert np.abs(q0 - log["choi.reference.desired_state"][-1, :3]).max() > 0.2
    assert summary["open_chain_final_joint_error_rad"] < 0.02


@pytest.mark.parametrize("mass, inertia", [(0.05, 0.0), (0.12, 1.2e-5)])
def test_the_run_s_controller_models_the_object_it_carries(mass, inertia):
    """The controller's own model of the chain (the plant C 1 decouples) holds
    the simulated object's mass and inertia: its object block of M is
    diag(m, m, I) and it matches the station plant's mass matrix. A wrong
    object inertia does not show in a closed-loop run (the law barely depends
    on it), so only the model itself can be checked."""
    scenario = load_scenario(name="choi_closed", text=f"{{object: {{mass: {mass}, inertia: {inertia}}}}}")
    built = MakeCooperativeDiagram(scenario)
    controller = built.controllers["choi.controller"]
    root = built.diagram.CreateDefaultContext()
    terms = controller.chain_terms(controller.GetMyContextFromRoot(root))
    np.testing.assert_allclose(np.diag(terms.M[6:, 6:]),
                               [mass, mass, scenario.object.inertia_tensor()[1, 1]], rtol=1e-12)
    plant = built.model.plant
    station_M = plant.CalcMassMatrix(plant.GetMyContextFromRoot(root))
    # The station's velocities in Choi's order x = (q_1, q_2, x_0).
    layout = built.controllers["choi.reference"].schedule.layout
    order = np.concatenate(list(layout.arm_v) + [layout.object_v])
    np.testing.assert_allclose(terms.M, station_M[np.ix_(order, order)], rtol=1e-12, atol=1e-15)


def test_choi_reference_contract():
    """ChoiReference: one 18-entry output, (x_d, x_d') of the schedule at the
    context's time; on the closed chain x_d satisfies alpha = 0 and x_d' is
    the rate of x_d (central differences)."""
    scenario = load_scenario(name="choi_closed")
    chain = MakeChainModel(scenario)
    reference = ChoiReference(make_schedule(scenario, chain.layout))
    assert reference.num_input_ports() == 0 and reference.num_output_ports() == 1
    port = reference.GetOutputPort("desired_state")
    assert port.size() == 18
    context = reference.CreateDefaultContext()
    h = 1e-6
    for t in (0.0, 0.7, 1.9, 3.2):
        values = []
        for dt in (-h, 0.0, h):
            context.SetTime(t + dt)
            values.append(port.Eval(context).copy())
        x, xd = values[1][:9], values[1][9:]
        np.testing.assert_allclose(xd, (values[2][:9] - values[0][:9]) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(ck.alpha(chain.layout, x), 0.0, atol=1e-12)
