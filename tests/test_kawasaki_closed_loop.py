"""Closed-loop outcomes of Kawasaki et al.'s scheme on the paper's experiment:
tracking, the mass estimate's precision and time constant, and Theorem 1
(K 35-36) on the log.

Each variant is simulated once per session (``kawasaki_runs`` in
conftest.py; the full 5 revolutions where the claim is about the last one)
and several tests, here and in test_compare.py, read the same run.

Theorem 1 is checked with V of K 35 computed here from the *scenario's*
gains and the true parameters, independent of what the built systems hold:
a system wired with other gains than the scenario's is then a loop V does
not describe, and the check fails.
"""

import dataclasses as dc
import itertools

import numpy as np
import pytest

from coopmanip.diagrams.controllers.kawasaki.config import KAWASAKI_VARIANTS
from coopmanip.diagrams.controllers.kawasaki.report import task_space_inertia, true_object_parameters
from coopmanip.diagrams.controllers.kawasaki.wiring import Kawasaki
from coopmanip.diagrams.controllers.registry import controller_for, register
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.diagrams.station.arms import MakeArmPlant, arm_kind
from coopmanip.systems.common.object_model import STANDARD_GRAVITY
from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.kawasaki.lyapunov import kawasaki_lyapunov, quadratic
from coopmanip.systems.kawasaki.object_reference_model import ObjectGains

# The wrist sensor reads zero until the plant's first step (a discrete plant's
# sampled reaction forces start at zero), so the force terms of K 23 kick the
# loop in its first periods, and the first revolution's start still shows it
# (docs/kawasaki.md, Theorem 1): V is judged from here on, with the sampling
# bound of this window alone.
AFTER_STARTUP_S = 1.0
# The old judgement, kept for `known`: after 10 control periods, with the
# sampling bound of the whole run (which the start-up kick sets).
STARTUP_PERIODS = 10


def scenario_lyapunov(log, scenario, built):
    """V of K 35 (K 39, K 41 for the variants that know parameters) at every
    sample, from the true parameters and the scenario's gains."""
    k = scenario.controller.kawasaki
    variant = KAWASAKI_VARIANTS[k.variant]
    sigma_o = true_object_parameters(scenario)
    arms = []
    for arm in scenario.arms:
        q = log[f"{arm.name}.state_estimated"][:, :3]
        sigma_i = arm_kind(arm, PLANAR).regressor.true_parameters()
        arms.append({
            "s": log[f"{arm.name}.controller.residual"],
            "M": task_space_inertia(MakeArmPlant(arm, PLANAR), built.model.arm_kinematics[arm.name], q),
            "dsigma": log[f"{arm.name}.controller.parameter_estimate"] - sigma_i if variant.adapt_arms else None,
            "Gamma": k.arm_adaptation_gain,
            "eta": log[f"{arm.name}.controller.force_integral"] if variant.use_force else None,
            "Psi": np.asarray(k.force_integral_gain),
        })
    return kawasaki_lyapunov(
        s_o=log["object.reference_model.residual"], M_o=PLANAR.object_mass_matrix(sigma_o),
        dsigma_o=log["object.reference_model.parameter_estimate"] - sigma_o if variant.adapt_object else None,
        Gamma_o=np.asarray(k.object_adaptation_gain), arms=arms)


def dissipation(log, scenario):
    """-V' of K 36: s_o^T K_o s_o + sum_i (s_i^T K_i s_i + dF_i^T Omega_i dF_i)."""
    k = scenario.controller.kawasaki
    s_o = log["object.reference_model.residual"]
    D = quadratic(s_o, np.diag(k.object_gain))
    for arm in scenario.arm_names():
        s = log[f"{arm}.controller.residual"]
        dF = log[f"force_distributor.{arm}.wrench_desired"] - log[f"{arm}.wrench_measured"]
        D = D + quadratic(s, np.diag(k.arm_gain)) + quadratic(dF, np.diag(k.force_gain))
    return D


def lyapunov_growth(t, V, *, after=AFTER_STARTUP_S):
    """(largest growth of V between samples after ``after``, the growth
    sampling explains there).

    For a C^2 function with V' <= 0 (K 36), V(t + h) - V(t) = h V'(t) +
    1/2 h^2 V''(xi) <= 1/2 h^2 max |V''|; h^2 V'' is the second difference of
    the samples. An implementation whose V grows at first order in h (a wrong
    sign in an adaptation law) exceeds that.
    """
    V = V[np.searchsorted(t, after):]
    return np.max(np.diff(V)), 0.5 * np.max(np.abs(np.diff(V, 2)))


def energy_balance(t, V, D, windows):
    """[(a, b, (V(b) - V(a)) / -integral_a^b D dt)] over ``windows``: 1 when V
    falls exactly as K 36 says."""
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (D[1:] + D[:-1]) * np.diff(t))])
    ratios = []
    for a, b in windows:
        i, j = np.searchsorted(t, a), min(np.searchsorted(t, b), len(t) - 1)
        ratios.append((a, b, (V[j] - V[i]) / -(integral[j] - integral[i])))
    return ratios


def revolutions_after_startup(scenario, until):
    """[(1 s, 3 s), (3 s, 6 s), ...] up to ``until``."""
    T = scenario.trajectory.period
    edges = [AFTER_STARTUP_S] + list(np.arange(T, until + 1e-9, T))
    return list(itertools.pairwise(edges))


def theorem_1_failures(log, scenario, built, *, windows, balance_tolerance):
    """What of Theorem 1 the run breaks, as sentences; [] if nothing:
    V grows after the start-up by more than sampling explains, or V falls
    by other than -integral of K 36's dissipation over a window."""
    t = log["time"]
    V = scenario_lyapunov(log, scenario, built)
    failures = []
    growth, explained = lyapunov_growth(t, V)
    if growth > explained:
        failures.append(f"V grows by {growth:.3g} > {explained:.3g} in a period after {AFTER_STARTUP_S} s")
    for a, b, ratio in energy_balance(t, V, dissipation(log, scenario), windows):
        if abs(ratio - 1) > balance_tolerance:
            failures.append(f"V falls {ratio:.3g} times as fast as K 36 says over [{a:g}, {b:g}] s")
    return failures


# Largest relative departure of the energy balance: measured 3.1 % over
# [1, 3] s (the start-up's remnant), then <= 0.2 % (adaptive) and 1.3 %
# (adaptive_object) while V is well above the floor the sampled, compliant
# loop leaves (docs/kawasaki.md, "Corrected statement").
BALANCE_TOLERANCE = 0.05
# adaptive_object: V falls to 1e-5 of its start by 9 s; past that the floor
# (D integrates to ~1e-5 per revolution while V stays, as in `known`) is
# what the balance would measure.
THEOREM_1_UNTIL = {"adaptive": 15.0, "adaptive_object": 9.0}


@pytest.mark.slow
def test_adaptive_tracking_improves_revolution_by_revolution(kawasaki_runs):
    _scenario, _log, summary, _ = kawasaki_runs.get("adaptive")
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert len(errors) == 5
    assert errors[-1] < errors[0]
    assert all(b < a for a, b in itertools.pairwise(errors)), errors
    assert errors[-1] < 1e-3
    internal = summary["internal_force_rms_per_cycle_N"]
    assert internal[-1] < internal[0]
    assert summary["max_grasp_violation_m"] < 0.5e-3


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["adaptive", "adaptive_object"])
def test_theorem_1_holds_on_the_run(kawasaki_runs, variant):
    scenario, log, _summary, built = kawasaki_runs.get(variant)
    V = scenario_lyapunov(log, scenario, built)
    # The run's monitor (summary, log["lyapunov.V"]) is the same V.
    np.testing.assert_allclose(log["lyapunov.V"], V, rtol=1e-12, atol=1e-15)
    windows = revolutions_after_startup(scenario, THEOREM_1_UNTIL[variant])
    assert theorem_1_failures(log, scenario, built, windows=windows, balance_tolerance=BALANCE_TOLERANCE) == []
    # After 1 s V never grows by more than 0.69 of what sampling explains
    # (adaptive_object; adaptive never grows at all).
    growth, explained = lyapunov_growth(log["time"], V)
    assert growth < 0.8 * explained
    assert V[-1] < V[np.searchsorted(log["time"], AFTER_STARTUP_S)]


@pytest.mark.slow
def test_lyapunov_function_of_the_known_variant_does_not_grow_after_its_start(kawasaki_runs):
    """`known` knows every parameter, so V (K 41) is only the residuals and
    the force integrals, 1e-7 at most after the start: the floor of the
    sampled, compliant loop, where V swings with the circle at first order
    (2.2e-10 per period over half of each revolution). Judged, as before,
    against the sampling bound of the whole run."""
    scenario, log, _summary, built = kawasaki_runs.get("known", duration=6.0)
    V = scenario_lyapunov(log, scenario, built)
    growth = np.max(np.diff(V[STARTUP_PERIODS:]))
    explained = 0.5 * np.max(np.abs(np.diff(V[STARTUP_PERIODS:], 2)))
    assert growth <= explained
    assert V[-1] < V[STARTUP_PERIODS]
    assert V[log["time"] > AFTER_STARTUP_S].max() < 0.5 * V.max()  # measured 1.2e-7 against 3.1e-7


class _WrongGains(Kawasaki):
    """The Kawasaki controller with explicitly wrong gains: Gamma_o times
    ``object_factor``, every Gamma_i times ``arm_factor``."""

    def __init__(self, *, object_factor=1.0, arm_factor=1.0):
        self._object_factor, self._arm_factor = object_factor, arm_factor

    def object_gains(self, scenario):
        g = super().object_gains(scenario)
        return ObjectGains(rho=g.rho, K=g.K, Gamma=self._object_factor * g.Gamma)

    def arm_gains(self, scenario):
        return dc.replace(super().arm_gains(scenario), Gamma=self._arm_factor * super().arm_gains(scenario).Gamma)


def _wired(controller):
    """Runs the test with ``controller`` registered as "kawasaki" (the shipped
    one back afterwards)."""
    def plant(request):
        shipped = controller_for(load_scenario(text="{controller: {type: kawasaki}}"))
        register("kawasaki", controller)
        request.addfinalizer(lambda: register("kawasaki", shipped))
    return plant


_flip_object_sign = _wired(_WrongGains(object_factor=-1.0))


def _scale_arm_gain(factor):
    return _wired(_WrongGains(arm_factor=factor))


@pytest.mark.slow
@pytest.mark.parametrize(
    "plant, fails",
    [
        # The wrong sign makes V grow at first order (measured 1000 to 4500
        # times the sampling bound).
        (_flip_object_sign, "V grows"),
        (_scale_arm_gain(-1.0), "V grows"),
        # Gamma_i ten times the one V is computed with: V still falls (the
        # faster estimates fall faster), but 4.8 times as fast as K 36 says.
        (_scale_arm_gain(10.0), "times as fast as K 36 says"),
    ],
    ids=["object-sign-flipped", "arm-sign-flipped", "arm-gain-times-10"],
)
def test_the_theorem_1_check_catches_a_wrong_adaptation_law(plant, fails, request):
    """The negative cases: the same check on runs whose adaptation law is
    wired wrong must fail, or the check above proves nothing."""
    plant(request)
    # The divergence guard off: the flipped object law takes the mass
    # estimate to -49 g by 3 s, near the guard's bound of -1 times the mass,
    # and what is judged here is V, not the guard.
    scenario = load_scenario(text="{controller: {kawasaki: {variant: adaptive}}, duration: 3.0, "
                                  "guard: {enabled: false}}")
    log, _summary, built = run(scenario)
    failures = theorem_1_failures(log, scenario, built, windows=revolutions_after_startup(scenario, 3.0),
                                  balance_tolerance=BALANCE_TOLERANCE)
    assert any(fails in f for f in failures), failures


@pytest.mark.parametrize(
    "plant, wrong",
    [
        (None, []),
        (_scale_arm_gain(10.0), ["arm_a.Gamma", "arm_b.Gamma"]),
        (_flip_object_sign, ["object.reference_model.Gamma_o"]),
    ],
    ids=["as-wired", "arm-gain-times-10", "object-sign-flipped"],
)
def test_every_system_holds_the_scenarios_gains(plant, wrong, request):
    """The wiring hands each system the scenario's gains (those Theorem 1
    is stated with); a wiring that scales one is found without running."""
    if plant is not None:
        plant(request)
    scenario = load_scenario(text="{duration: 0.1}")
    built = MakeCooperativeDiagram(scenario)
    k = scenario.controller.kawasaki
    held = {"object.reference_model.Gamma_o": built.controllers["object.reference_model"].gains().Gamma}
    expected = {"object.reference_model.Gamma_o": k.object_adaptation_gain}
    for arm in scenario.arm_names():
        gains = built.controllers[f"{arm}.controller"].gains()
        held.update({f"{arm}.Gamma": gains.Gamma, f"{arm}.K": gains.K, f"{arm}.Omega": gains.Omega,
                     f"{arm}.Psi": gains.Psi, f"{arm}.rho": gains.rho})
        expected.update({f"{arm}.Gamma": k.arm_adaptation_gain, f"{arm}.K": k.arm_gain, f"{arm}.Omega": k.force_gain,
                         f"{arm}.Psi": k.force_integral_gain, f"{arm}.rho": k.rho})
    assert sorted(key for key in expected if not np.array_equal(held[key], expected[key])) == wrong


@pytest.mark.slow
@pytest.mark.parametrize("mass_text", ["", "{object: {mass: 0.1}}"], ids=["50g", "100g"])
def test_adaptive_object_estimates_the_mass(kawasaki_runs, mass_text):
    scenario, _log, summary, _ = kawasaki_runs.get("adaptive_object", mass_text)
    m = scenario.object.mass
    # Within 0.3 % (README): measured 49.90 g for 50 g and 99.84 g for 100 g,
    # 0.20 % and 0.16 % low: the tail of the exponential approach from zero
    # (below), not a bias. An object model whose gravity were 3 % off would
    # put the estimate 3 % off (m^ g_model = m g).
    assert summary["object_mass_estimate_kg"] == pytest.approx(m, rel=0.003)
    assert summary["object_mass_estimate_kg"] < m


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["adaptive_object", "adaptive"])
def test_the_mass_estimate_converges_exponentially_at_the_rate_Gamma_o_sets(kawasaki_runs, variant):
    """The mass error m - m^ decays as exp(-t / tau): the same tau over each
    revolution from the second to the fourth (measured 2.26, 2.16, 2.18 s),
    below the estimate K_o / (Gamma_o g^2) = 3.1 s of the README (which
    leaves out the arms' force loop), and the final error is that tail."""
    scenario, log, _summary, _ = kawasaki_runs.get(variant)
    t = log["time"]
    m = scenario.object.mass
    error = m - log["object.reference_model.parameter_estimate"][:, 0]
    k = scenario.controller.kawasaki
    tau_predicted = k.object_gain[1] / (k.object_adaptation_gain[0] * STANDARD_GRAVITY**2)

    def at(time):
        return error[min(np.searchsorted(t, time), len(t) - 1)]

    taus = [(b - a) / np.log(at(a) / at(b)) for a, b in ((3.0, 6.0), (6.0, 9.0), (9.0, 12.0))]
    assert max(taus) < 1.1 * min(taus), taus
    tau = float(np.mean(taus))
    assert 0.6 * tau_predicted < tau < tau_predicted, (tau, tau_predicted)
    # The error at the end is the 12 s error decayed over 3 s, no offset
    # under the tail: measured 12 % (adaptive_object) and 21 % (adaptive)
    # above that, as the last revolution's tau is 2.4-2.6 s.
    assert at(15.0) == pytest.approx(at(12.0) * np.exp(-3.0 / tau), rel=0.3)
    # Measured: 41 % of the mass still missing at 3 s, 10.9 % at 6 s.
    assert 0.36 < at(3.0) / m < 0.46 and 0.095 < at(6.0) / m < 0.125


@pytest.mark.slow
def test_known_parameters_track_from_the_first_revolution(kawasaki_runs):
    _scenario, _log, summary, _ = kawasaki_runs.get("known", duration=6.0)
    errors = summary["object_position_error_rms_per_cycle_m"]
    assert len(errors) == 2
    assert max(errors) < 0.5e-3
    assert summary["max_grasp_violation_m"] < 0.5e-3
