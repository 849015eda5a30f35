"""Bumpless return of the force terms after a fallback ends
(faults.detection.return_time, systems/hardware/fault_handling.py
``ReturnRamp`` and ``blended_force_terms``): the blend and its rate, and on
the reference experiment's wrist dropout the torque change at the release,
with and without the ramp."""

import numpy as np
import pytest

from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.systems.hardware.fault_handling import (
    HOLD_INTEGRAL,
    SENSORLESS,
    ReturnRamp,
    blended_force_terms,
)


def test_the_ramp_is_zero_in_the_fallback_and_rises_as_a_smoothstep():
    ramp = ReturnRamp(4, 0.5e-3)
    progress, rows = 1.0, []
    for force_terms in [True, False, False, True, True, True, True, True, True]:
        progress, beta, rate = ramp.step(progress, force_terms)
        rows.append((progress, beta, rate))
    assert [r[0] for r in rows] == [1.0, 0.0, 0.0, 0.25, 0.5, 0.75, 1.0, 1.0, 1.0]
    # beta = s^2 (3 - 2 s): 0.15625, 0.5, 0.84375; beta' = 6 s (1 - s) / (4 h), zero at both ends.
    assert [r[1] for r in rows] == pytest.approx([1.0, 0.0, 0.0, 0.15625, 0.5, 0.84375, 1.0, 1.0, 1.0])
    assert [r[2] for r in rows] == pytest.approx([0.0, 0.0, 0.0, 562.5, 750.0, 562.5, 0.0, 0.0, 0.0])
    assert ReturnRamp(0, 1e-3).step(0.0, True) == (1.0, 1.0, 0.0)
    with pytest.raises(ValueError):
        ReturnRamp(-1, 1e-3)


@pytest.mark.parametrize("fallback", [HOLD_INTEGRAL, SENSORLESS])
def test_the_blended_term_and_its_rate_are_a_derivative_pair(fallback):
    rng = np.random.default_rng(3)
    Omega, Psi = rng.uniform(0.1, 1, 3), rng.uniform(1, 5, 3)
    dF0, dF1, eta0 = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)

    def at(t):
        """The term along dF = dF0 + t dF1, beta = 0.2 + 10 t, eta = eta0 + int beta dF."""
        dF = dF0 + t * dF1
        eta = eta0 + 0.2 * (t * dF0 + 0.5 * t**2 * dF1) + 10 * (0.5 * t**2 * dF0 + t**3 / 3 * dF1)
        return blended_force_terms(fallback, Omega=Omega, Psi=Psi, dF=dF, dF_rate=dF1, eta=eta,
                                   beta=0.2 + 10 * t, beta_rate=10.0)

    h = 1e-6
    _, rate = at(0.01)
    np.testing.assert_allclose(rate, (at(0.01 + h)[0] - at(0.01 - h)[0]) / (2 * h), rtol=1e-6)
    # At beta = 1 the full K 23 terms; "hold_integral" keeps Psi eta at beta = 0.
    full = blended_force_terms(fallback, Omega=Omega, Psi=Psi, dF=dF0, dF_rate=dF1, eta=eta0, beta=1.0, beta_rate=0.0)
    np.testing.assert_allclose(full[0], Omega * dF0 + Psi * eta0)
    none = blended_force_terms(fallback, Omega=Omega, Psi=Psi, dF=dF0, dF_rate=dF1, eta=eta0, beta=0.0, beta_rate=0.0)
    np.testing.assert_allclose(none[0], Psi * eta0 if fallback == HOLD_INTEGRAL else 0.0 * eta0)


# arm_a's wrist sensor reads zero from 1.0 s for 0.3 s; the monitor flags it
# (frozen, 10 ms) and releases it hold_off = 0.1 s after it is healthy.
DROPOUT = ("{duration: 1.6, faults: {inject: [{signal: wrench, kind: dropout, arm: arm_a, start: 1.0, "
           "duration: 0.3}]}}")
RELEASE_S = 1.4


def torque_steps(log, around):
    """(largest |tau_k+1 - tau_k| of arm_a near the release, the same over a healthy stretch)."""
    t, tau = log["time"], log["arm_a.actuation"]
    steps = np.abs(np.diff(tau, axis=0)).max(axis=1)
    near = (t[1:] > RELEASE_S - around) & (t[1:] < RELEASE_S + around)
    healthy = (t[1:] > 0.5) & (t[1:] < 1.0)
    return steps[near].max(), steps[healthy].max()


@pytest.fixture(scope="module")
def dropout_runs():
    return {ramp: run(load_scenario(text=[DROPOUT, f"{{faults: {{detection: {{return_time: {ramp}}}}}}}"]))
            for ramp in (0.0, 0.05)}


@pytest.mark.slow
def test_the_ramp_takes_the_step_out_of_the_return(dropout_runs):
    for log, summary, _ in dropout_runs.values():
        assert summary["complete"]
        healthy = log["arm_a.controller.sensor_healthy"][:, 0]
        t = log["time"]
        # The release is where the fault table says.
        assert t[np.flatnonzero(healthy < 0.5)[-1] + 1] == pytest.approx(RELEASE_S, abs=0.02)
    step_now, healthy_now = torque_steps(dropout_runs[0.0][0], 0.01)
    step_ramp, healthy_ramp = torque_steps(dropout_runs[0.05][0], 0.01)
    # At once: a step many times a healthy tick's change; ramped: about a healthy tick's.
    assert step_now > 10 * healthy_now, (step_now, healthy_now)
    assert step_ramp < 3 * healthy_ramp, (step_ramp, healthy_ramp, step_now)
