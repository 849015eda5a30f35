"""Kawasaki et al.'s scheme in 3-D (docs/scenarios.md, the spatial
reference scenario): two (and three) UR5s carry a 2 kg box around a circle
with a yaw, through the same wiring as the planar experiment
(diagrams/controllers/kawasaki/wiring.py).

The quick tests build the diagram, or run it for a second or less; the runs
of the whole 12 s scenario are marked slow and shared (``spatial_runs``).
"""

import itertools
import re

import numpy as np
import pytest
from run_cache import RunCache
from test_decentralization import OBJECT_STATE, foreign_reads, station_reads

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.controllers.kawasaki.config import KAWASAKI_VARIANTS
from coopmanip.diagrams.controllers.kawasaki.report import (
    task_space_inertia,
    true_object_parameters,
)
from coopmanip.diagrams.controllers.kawasaki.wiring import object_initial_estimate
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run, run_built
from coopmanip.diagrams.station.arms import arm_kind
from coopmanip.systems.common.rotations import rpy_matrix
from coopmanip.systems.common.task_space import SPATIAL
from coopmanip.systems.kawasaki.force_distributor import ObjectFrameDistribution
from coopmanip.systems.kawasaki.lyapunov import kawasaki_lyapunov

SCENARIO = "spatial_kawasaki"
THREE_ARMS = "spatial_kawasaki_three_arms"
GRASP_LIMIT_M = 0.5e-3
# The wrist readings are zero until the plant's first step: the force terms
# of K 23 kick the first periods (docs/kawasaki.md, Theorem 1); V is judged
# from here on.
AFTER_STARTUP_S = 0.05
# V falls without a rise until 6.14 s (measured); from here on it sits near
# the floor and swings with the circle at first order, by up to 12 times
# the sampling bound: no higher than this fraction of V(0) (measured 0.43 %).
FLOOR_S = 6.0
FLOOR_FRACTION = 0.01
# The internal force step: 10 N squeeze along the grasp axis from 4 s.
SQUEEZE_N = 10.0
STEP_S = 4.0
SETTLE_5_PERCENT_S = 0.01


def load(name=SCENARIO, text=""):
    """A shipped spatial scenario with ``text`` applied, validated."""
    return load_scenario(name=name, text=text)


def scenario_lyapunov(log, scenario, built):
    """V of K 35 (K 39 for adaptive_object) from the true parameters and the
    *scenario's* gains, independent of what the built systems hold."""
    k = scenario.controller.kawasaki
    variant = KAWASAKI_VARIANTS[k.variant]
    sigma_o = true_object_parameters(scenario)
    arms = []
    for arm in scenario.arms:
        regressor = arm_kind(arm, SPATIAL).regressor
        q = log[f"{arm.name}.state_estimated"][:, :6]
        arms.append({
            "s": log[f"{arm.name}.controller.residual"],
            "M": task_space_inertia(built.model.arm_kinds[arm.name].plant, built.model.arm_kinematics[arm.name], q),
            "dsigma": (log[f"{arm.name}.controller.parameter_estimate"] - regressor.true_parameters()
                       if variant.adapt_arms else None),
            "Gamma": k.arm_adaptation_gain,
            "eta": log[f"{arm.name}.controller.force_integral"] if variant.use_force else None,
            "Psi": np.asarray(k.force_integral_gain),
        })
    return kawasaki_lyapunov(
        s_o=log["object.reference_model.residual"], M_o=SPATIAL.object_mass_matrices(sigma_o, SPATIAL.poses(log["object.state_estimated"])),
        dsigma_o=log["object.reference_model.parameter_estimate"] - sigma_o if variant.adapt_object else None,
        Gamma_o=np.asarray(k.object_adaptation_gain), arms=arms)


def lyapunov_growth(t, V, *, after=AFTER_STARTUP_S):
    """(largest growth of V between samples after ``after``, the growth
    sampling a non-increasing C^2 function explains, 1/2 max |h^2 V''|)."""
    V = V[np.searchsorted(t, after):]
    return np.max(np.diff(V)), 0.5 * np.max(np.abs(np.diff(V, 2)))


# --- the wiring (built, not run) --------------------------------------------------


@pytest.mark.parametrize("name", [SCENARIO, THREE_ARMS])
def test_no_spatial_arm_controller_reads_another_arm(name):
    scenario = load(name)
    built = MakeCooperativeDiagram(scenario)
    names = scenario.arm_names()
    for arm in names:
        controller = built.controllers[f"{arm}.controller"]
        reads = station_reads(built.diagram, controller)
        assert len(reads) == controller.num_input_ports() == 6
        assert set(reads["estimated_state"]) == {f"{arm}.state_estimated"}
        assert set(reads["wrench_measured"]) == {f"{arm}.wrench_measured"}
        assert set(reads["object.estimated_state"]) == {OBJECT_STATE}
        assert set(reads["wrench_desired"]) == {OBJECT_STATE}
        assert set(reads["desired_state"]) == set()
    assert foreign_reads(built.diagram, names) == []


def test_the_spatial_wiring_holds_the_scenarios_gains_and_the_paper_s_initial_estimates():
    scenario = load(text="{controller: {kawasaki: {variant: adaptive}}}")
    built = MakeCooperativeDiagram(scenario)
    k = scenario.controller.kawasaki
    context = built.diagram.CreateDefaultContext()
    model = built.controllers["object.reference_model"]
    assert model.task_space() is SPATIAL
    np.testing.assert_array_equal(model.gains().Gamma, k.object_adaptation_gain)
    # K §3: every estimate starts at zero, sigma_o with its 7 entries.
    sigma_o_0 = model.GetOutputPort("parameter_estimate").Eval(model.GetMyContextFromRoot(context))
    np.testing.assert_array_equal(sigma_o_0, np.zeros(7))
    for arm in scenario.arms:
        controller = built.controllers[f"{arm.name}.controller"]
        assert controller.task_space() is SPATIAL
        # The station's cached Pinocchio regressor of this UR5.
        assert controller.regressor() is arm_kind(arm, SPATIAL).regressor
        gains = controller.gains()
        for held, given in ((gains.K, k.arm_gain), (gains.Omega, k.force_gain), (gains.Psi, k.force_integral_gain)):
            np.testing.assert_array_equal(held, given)
        assert (gains.Gamma, gains.rho) == (k.arm_adaptation_gain, k.rho)
        sigma_i_0 = controller.GetOutputPort("parameter_estimate").Eval(controller.GetMyContextFromRoot(context))
        np.testing.assert_array_equal(sigma_i_0, np.zeros(controller.regressor().num_parameters))
    assert built.controllers["force_distributor"].get_output_port(0).size() == 6


def test_the_known_variant_starts_from_the_true_box():
    scenario = load(text="{controller: {kawasaki: {variant: known}}, object: {mass: 3.0}}")
    built = MakeCooperativeDiagram(scenario)
    model = built.controllers["object.reference_model"]
    sigma_o = model.GetOutputPort("parameter_estimate").Eval(model.CreateDefaultContext())
    # (m, Ixx, Iyy, Izz, Ixy, Ixz, Iyz) of the solid 0.2 x 0.3 x 0.2 m box.
    a, b, c = 0.2, 0.3, 0.2
    np.testing.assert_allclose(sigma_o, [3.0, 3.0 * (b * b + c * c) / 12, 3.0 * (a * a + c * c) / 12,
                                         3.0 * (a * a + b * b) / 12, 0.0, 0.0, 0.0], rtol=1e-15)
    arm = scenario.arms[0]
    np.testing.assert_array_equal(
        built.controllers[f"{arm.name}.controller"].GetOutputPort("parameter_estimate").Eval(
            built.controllers[f"{arm.name}.controller"].CreateDefaultContext()),
        arm_kind(arm, SPATIAL).regressor.true_parameters())


@pytest.mark.parametrize("text, field", [
    ("{controller: {kawasaki: {arm_gain: [500, 500, 5]}}}", "controller.kawasaki.arm_gain"),
    ("{controller: {kawasaki: {object_adaptation_gain: [0.5, 0.1]}}}", "controller.kawasaki.object_adaptation_gain"),
    ("{controller: {kawasaki: {robust: {type: projection}}}}", "controller.kawasaki.robust.type"),
])
def test_planar_sized_gains_are_refused_in_the_spatial_task_space(text, field):
    with pytest.raises(ScenarioError) as e:
        MakeCooperativeDiagram(load(text=text))
    assert e.value.field == field


def test_a_desired_path_out_of_the_arms_reach_is_refused_before_the_run():
    # A 0.5 m circle takes the box 1 m from its start: past the UR5's reach.
    with pytest.raises(ScenarioError) as e:
        MakeCooperativeDiagram(load(text="{trajectory: {radius: 0.5}}"))
    # The error names the fields that set the path, then where along it.
    assert e.value.field == "trajectory" and e.value.value["radius"] == 0.5
    assert re.search(r"arms\[\d\] \(arm_[ab]\) cannot follow this path at t = \d+\.\d{3} s, where the object is at",
                     str(e.value))


# --- short runs ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def short_run():
    """1 s of the reference scenario (adaptive_object)."""
    scenario = load(text="{duration: 1.0}")
    log, summary, built = run(scenario)
    return scenario, log, summary, built


@pytest.mark.slow
def test_a_short_spatial_run_keeps_the_grasp_and_its_lyapunov_function_falls(short_run):
    scenario, log, summary, built = short_run
    assert summary["complete"]
    assert summary["max_grasp_violation_m"] < GRASP_LIMIT_M  # measured 0.25 um
    V = scenario_lyapunov(log, scenario, built)
    # The run's monitor is the same V, computed from the scenario's gains.
    np.testing.assert_allclose(log["lyapunov.V"], V, rtol=1e-12, atol=1e-15)
    growth, explained = lyapunov_growth(log["time"], V)
    # V (K 39: the mass error dominates) never grows after the start-up.
    assert growth <= explained, (growth, explained)
    assert V[-1] < V[np.searchsorted(log["time"], AFTER_STARTUP_S)]
    # The mass estimate rises from zero towards the 2 kg (K 15).
    m_hat = log["object.reference_model.parameter_estimate"][:, 0]
    assert 0.0 < m_hat[-1] < scenario.object.mass and np.all(np.diff(m_hat[10:]) > 0)


def test_three_arms_carry_the_box_through_the_same_wiring():
    """k = 3 (a third UR5 on the top face): the distributor splits F_o^d into
    three wrenches that add up to it (K 17: W F^d = F_o^d), the three arms
    carry a third of the weight each (W^+ shares it equally: the grasp points
    are symmetric about the vertical through the centre), and the grasp
    holds."""
    scenario = load(THREE_ARMS, text="{duration: 0.5, controller: {kawasaki: {variant: known}}}")
    log, summary, _ = run(scenario)
    assert summary["complete"]
    assert summary["max_grasp_violation_m"] < GRASP_LIMIT_M  # measured 0.10 um
    F_d = np.stack([log[f"force_distributor.{arm}.wrench_desired"] for arm in scenario.arm_names()], axis=1)
    R = rpy_matrix(log["object.state_estimated"][:, 3:6])
    for j in range(0, len(R), 50):
        W = SPATIAL.grasp_matrix([SPATIAL.grasp_vector(R[j], arm.grasp.position) for arm in scenario.arms])
        np.testing.assert_allclose(W @ F_d[j].ravel(), log["object.reference_model.wrench_desired"][j],
                                   rtol=1e-12, atol=1e-12)
    weight = scenario.object.mass * 9.81
    f_z = np.array([log[f"{arm}.wrench_measured"][-1, 2] for arm in scenario.arm_names()])
    np.testing.assert_allclose(f_z, weight / 3, rtol=0.01)  # measured within 0.1 %
    # known tracks at once: measured 1.0 um and 7.5 urad RMS over 1 s.
    assert summary["object_position_error_rms_m"] < 1e-5
    assert summary["object_orientation_error_rms_rad"] < 1e-4


# --- the whole scenario (slow) ---------------------------------------------------------


def reference_scenario(text=""):
    """The 12 s reference scenario with ``text`` applied."""
    return load(text=text)


@pytest.fixture(scope="module")
def spatial_runs():
    """The reference scenario with overlays, each run once per module."""
    return RunCache(reference_scenario)


@pytest.mark.slow
def test_adaptive_object_tracking_improves_revolution_by_revolution(spatial_runs):
    _scenario, _log, summary, _ = spatial_runs.get()
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert len(errors) == 3
    assert all(b < a for a, b in itertools.pairwise(errors)), errors
    assert errors[-1] < 2e-3
    assert summary["max_grasp_violation_m"] < GRASP_LIMIT_M
    # The orientation is held by the arms' own loops from the start.
    assert max(summary["object_orientation_error_rms_per_cycle_rad"]) < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("mass_text", ["", "{object: {mass: 3.0}}"], ids=["2kg", "3kg"])
def test_adaptive_object_estimates_the_box_mass(spatial_runs, mass_text):
    scenario, _log, summary, _ = spatial_runs.get(mass_text)
    assert summary["object_mass_estimate_kg"] == pytest.approx(scenario.object.mass, rel=0.05)


@pytest.mark.slow
def test_theorem_1_monitor_falls_until_it_reaches_its_floor(spatial_runs):
    """V (K 39) never grows after the start-up while it is far above the
    floor the sampled, compliant loop and the unexcited inertia errors leave
    (Ixx, Iyy and Ixy: no rotation about x or y excites them, 0.0032 of V);
    past that it swings at first order with the circle, within a band."""
    scenario, log, _summary, built = spatial_runs.get()
    t = log["time"]
    V = scenario_lyapunov(log, scenario, built)
    growth, explained = lyapunov_growth(t[t <= FLOOR_S], V[t <= FLOOR_S])
    assert growth <= explained, (growth, explained)
    assert V[t > FLOOR_S].max() < FLOOR_FRACTION * V[0]
    unexcited = 0.5 * sum(sigma**2 / gamma for sigma, gamma in zip(
        true_object_parameters(scenario)[[1, 2, 4]], np.asarray(scenario.controller.kawasaki.object_adaptation_gain)[[1, 2, 4]]))
    assert V[-1] > unexcited


@pytest.mark.slow
def test_an_internal_force_step_is_followed_and_leaves_the_pose_alone(spatial_runs):
    """f_int^d = 10 N squeeze along the grasp axis (world y) from t = 4 s,
    against the same run without it (identical up to the step)."""
    scenario, base, _summary, _ = spatial_runs.get()
    scenario = load(text="{duration: 5.0}")
    built = MakeCooperativeDiagram(scenario)
    source = built.diagram.GetSubsystemByName("internal_force")
    f_int = np.zeros(12)
    f_int[1], f_int[7] = SQUEEZE_N, -SQUEEZE_N

    def step(root):
        source.get_mutable_source_value(source.GetMyMutableContextFromRoot(root)).set_value(f_int)

    built.events = [(STEP_S, step)]
    log, _, _ = run_built(scenario, built)
    t = log["time"]
    n = len(t)
    squeeze = squeeze_force(log)
    i = np.searchsorted(t, STEP_S)
    np.testing.assert_array_equal(squeeze[:i], squeeze_force(base)[:i])
    after = squeeze[i + 1:]
    # The arms feed F^d forward: the squeeze is there at the next sample
    # (measured 12.24 N, then 9.65, 10.25, ...), within 5 % from 2 ms on.
    settle = t[i + 1 + np.flatnonzero(np.abs(after - SQUEEZE_N) > 0.05 * SQUEEZE_N).max() + 1] - STEP_S
    assert settle < SETTLE_5_PERCENT_S, settle
    # While the box turns, the internal part of the world-frame f_int^d is
    # what acts (K 18, 9.80 to 10 N along the box's y axis): followed to
    # 0.14 N (measured) from 0.1 s after the step.
    distribute = ObjectFrameDistribution([arm.grasp.position for arm in scenario.arms], SPATIAL)
    R = rpy_matrix(log["object.state_estimated"][:, 3:6])
    window = np.flatnonzero(t > STEP_S + 0.1)
    desired = np.array([distribute(R[j], np.zeros(6), f_int).ravel() for j in window])
    assert np.linalg.norm(log["object.wrench_internal"][window] - desired, axis=1).max() < 0.2
    # The pose: the box centre moves by less than a micrometre against the
    # run without the step.
    moved = np.linalg.norm(log["object.state_estimated"][:, :3] - base["object.state_estimated"][:n, :3], axis=1)
    assert moved.max() < 1e-6


@pytest.mark.slow
def test_the_motion_alone_makes_little_internal_force(spatial_runs):
    """f_int^d = 0: the squeeze the circle makes."""
    _scenario, log, summary, _ = spatial_runs.get()
    t = log["time"]
    assert np.abs(squeeze_force(log)[t > AFTER_STARTUP_S]).max() < 0.1
    assert max(summary["internal_force_rms_per_cycle_N"]) < 0.2


# Slotine & Li's composite law on sigma_o (controller.kawasaki.composite,
# docs/identification.md). sigma_o = (m, Ixx, Iyy, Izz, Ixy, Ixz, Iyz): the
# yaw excites m, Izz, Ixz, Iyz; Ixx, Iyy, Ixy only through micro-radians.
COMPOSITE = "{controller: {kawasaki: {composite: {enabled: true}}}}"
EXCITED, UNEXCITED = [0, 3], [1, 2, 4]


@pytest.mark.slow
def test_composite_adaptation_identifies_the_excited_parameters_and_leaves_the_rest_at_their_prior(spatial_runs):
    scenario, log, summary, _ = spatial_runs.get(COMPOSITE)
    truth = true_object_parameters(scenario)
    sigma = log["object.reference_model.parameter_estimate"][-1]
    # Measured m +0.009 %, Izz +0.32 % at 12 s.
    np.testing.assert_allclose(sigma[EXCITED], truth[EXCITED], rtol=0.05)
    # Ixz, Iyz (truth 0): measured -2e-7 and 6e-7 kg m^2, against Izz's 0.0217.
    assert np.abs(sigma[[5, 6]]).max() < 0.01 * truth[3]
    # At their prior (the paper's sigma_o^(0) = 0; truth Ixx 0.0217, Iyy 0.0133):
    # measured 1e-8 and below.
    assert np.abs(sigma[UNEXCITED] - object_initial_estimate(scenario)[UNEXCITED]).max() < 1e-6
    # V_c (the run's monitor) never grows by more than sampling explains
    # after the start-up (measured 2.3e-6 against 4.1e-4).
    t = log["time"]
    growth, explained = lyapunov_growth(t, log["lyapunov.V_c"])
    assert growth <= explained, (growth, explained)
    assert summary["lyapunov"]["V_c_end"] < 2e-3 * summary["lyapunov"]["V_c_start"]  # measured 8.7e-4
    # Without the law, today's numbers: K 15 leaves Izz negative (-0.0031 at 12 s).
    _, base, base_summary, _ = spatial_runs.get()
    assert base["object.reference_model.parameter_estimate"][-1, 3] < 0.0
    assert "V_c_end" not in base_summary["lyapunov"]


def squeeze_force(log):
    """The internal force along the grasp axis (the box's y axis), positive
    squeezing: (F_a - F_b) / 2 along it, from the measured wrenches."""
    axis = rpy_matrix(log["object.state_estimated"][:, 3:6])[:, :, 1]
    f_a, f_b = log["arm_a.wrench_measured"][:, :3], log["arm_b.wrench_measured"][:, :3]
    return 0.5 * np.einsum("ni,ni->n", f_a - f_b, axis)


@pytest.mark.parametrize("name", [SCENARIO, THREE_ARMS])
def test_the_spatial_scenarios_validate(name):
    load_scenario(name=name)
