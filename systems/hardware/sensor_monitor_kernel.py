"""The wrist-sensor checks of sensor_monitor.py compiled (numba).

Each arm runs its monitor twice a control tick (at the output and at the
update), and in Python the three checks over a 3- or 6-entry reading,
their counts and the next state take a few dozen small operations. This is
the same logic in one compiled call; ``tests/test_faults.py`` runs it and
``WristSensorMonitor.python_evaluate`` (the plain form) on the same reading
sequences (spikes, drops, a frozen and a NaN reading, recovery) and requires
the same verdicts and states. Compiled once per installation (``cache=True``).
"""

import math

import numba
import numpy as np

# The check bits of sensor_monitor.py (RANGE, JUMP, FROZEN).
_RANGE, _JUMP, _FROZEN = 1, 2, 4


@numba.njit(cache=True)
def evaluate(state, F, max_wrench, max_jump, frozen_ticks, frozen_tolerance, hold_off_ticks, fallback_checks):
    """(healthy, failed bits, next state) of sensor_monitor.py's checks (the
    state layout of ``WristSensorMonitor.initial_state``)."""
    n = F.shape[0]
    frozen, passed, started = state[n], state[n + 1], state[n + 2] > 0.5
    failed = 0
    moved = not started
    finite = True
    for j in range(n):
        if not math.isfinite(F[j]):
            finite = False
        if not math.isfinite(F[j]) or abs(F[j]) > max_wrench[j]:
            failed |= _RANGE
        if started:
            change = abs(F[j] - state[j])
            if not change <= max_jump[j]:
                failed |= _JUMP
            if not change <= frozen_tolerance:
                moved = True
    frozen = 0.0 if moved else frozen + 1.0
    if frozen >= frozen_ticks:
        failed |= _FROZEN
    unhealthy = failed & fallback_checks
    passed = 0.0 if unhealthy else min(passed + 1.0, float(hold_off_ticks))
    healthy = unhealthy == 0 and passed >= hold_off_ticks
    next_state = np.empty(state.shape[0])
    for j in range(n):
        next_state[j] = F[j] if finite else state[j]
    next_state[n] = frozen
    next_state[n + 1] = passed
    next_state[n + 2] = 1.0 if finite else 0.0
    next_state[n + 3] = 1.0 if healthy else 0.0
    next_state[n + 4] = float(failed)
    bit = 1
    for i in range(state.shape[0] - n - 5):
        next_state[n + 5 + i] = state[n + 5 + i] + (1.0 if failed & bit else 0.0)
        bit *= 2
    return healthy, failed, next_state
