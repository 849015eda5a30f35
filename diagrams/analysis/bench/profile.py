"""Where a control tick goes: CPU time per Python system, and per function."""

import sys
import time
from pathlib import Path

from pydrake.systems.framework import Diagram

from coopmanip.diagrams.analysis.bench.cases import make_simulator


def python_systems(diagram):
    """(name, system) of every LeafSystem written in Python in ``diagram``
    and its sub-diagrams."""
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            yield from python_systems(system)
        elif not type(system).__module__.startswith("pydrake"):
            yield system.get_name(), system


class PythonSystemProfiler:
    """CPU time spent in each Python system's callbacks, exclusive of the
    other systems' (a ``sys.setprofile`` hook).

    A callback is a Python function entered directly from a pydrake call
    (the simulator, a port's ``Eval``): Drake calling back into Python. When
    its ``self`` (argument or closure variable) is one of the diagram's
    Python systems, the clock runs for that system until the callback
    returns, except while a nested callback of another system runs (a port
    evaluation that computes an upstream system's output). Time outside every
    callback is Drake's: the plant, the C++ systems, the framework.

    The hook itself costs time on every Python and C call; the figures are
    "profiled" microseconds, larger than the unprofiled cost. The clock is
    the process's CPU time (``clock``), not the wall: on the shared 2-core
    machine a wall-clock profile charges every system the time other
    processes held the core (at load average 11 it read 36 ms a tick for
    a tick of 3 ms of CPU).
    """

    FRAMEWORK = "(plant, C++ systems, framework)"

    def __init__(self, diagram, clock=time.process_time):
        self._clock = clock
        self._owner_of = {id(system): name for name, system in python_systems(diagram)}
        self._systems = [system for _, system in python_systems(diagram)]  # kept alive for the ids
        self.seconds = dict.fromkeys(list(self._owner_of.values()) + [self.FRAMEWORK], 0.0)
        self.callbacks = dict.fromkeys(self._owner_of.values(), 0)
        self._c_calls = []  # the Python frames blocked in a C call, innermost last
        self._owners = []  # (callback frame, system name), innermost last
        self._current = self.FRAMEWORK
        self._since = 0.0

    def __enter__(self):
        self._since = self._clock()
        sys.setprofile(self._hook)
        return self

    def __exit__(self, *exc):
        sys.setprofile(None)
        self._charge(self._clock())
        return False

    def _charge(self, now):
        self.seconds[self._current] += now - self._since
        self._since = now

    def _hook(self, frame, event, arg):
        if event == "c_call":
            self._c_calls.append(frame)
        elif event in ("c_return", "c_exception"):
            if self._c_calls:
                self._c_calls.pop()
        elif event == "call":
            if self._c_calls and self._c_calls[-1] is frame.f_back:
                owner = self._owner_of.get(id(_self_of(frame)))
                if owner is not None:
                    self._charge(self._clock())
                    self._owners.append((frame, owner))
                    self._current = owner
                    self.callbacks[owner] += 1
        elif event == "return" and self._owners and self._owners[-1][0] is frame:
            self._charge(self._clock())
            self._owners.pop()
            self._current = self._owners[-1][1] if self._owners else self.FRAMEWORK


def _self_of(frame):
    code = frame.f_code
    if "self" in code.co_varnames[: code.co_argcount] or "self" in code.co_freevars:
        return frame.f_locals.get("self")
    return None


def profile_case(case, duration, *, warmup=0.05):
    """Per-tick profile of ``case``: {"us_per_tick": {system: us},
    "callbacks_per_tick": {system: n}, "total_us_per_tick": us}."""
    diagram, simulator = make_simulator(case)
    simulator.AdvanceTo(warmup)
    ticks = duration * case.ticks_per_second
    profiler = PythonSystemProfiler(diagram)
    with profiler:
        simulator.AdvanceTo(warmup + duration)
    us = {name: 1e6 * s / ticks for name, s in profiler.seconds.items()}
    return {
        "us_per_tick": dict(sorted(us.items(), key=lambda kv: -kv[1])),
        "callbacks_per_tick": {name: n / ticks for name, n in profiler.callbacks.items()},
        "total_us_per_tick": sum(us.values()),
    }


def function_profile(case, duration, *, top=15, warmup=0.05):
    """The ``top`` functions by own CPU time (cProfile), per tick, in profiled µs."""
    import cProfile
    import pstats

    _, simulator = make_simulator(case)
    simulator.AdvanceTo(warmup)
    profile = cProfile.Profile(time.process_time)  # CPU time, as the per-system profile
    profile.enable()
    simulator.AdvanceTo(warmup + duration)
    profile.disable()
    ticks = duration * case.ticks_per_second
    rows = []
    for (filename, line, name), (_, calls, own, cumulative, _) in pstats.Stats(profile).stats.items():
        where = name if filename == "~" else f"{_short_path(filename)}:{line}({name})"
        rows.append({"function": where, "calls_per_tick": calls / ticks, "own_us_per_tick": 1e6 * own / ticks,
                     "cumulative_us_per_tick": 1e6 * cumulative / ticks})
    rows.sort(key=lambda r: -r["own_us_per_tick"])
    return rows[:top]


def _short_path(filename):
    parts = Path(filename).parts
    for anchor in ("site-packages", "main"):
        if anchor in parts:
            return "/".join(parts[parts.index(anchor) + 1 :])
    return "/".join(parts[-2:])

