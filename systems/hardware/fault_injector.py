"""A signal passing through hardware that fails: y = f(k, u, x).

The output is a pure function of the control tick k = floor(t / h), the
input u and the declared discrete state x, so a run repeats bit for bit:
whatever is random in a fault (spike ticks and signs, jitter delays) is drawn
once, when the fault is made, not while the system runs. Each ``Fault``
acts on the entries of its ``mask`` while k is in [start_tick, end_tick):

- ``ZERO``:   y_j = 0 (a dead sensor reads zero);
- ``HOLD``:   y_j = u_j(k_0 - 1), the last sample before the window (a stuck
  sensor; a tracker sending no new sample);
- ``OFFSET``: y_j = u_j + sign_k value_j, on every tick of the window or only
  at ``ticks`` (spikes; an encoder glitch of one sample);
- ``RAMP``:   y_j = u_j + value_j (t - t_start) (a slowly drifting bias);
- ``SCALE``:  y_j = value_j u_j (a weak actuator; 0 for one that is off);
- ``DELAY``:  y_j = u_j(k - d_k), d_k = ``delays[k - start_tick]`` ticks
  (delay jitter).

Faults apply in their order. State: the last input sample (for ``HOLD``)
and, with a ``DELAY``, the last D input samples, D the largest delay; both
set from the input at initialization and updated once a tick (only when a
``HOLD`` or ``DELAY`` needs them).
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

ZERO, HOLD, OFFSET, RAMP, SCALE, DELAY = "zero", "hold", "offset", "ramp", "scale", "delay"
MODES = (ZERO, HOLD, OFFSET, RAMP, SCALE, DELAY)


@dc.dataclass(frozen=True)
class Fault:
    """One fault of one signal, in control ticks.

    Attributes:
        mode: one of MODES.
        start_tick, end_tick: the window [start_tick, end_tick).
        mask: which entries it acts on (bools, one per entry).
        value: OFFSET's offset, RAMP's rate (per second), SCALE's factor,
            one per entry.
        ticks: OFFSET only at these ticks (empty: every tick of the window).
        signs: OFFSET's sign at each of ``ticks`` (empty: +1).
        delays: DELAY's delay (ticks) at each tick of the window.
    """

    mode: str
    start_tick: int
    end_tick: int
    mask: tuple
    value: tuple = ()
    ticks: tuple = ()
    signs: tuple = ()
    delays: tuple = ()

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"fault mode {self.mode!r} is not one of {MODES}")
        if self.end_tick < self.start_tick:
            raise ValueError(f"fault window [{self.start_tick}, {self.end_tick}) ends before it starts")
        if self.mode in (OFFSET, RAMP, SCALE) and len(self.value) != len(self.mask):
            raise ValueError(f"a {self.mode} fault needs one value per entry ({len(self.mask)}), "
                             f"not {len(self.value)}")
        if self.mode == DELAY and len(self.delays) != self.end_tick - self.start_tick:
            raise ValueError("a delay fault needs one delay per tick of its window")
        if self.signs and len(self.signs) != len(self.ticks):
            raise ValueError("an offset fault needs one sign per tick")
        if any(d < 0 for d in self.delays):
            raise ValueError("delays must be >= 0 ticks")

    def active(self, k):
        return self.start_tick <= k < self.end_tick


class FaultInjector(LeafSystem):
    """u -> y through ``faults`` (a list of Fault), discrete at ``period``.

    .. pydrake_system::

        name: FaultInjector
        input_ports:
        - u
        output_ports:
        - y
        - active

    ``active`` has one entry per fault: 1 while its window is open.
    """

    def __init__(self, *, size, period, faults):
        super().__init__()
        self._n = int(size)
        self._h = float(period)
        self._faults = list(faults)
        for fault in self._faults:
            if len(fault.mask) != self._n:
                raise ValueError(f"a fault of a {self._n}-entry signal needs a mask of {self._n}, "
                                 f"not {len(fault.mask)}")
        self._masks = [np.asarray(f.mask, dtype=bool) for f in self._faults]
        self._values = [np.asarray(f.value, dtype=float) if f.value else None for f in self._faults]
        self._signs = [dict(zip(f.ticks, f.signs or (1.0,) * len(f.ticks))) for f in self._faults]
        self._window = (min((f.start_tick for f in self._faults), default=0),
                        max((f.end_tick for f in self._faults), default=0))
        self._depth = max((max(f.delays, default=0) for f in self._faults if f.mode == DELAY), default=0)
        self._u = self.DeclareVectorInputPort("u", self._n)
        self._held = self.DeclareDiscreteState(self._n)
        self._buffer = self.DeclareDiscreteState(max(1, self._depth) * self._n)
        self.DeclareVectorOutputPort("y", BasicVector(self._n), self._calc_y)
        self.DeclareVectorOutputPort("active", BasicVector(max(1, len(self._faults))), self._calc_active,
                                     prerequisites_of_calc={self.time_ticket()})
        if any(f.mode in (HOLD, DELAY) for f in self._faults):
            self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
            # The state starts as the input at t = 0 (a sensor that has read
            # something), not zero.
            self.DeclareInitializationDiscreteUpdateEvent(self._initialize)

    def faults(self):
        return list(self._faults)

    def tick(self, t):
        """k = floor(t / h), robust to t = k h landing a rounding below."""
        return math.floor(t / self._h + 1e-6)

    def _calc_active(self, context, output):
        k = self.tick(context.get_time())
        output.SetFromVector([1.0 if f.active(k) else 0.0 for f in self._faults] or [0.0])

    def _calc_y(self, context, output):
        u = self._u.Eval(context)
        k = self.tick(context.get_time())
        if not self._window[0] <= k < self._window[1]:
            output.SetFromVector(u)
            return
        y = np.array(u, dtype=float)
        state = context.get_discrete_state()
        for fault, mask, value, signs in zip(self._faults, self._masks, self._values, self._signs):
            if not fault.active(k):
                continue
            if fault.mode == ZERO:
                y[mask] = 0.0
            elif fault.mode == HOLD:
                y[mask] = state.get_value(self._held)[mask]
            elif fault.mode == OFFSET:
                if not fault.ticks:
                    y[mask] += value[mask]
                elif k in signs:
                    y[mask] += signs[k] * value[mask]
            elif fault.mode == RAMP:
                y[mask] += value[mask] * (context.get_time() - fault.start_tick * self._h)
            elif fault.mode == SCALE:
                y[mask] *= value[mask]
            elif fault.mode == DELAY:
                d = fault.delays[k - fault.start_tick]
                if d > 0:
                    past = state.get_value(self._buffer).reshape(self._depth, self._n)[d - 1]
                    y[mask] = past[mask]
        output.SetFromVector(y)

    def _holding(self, k):
        """The entries a HOLD keeps at tick k (their held sample not renewed)."""
        held = np.zeros(self._n, dtype=bool)
        for fault, mask in zip(self._faults, self._masks):
            if fault.mode == HOLD and fault.active(k):
                held |= mask
        return held

    def _update(self, context, discrete_state):
        u = np.asarray(self._u.Eval(context), dtype=float)
        k = self.tick(context.get_time())
        held = context.get_discrete_state().get_value(self._held)
        keep = self._holding(k)
        discrete_state.set_value(self._held, np.where(keep, held, u))
        if self._depth:
            buffer = context.get_discrete_state().get_value(self._buffer).reshape(self._depth, self._n)
            discrete_state.set_value(self._buffer, np.vstack([u, buffer[:-1]]).ravel())

    def _initialize(self, context, discrete_state):
        u = np.asarray(self._u.Eval(context), dtype=float)
        discrete_state.set_value(self._held, u)
        discrete_state.set_value(self._buffer, np.tile(u, max(1, self._depth)))
