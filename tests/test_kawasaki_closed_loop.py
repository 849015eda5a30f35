"""Closed-loop outcomes of Kawasaki et al.'s scheme on the paper's experiment.

Each variant is simulated once per module (the full 5 revolutions where the
claim is about the last one) and several tests read the same run.
"""

import numpy as np
import pytest

import diagrams.kawasaki
from diagrams.kawasaki_report import task_space_inertia
from diagrams.scenario import load_scenario
from diagrams.simulate import run
from systems.adaptive_arm_controller import AdaptiveArmGains

_runs = {}


def simulate_variant(variant, text="", duration=15.0):
    key = (variant, text, duration)
    if key not in _runs:
        scenario = load_scenario(text=[
            f"{{controller: {{kawasaki: {{variant: {variant}}}}}, duration: {duration}}}", text])
        log, summary, built = run(scenario)
        _runs[key] = scenario, log, summary, built
    return _runs[key]


def lyapunov_tolerance(scenario, log, built):
    """Largest growth of V between two samples that time discretization
    explains.

    In continuous time V' <= 0 (K 36). A sampled loop holds each torque for h,
    so in one period a force imbalance F that the continuous law would have
    met at once injects up to 1/2 h^2 F^T M^-1 F of kinetic energy into s^T M s
    before the dissipation -h s^T K s can act on it; the largest imbalance is
    at t = 0, where the zero estimates leave each arm's weight and its share of
    the object weight unbalanced. The explicit-Euler adaptation and integral
    laws add h^2 terms of the same order. The tolerance is ten times that
    one-period injection.
    """
    h = scenario.controller.control_period
    injection = 0.0
    for arm in scenario.arms:
        controller = built.controllers[f"{arm.name}.controller"]
        kin = built.model.arm_kinematics[arm.name]
        q0 = log[f"{arm.name}.state_estimated"][0, :3]
        regressor = controller.regressor()
        # The torque that holds the arm up, Y_q(q, 0, 0, 0) sigma = -tau_g, and
        # the arm's share of the object weight, as one force at the grasp.
        hold = regressor.joint_regressor(q0, np.zeros(3), np.zeros(3), np.zeros(3)) @ regressor.true_parameters()
        F = np.linalg.solve(kin.jacobian(q0).T, hold) + np.array([0, scenario.object.mass * 9.81 / 2, 0])
        M = task_space_inertia(arm, kin, q0[None, :])[0]
        injection += 0.5 * h * h * F @ np.linalg.solve(M, F)
    return 10.0 * injection


@pytest.mark.slow
def test_adaptive_tracking_improves_revolution_by_revolution():
    scenario, log, summary, _ = simulate_variant("adaptive")
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert len(errors) == 5
    assert errors[-1] < errors[0]
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-3
    internal = summary["internal_force_rms_per_cycle_N"]
    assert internal[-1] < internal[0]
    assert summary["max_grasp_violation_m"] < 0.5e-3


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["adaptive", "known"])
def test_lyapunov_function_does_not_grow(variant):
    scenario, log, summary, built = simulate_variant(variant, duration=15.0 if variant == "adaptive" else 6.0)
    V = log["lyapunov.V"]
    tolerance = lyapunov_tolerance(scenario, log, built)
    assert np.max(np.diff(V)) <= tolerance
    assert np.max(V) <= V[0] + tolerance
    assert V[-1] < V[0]


@pytest.mark.slow
@pytest.mark.parametrize("flipped", ["object", "arms"])
def test_lyapunov_check_catches_a_flipped_adaptation_sign(flipped, monkeypatch):
    """The negative case: the same check on a run whose adaptation law has the
    wrong sign must fail, or the check above proves nothing."""
    if flipped == "object":
        import systems.object_reference_model as orm

        original = orm.ObjectReferenceModel.__init__

        def flipped_init(self, *, adaptation_gain, **kwargs):
            original(self, adaptation_gain=-np.asarray(adaptation_gain), **kwargs)

        monkeypatch.setattr(orm.ObjectReferenceModel, "__init__", flipped_init)
    else:
        def flipped_gains(**kwargs):
            kwargs["Gamma"] = -kwargs["Gamma"]
            return AdaptiveArmGains(**kwargs)

        monkeypatch.setattr(diagrams.kawasaki, "AdaptiveArmGains", flipped_gains)
    scenario = load_scenario(text="{controller: {kawasaki: {variant: adaptive}}, duration: 3.0}")
    log, summary, built = run(scenario)
    V = log["lyapunov.V"]
    tolerance = lyapunov_tolerance(scenario, log, built)
    assert np.max(V) > V[0] + tolerance or np.max(np.diff(V)) > tolerance


@pytest.mark.slow
@pytest.mark.parametrize("mass_text", ["", "{object: {mass: 0.1}}"], ids=["50g", "100g"])
def test_adaptive_object_estimates_the_mass(mass_text):
    scenario, log, summary, _ = simulate_variant("adaptive_object", mass_text)
    assert summary["object_mass_estimate_kg"] == pytest.approx(scenario.object.mass, rel=0.05)


@pytest.mark.slow
def test_known_parameters_track_from_the_first_revolution():
    scenario, log, summary, _ = simulate_variant("known", duration=6.0)
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert len(errors) == 2
    assert max(errors) < 0.5e-3
    assert summary["max_grasp_violation_m"] < 0.5e-3
