"""Does a simulated second cost the same in a long run as in a short one?

The bench's long-run case: ``kawasaki_experiment`` (no replay, the circle
repeated to cover the duration) over a long duration (120 s by default),
run as ``coop simulate`` runs it (``diagrams/run/simulate.py``'s
``advance``: 0.25 s chunks, the log streamed after every chunk into
anonymous files on disk), with a fresh short run (15 s) of the same
scenario advanced beside its first and beside its last 15 s, a chunk of the
one after a chunk of the other. Every run uses the scenario's logging rule
(``log_period: 0``: every control tick up to 120,000 samples, so the 120 s
run logs every second tick and the 15 s runs every tick). Building and the
metrics after the loop are left out.

Why side by side rather than one after the other: on the shared 2-core
machine the CPU time of the same run moves by 20 % and more with the load
(measured: 0.284 and 0.350 simulated seconds per CPU second for two
identical 15 s runs ten minutes apart), so two runs timed apart cannot
resolve a few per cent. A chunk of each in turn puts the same load on both.

Reported: for every run its wall and CPU seconds and real-time factors (per
wall second and per CPU second), the long run's without the short runs
advanced beside it; ``paired_start`` and ``paired_end``, the CPU time of
the long run's first and last window over the short run's beside it; and
``late_over_early`` = ``paired_start / paired_end``: the real-time factor
of the long run's last window over its first, each measured against a fresh
run at the same moment (1: a late second costs what an early one does; the
two logging periods cancel in it). The target is on that ratio. Its floor:
the two windows' fresh runs are two diagrams, and two diagrams built one
after the other and advanced side by side differed by 1.6-3.8 % of CPU time
(benchmarks/README.md, issue 23), as much as the 3 % the target allows.
"""

import os
import tempfile
import time

import numpy as np

from coopmanip.diagrams.analysis.bench.cases import BENCH_SCENARIO
from coopmanip.diagrams.results.log_store import LogSpool
from coopmanip.diagrams.run.build import MakeCooperativeDiagram, logging_period
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import CHUNK_S, advance, make_simulator

DEFAULT_DURATIONS = (15.0, 120.0)


def check_durations(short_s, long_s):
    """Raises ValueError unless both are whole numbers of chunks and the
    long run holds two windows of the short one."""
    for name, value in (("short", short_s), ("long", long_s)):
        if value <= 0 or abs(value / CHUNK_S - round(value / CHUNK_S)) > 1e-9:
            raise ValueError(f"the {name} run's duration {value:g} s is not a whole number of "
                             f"{CHUNK_S:g} s chunks")
    if long_s < 2 * short_s - 1e-9:
        raise ValueError(f"the long run ({long_s:g} s) must last at least twice the short one ({short_s:g} s)")


def run_length_scenario(duration):
    """``BENCH_SCENARIO`` over ``duration`` s, its circle repeated to cover it, unrecorded."""
    scenario = load_scenario(name=BENCH_SCENARIO, text="{visualization: {record: false}}")
    scenario.duration = duration
    scenario.trajectory.revolutions = max(1, int(np.ceil(duration / scenario.trajectory.period - 1e-9)))
    return scenario


class _ShortRun:
    """A fresh short run advanced a chunk at a time, as ``advance`` does."""

    def __init__(self, scenario, folder):
        self.scenario = scenario
        built = MakeCooperativeDiagram(scenario)
        self.simulator, _ = make_simulator(scenario, built)
        self.spool = LogSpool(built.loggers, folder=folder)
        self.simulator.Initialize()
        self.t = 0.0
        self.wall_s = self.cpu_s = 0.0

    def chunk(self):
        wall, cpu = time.perf_counter(), time.process_time()
        self.t = min(self.scenario.duration, self.t + CHUNK_S)
        self.simulator.AdvanceTo(self.t)
        self.spool.drain(self.simulator.get_mutable_context())
        self.wall_s += time.perf_counter() - wall
        self.cpu_s += time.process_time() - cpu

    def row(self):
        self.spool.close()
        return _row(self.scenario, self.spool.counts["time"], self.wall_s, self.cpu_s)


def _row(scenario, samples, wall, cpu):
    d = scenario.duration
    return {"simulated_s": d, "log_period_s": logging_period(scenario), "samples": samples, "wall_s": wall,
            "cpu_s": cpu, "real_time_factor": d / wall, "cpu_real_time_factor": d / cpu,
            "load_average": os.getloadavg()[0]}


class _Pairing:
    """Run hooks of the long run: at each chunk's end inside a window, the
    long run's chunk is timed (since the previous hook) and the window's
    short run advances one chunk. The hooks' own time is kept apart."""

    def __init__(self, short_s, long_s, folder):
        self._short_scenario = run_length_scenario(short_s)
        self._folder = folder
        chunks = round(short_s / CHUNK_S)
        self.windows = {"start": [k * CHUNK_S for k in range(1, chunks + 1)],
                        "end": [long_s - short_s + k * CHUNK_S for k in range(1, chunks + 1)]}
        self.long = {name: {"wall_s": 0.0, "cpu_s": 0.0} for name in self.windows}
        self.short = {}
        self.hook_wall_s = self.hook_cpu_s = 0.0
        self._mark = None
        self._run = None

    def events(self):
        """The hooks in time order (the run sorts them stably: when the long
        run is twice the short one, the first window's last pair comes
        before the second window's start at the same time)."""
        hooks = []
        for name, times in self.windows.items():
            hooks.append((times[0] - CHUNK_S, self._begin()))
            hooks += [(t, self._pair(name, last=t == times[-1])) for t in times]
        return hooks

    def _begin(self):
        def begin(root):
            wall, cpu = time.perf_counter(), time.process_time()
            self._run = _ShortRun(self._short_scenario, self._folder)
            self._done(wall, cpu)
        return begin

    def _pair(self, name, last):
        def pair(root):
            wall, cpu = time.perf_counter(), time.process_time()
            self.long[name]["wall_s"] += wall - self._mark[0]
            self.long[name]["cpu_s"] += cpu - self._mark[1]
            self._run.chunk()
            if last:
                self.short[name] = self._run.row()
            self._done(wall, cpu)
        return pair

    def _done(self, wall, cpu):
        self._mark = (time.perf_counter(), time.process_time())
        self.hook_wall_s += self._mark[0] - wall
        self.hook_cpu_s += self._mark[1] - cpu


def run_length(durations=DEFAULT_DURATIONS, spool_dir=None, progress=None):
    """The long run with a fresh short run beside its first and its last
    window; the rows and ratios (module docstring)."""
    short_s, long_s = durations
    check_durations(short_s, long_s)
    scenario = run_length_scenario(long_s)
    with tempfile.TemporaryDirectory(dir=spool_dir) as folder:
        pairing = _Pairing(short_s, long_s, folder)
        built = MakeCooperativeDiagram(scenario)
        built.events.extend(pairing.events())
        simulator, _ = make_simulator(scenario, built)
        with LogSpool(built.loggers, folder=folder) as spool:
            simulator.Initialize()
            wall, cpu = time.perf_counter(), time.process_time()
            advance(scenario, built, simulator, spool)
            wall = time.perf_counter() - wall - pairing.hook_wall_s
            cpu = time.process_time() - cpu - pairing.hook_cpu_s
            long_row = _row(scenario, spool.counts["time"], wall, cpu)
    start, end = pairing.short["start"], pairing.short["end"]
    long_row["windows"] = pairing.long
    out = {"short": start, "long": long_row, "short_again": end}
    for key in ("real_time_factor", "cpu_real_time_factor"):
        out[f"{key}_ratio"] = long_row[key] / ((start[key] + end[key]) / 2)
    out["paired_start"] = pairing.long["start"]["cpu_s"] / start["cpu_s"]
    out["paired_end"] = pairing.long["end"]["cpu_s"] / end["cpu_s"]
    out["late_over_early"] = out["paired_start"] / out["paired_end"]
    if progress is not None:
        print(f"  {long_s:g} s simulated in {wall:.1f} s, CPU {cpu:.1f} s (real-time factor "
              f"{long_row['real_time_factor']:.3f}, per CPU second {long_row['cpu_real_time_factor']:.3f}); "
              f"beside a fresh {short_s:g} s run: CPU ratio {out['paired_start']:.3f} over the first "
              f"{short_s:g} s, {out['paired_end']:.3f} over the last", file=progress, flush=True)
    return out
