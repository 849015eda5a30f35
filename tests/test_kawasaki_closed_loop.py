"""Closed-loop outcomes of Kawasaki et al.'s scheme on the paper's experiment.

Each variant is simulated once per module (the full 5 revolutions where the
claim is about the last one) and several tests read the same run.
"""

import numpy as np
import pytest

import coopmanip.diagrams.kawasaki
from coopmanip.diagrams.scenario import load_scenario
from coopmanip.diagrams.simulate import run
from coopmanip.systems.adaptive_arm_controller import AdaptiveArmGains

_runs = {}


def simulate_variant(variant, text="", duration=15.0):
    key = (variant, text, duration)
    if key not in _runs:
        scenario = load_scenario(text=[
            f"{{controller: {{kawasaki: {{variant: {variant}}}}}, duration: {duration}}}", text])
        log, summary, built = run(scenario)
        _runs[key] = scenario, log, summary, built
    return _runs[key]


# The wrist sensor reads zero until the plant's first step (a discrete plant's
# sampled reaction forces start at zero), so the force terms of K 23 kick the
# loop in its first periods; V is judged after that start.
STARTUP_PERIODS = 10


def lyapunov_violation(V):
    """(largest growth of V between samples, the growth sampling explains).

    For a C^2 function with V' <= 0 (K 36), V(t + h) - V(t) = h V'(t) +
    1/2 h^2 V''(xi) <= 1/2 h^2 max |V''|; h^2 V'' is the second difference of
    the samples. An implementation whose V grows at first order in h (a wrong
    sign in an adaptation law) exceeds that.
    """
    V = V[STARTUP_PERIODS:]
    growth = np.max(np.diff(V))
    explained = 0.5 * np.max(np.abs(np.diff(V, 2)))
    return growth, explained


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
    growth, explained = lyapunov_violation(V)
    assert growth <= explained
    assert V[-1] < V[STARTUP_PERIODS]


@pytest.mark.slow
@pytest.mark.parametrize("flipped", ["object", "arms"])
def test_lyapunov_check_catches_a_flipped_adaptation_sign(flipped, monkeypatch):
    """The negative case: the same check on a run whose adaptation law has the
    wrong sign must fail, or the check above proves nothing."""
    if flipped == "object":
        import coopmanip.systems.object_reference_model as orm

        original = orm.ObjectReferenceModel.__init__

        def flipped_init(self, *, adaptation_gain, **kwargs):
            original(self, adaptation_gain=-np.asarray(adaptation_gain), **kwargs)

        monkeypatch.setattr(orm.ObjectReferenceModel, "__init__", flipped_init)
    else:
        def flipped_gains(**kwargs):
            kwargs["Gamma"] = -kwargs["Gamma"]
            return AdaptiveArmGains(**kwargs)

        monkeypatch.setattr(coopmanip.diagrams.kawasaki, "AdaptiveArmGains", flipped_gains)
    scenario = load_scenario(text="{controller: {kawasaki: {variant: adaptive}}, duration: 3.0}")
    log, summary, built = run(scenario)
    growth, explained = lyapunov_violation(log["lyapunov.V"])
    assert growth > explained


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
