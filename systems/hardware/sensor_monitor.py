"""One arm's check of its own wrist force/torque sensor (decentralized fault
detection for the Kawasaki scheme).

Each control tick k the arm looks at its own reading F_k alone (no other
arm's signal, no model) and calls the sensor faulty when

- range:  |F_k,j| > max_wrench_j for an entry j (a spike, a saturating or
  broken bridge);
- jump:   |F_k,j - F_k-1,j| > max_jump_j (a spike, a dropout's step to zero:
  a wrench on a welded grasp changes by far less in one period);
- frozen: no entry has moved by more than ``frozen_tolerance`` for
  ``frozen_ticks`` ticks (a stuck sensor, a dead one reading zero: a live
  strain-gauge signal moves every sample, by its noise if by nothing else).

Every failed check is reported; only those in ``fallback_checks`` make the
sensor unhealthy (the arm's fallback), by default range and frozen. A jump
alone does not: a single-sample spike has gone through the loop by the time
it is seen (one tick of Omega dF, 2 mm/s for a 2 N spike), and a real
force transient (a late object pose, a dropped tracker sample) jumps as
much; falling back on it opens the force loop just when the squeeze needs
it (a 20 ms pose dropout: 32 N of squeeze with the fallback, 18 N and
recovered without). It is healthy again once those checks have passed for
``hold_off_ticks`` ticks in a row. A slow bias drift passes all three (it is smooth, moving,
and, inside the closed force loop, F_k tracks F_i^d whatever the bias):
seeing it needs a second measurement of the same force.

The monitor is a pure function on a state vector, so the controller that
embeds it declares that state and runs it on its tick (``evaluate`` in the
output computation, its next state written by the update).
"""

import dataclasses as dc
import functools
import math
from typing import NamedTuple

import numpy as np

from coopmanip.systems.common.arrays import contiguous
from coopmanip.systems.hardware import sensor_monitor_kernel

# Bits of ``MonitorResult.failed``.
RANGE, JUMP, FROZEN = 1, 2, 4
CHECK_NAMES = {RANGE: "range", JUMP: "jump", FROZEN: "frozen"}


class MonitorResult(NamedTuple):
    healthy: bool
    failed: int  # bits of the checks that failed at this tick
    next_state: np.ndarray


def bits_of(names):
    """The bits of check names ("range", "jump", "frozen")."""
    by_name = {name: bit for bit, name in CHECK_NAMES.items()}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ValueError(f"no such checks {unknown}; have {list(by_name)}")
    return sum(by_name[n] for n in set(names))


@dc.dataclass(frozen=True)
class WristSensorMonitor:
    """The checks of one wrist sensor of ``size`` entries.

    Attributes:
        max_wrench, max_jump: per entry (``size`` of them).
        frozen_ticks: ticks without change that make a frozen sensor.
        frozen_tolerance: the change below which an entry has not moved.
        hold_off_ticks: ticks of passed checks before healthy again.
        fallback_checks: bits of the checks that make the sensor unhealthy.
    """

    max_wrench: tuple
    max_jump: tuple
    frozen_ticks: int
    frozen_tolerance: float
    hold_off_ticks: int
    fallback_checks: int = RANGE | FROZEN

    def __post_init__(self):
        if len(self.max_wrench) != len(self.max_jump):
            raise ValueError("max_wrench and max_jump need one entry per wrench entry each")
        if not all(v > 0 for v in (*self.max_wrench, *self.max_jump)):
            raise ValueError("the range and jump limits must be > 0")
        if self.frozen_ticks < 1 or self.hold_off_ticks < 0:
            raise ValueError("frozen_ticks must be >= 1 and hold_off_ticks >= 0")
        object.__setattr__(self, "max_wrench", tuple(float(v) for v in self.max_wrench))
        object.__setattr__(self, "max_jump", tuple(float(v) for v in self.max_jump))

    @classmethod
    def from_times(cls, *, size, max_wrench, max_jump, frozen_time, frozen_tolerance, hold_off, period,
                   fallback_checks=("range", "frozen")):
        """A monitor from limits in seconds (one number of a limit list
        stands for every entry)."""
        def entries(values):
            values = [float(v) for v in values]
            if len(values) == 1:
                return tuple(values * size)
            if len(values) != size:
                raise ValueError(f"a limit needs 1 or {size} entries, not {len(values)}")
            return tuple(values)

        return cls(max_wrench=entries(max_wrench), max_jump=entries(max_jump),
                   frozen_ticks=max(1, round(frozen_time / period)), frozen_tolerance=float(frozen_tolerance),
                   hold_off_ticks=round(hold_off / period), fallback_checks=bits_of(fallback_checks))

    @property
    def size(self):
        return len(self.max_wrench)

    def initial_state(self):
        """[previous reading (size), frozen count, passed count, has a
        previous reading, healthy, failed, ticks each check has failed
        (range, jump, frozen)]: healthy, no reading yet. The verdict is the
        last tick's (what a log shows: the verdict the controller acted on,
        not a re-evaluation of a reading the state has already taken in);
        the counts let a log sampled slower than the ticks see a one-tick
        spike."""
        return np.concatenate([np.zeros(self.size), [0.0, float(self.hold_off_ticks), 0.0, 1.0, 0.0],
                               np.zeros(len(CHECK_NAMES))])

    def last_verdict(self, state):
        """(healthy, failed) of the tick that produced ``state``."""
        return bool(state[self.size + 3] > 0.5), int(state[self.size + 4])

    def counts(self, state):
        """Ticks each check (range, jump, frozen) has failed so far."""
        return np.asarray(state[self.size + 5:], dtype=float)

    @functools.cached_property
    def _limits(self):
        return np.array(self.max_wrench), np.array(self.max_jump)

    def evaluate(self, state, reading):
        """The checks of ``reading`` given the monitor's ``state``, compiled
        (sensor_monitor_kernel.py); ``python_evaluate`` is the same in plain
        Python, the form the kernel is tested against."""
        max_wrench, max_jump = self._limits
        healthy, failed, next_state = sensor_monitor_kernel.evaluate(
            contiguous(state), contiguous(reading), max_wrench, max_jump, self.frozen_ticks, self.frozen_tolerance,
            self.hold_off_ticks, self.fallback_checks)
        return MonitorResult(healthy=healthy, failed=failed, next_state=next_state)

    def python_evaluate(self, state, reading):
        """``evaluate`` in plain Python."""
        n = self.size
        state = state.tolist() if isinstance(state, np.ndarray) else list(state)
        F = reading.tolist() if isinstance(reading, np.ndarray) else list(reading)
        previous, frozen, passed, started = state[:n], state[n], state[n + 1], state[n + 2] > 0.5
        failed = 0
        moved = not started
        for j in range(n):
            if not math.isfinite(F[j]) or abs(F[j]) > self.max_wrench[j]:
                failed |= RANGE
            if started:
                change = abs(F[j] - previous[j])
                if not change <= self.max_jump[j]:
                    failed |= JUMP
                if not change <= self.frozen_tolerance:
                    moved = True
        frozen = 0.0 if moved else frozen + 1.0
        if frozen >= self.frozen_ticks:
            failed |= FROZEN
        unhealthy = failed & self.fallback_checks
        passed = 0.0 if unhealthy else min(passed + 1.0, float(self.hold_off_ticks))
        healthy = not unhealthy and passed >= self.hold_off_ticks
        counts = [state[n + 5 + i] + (1.0 if failed & bit else 0.0) for i, bit in enumerate(CHECK_NAMES)]
        # A reading that is not a number never enters the state (the
        # divergence guard stops a run on a NaN state), and the tick after
        # it is judged afresh, as the first reading is: its jump is not
        # measured against a value from before the gap (a bridge that reads
        # NaN for 0.3 s comes back wherever the force has gone meanwhile).
        finite = all(math.isfinite(value) for value in F)
        kept = F if finite else previous
        next_state = np.array([*kept, frozen, passed, 1.0 if finite else 0.0, float(healthy), float(failed),
                               *counts])
        return MonitorResult(healthy=healthy, failed=failed, next_state=next_state)
