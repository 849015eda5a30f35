"""Does a simulated second cost more late in a run, and is it the log? Runs interleaved chunk by chunk.

  python -m benchmarks.log_growth [--duration 60] [--fresh-every 15] [--gc on|off]
                                  [--cases default,coarse,off,fresh] [--bare] [--json FILE]

(from the checkout's root). Several runs of kawasaki_experiment (the circle
repeated to cover ``--duration``, no replay) advanced side by side in one
process, a 0.25 s chunk of each in turn, each exactly as the run loop of
``diagrams/run/simulate.py`` advances it: ``AdvanceTo`` the chunk's end,
then ``LogSpool.drain`` into anonymous files in a folder on disk (as
``coop simulate``). The cases:

- ``default``: ``log_period: 0`` as shipped (every control tick logged for
  a run of up to 60 s; the automatic rule of ``logging_period``);
- ``every2``: the log at a fixed 1 ms (every second tick; not run unless
  asked for in ``--cases``);
- ``coarse``: the log at a fixed 5 ms (every 10th tick);
- ``off``: one sample a run (the loggers still in the diagram, publishing
  almost never);
- ``fresh``: as ``default``, but a new diagram, simulator and spool every
  ``--fresh-every`` simulated seconds (a whole number of revolutions, so it
  is always at the long runs' phase of the circle): what a second costs
  early in a run, at the same moment of the machine's load.

With ``--bare`` every case is the run's loggers alone (``BareRun``: a
constant of each logged signal's size into a ``LogVectorOutput`` at the
case's period, drained the same way): Drake's logging and the spool without
the controllers and the plant, a 120 s run in under a minute.

Interleaving is what makes the comparison survive a shared machine: every
case sees the same load within a second; the order of the cases turns by one
every round, so that none is always first after another. For every chunk of every case it
records the CPU time (``time.process_time``: user + system of this
process), the wall time, the drain's own CPU time, the system CPU time and
minor page faults (``getrusage``), and the garbage collector's collections
and the CPU time in them (``gc.callbacks``).

Prints, per window of simulated time, each case's CPU seconds per simulated
second and its ratio to ``fresh`` (and ``default`` / ``off``, the cost of
logging), the slope of that ratio against simulated time (% per 10 s), the
drain and collector shares. ``--gc off`` runs with the cyclic collector
disabled after the builds. Writes every chunk to ``--json``.
"""

import argparse
import gc
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from coopmanip.diagrams.results.log_store import LogSpool
from coopmanip.diagrams.run.build import MakeCooperativeDiagram, logging_period
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import make_simulator

CHUNK_S = 0.25
CASES = ("default", "coarse", "off", "fresh")
# Every case's log_period (None: the scenario's 0, the automatic rule; "off":
# the whole duration, one sample at each end).
PERIODS = {"default": None, "every2": 0.001, "coarse": 0.005, "off": "off", "fresh": None}


class GcTimer:
    """Collections per generation and CPU seconds spent in them since the last ``take``."""

    def __init__(self):
        self._start = None
        self.take()

    def __call__(self, phase, info):
        if phase == "start":
            self._start = time.process_time()
        else:
            self.collections[info["generation"]] += 1
            self.cpu_s += time.process_time() - self._start

    def take(self):
        taken = getattr(self, "collections", None), getattr(self, "cpu_s", None)
        self.collections, self.cpu_s = [0, 0, 0], 0.0
        return taken


def scenario_for(duration, log_period=None):
    """kawasaki_experiment over ``duration`` (the circle repeated), unrecorded."""
    scenario = load_scenario(name="kawasaki_experiment", text="{visualization: {record: false}}")
    scenario.duration = duration
    scenario.trajectory.revolutions = int(np.ceil(duration / scenario.trajectory.period))
    if log_period is not None:
        scenario.log_period = log_period
    return scenario


class Run:
    """One run advanced chunk by chunk as the run loop does."""

    def __init__(self, scenario, folder):
        self.scenario = scenario
        self.built = MakeCooperativeDiagram(scenario)
        self.simulator, _ = make_simulator(scenario, self.built)
        self.spool = LogSpool(self.built.loggers, folder=folder)
        self.simulator.Initialize()
        self.t = 0.0

    def chunk(self):
        """(CPU s of AdvanceTo + drain, CPU s of the drain alone)."""
        start = time.process_time()
        self.t += CHUNK_S
        self.simulator.AdvanceTo(self.t)
        advanced = time.process_time()
        self.spool.drain(self.simulator.get_mutable_context())
        end = time.process_time()
        return end - start, end - advanced

    def close(self):
        self.spool.close()


class BareRun(Run):
    """The run's loggers alone: each logs a constant of its signal's size at
    the run's logging period (``ConstantVectorSource`` -> ``LogVectorOutput``),
    drained as the run loop drains them. What Drake's loggers and the spool
    cost, without the controllers and the plant."""

    _sizes = None

    def __init__(self, scenario, folder):
        if BareRun._sizes is None:  # the real diagram's signals, built once
            BareRun._sizes = [lg.get_input_port().size() for lg in MakeCooperativeDiagram(scenario).loggers.values()]
        self.scenario = scenario
        builder = DiagramBuilder()
        period = logging_period(scenario)
        loggers = {}
        for i, size in enumerate(BareRun._sizes):
            source = builder.AddSystem(ConstantVectorSource(np.arange(size, dtype=float)))
            loggers[f"signal{i}"] = LogVectorOutput(source.get_output_port(), builder, period)
        self.simulator = Simulator(builder.Build())
        self.spool = LogSpool(loggers, folder=folder)
        self.simulator.Initialize()
        self.t = 0.0


def measure(duration, *, cases=CASES, fresh_every=15.0, gc_mode="on", folder=None, progress=None, bare=False):
    """{case: [per-chunk row]} of the cases advanced side by side."""
    periods = {case: duration if PERIODS[case] == "off" else PERIODS[case] for case in cases}
    scenarios = {case: scenario_for(duration, periods[case]) for case in cases}
    timer = GcTimer()
    rows = {case: [] for case in cases}
    with tempfile.TemporaryDirectory(dir=folder) as spool_dir:
        kind = BareRun if bare else Run
        runs = {case: kind(scenarios[case], spool_dir) for case in cases}
        gc.collect()
        gc.callbacks.append(timer)
        if gc_mode == "off":
            gc.disable()
        try:
            chunks = round(duration / CHUNK_S)
            for k in range(chunks):
                t = k * CHUNK_S
                if "fresh" in runs and k > 0 and abs(t / fresh_every - round(t / fresh_every)) < 1e-9:
                    runs["fresh"].close()
                    runs["fresh"] = kind(scenarios["fresh"], spool_dir)
                for case in cases[k % len(cases):] + cases[:k % len(cases)]:
                    timer.take()
                    wall = time.perf_counter()
                    before = resource.getrusage(resource.RUSAGE_SELF)
                    cpu, drain = runs[case].chunk()
                    after = resource.getrusage(resource.RUSAGE_SELF)
                    wall = time.perf_counter() - wall
                    collections, gc_cpu = timer.take()
                    rows[case].append({"t": t + CHUNK_S, "cpu_s": cpu, "wall_s": wall, "drain_cpu_s": drain,
                                       "user_s": after.ru_utime - before.ru_utime,
                                       "sys_s": after.ru_stime - before.ru_stime,
                                       "minor_faults": after.ru_minflt - before.ru_minflt,
                                       "gc_collections": collections, "gc_cpu_s": gc_cpu,
                                       "samples": runs[case].spool.counts["time"]})
                if progress is not None and (k + 1) % 20 == 0:
                    print(f"  t = {t + CHUNK_S:6.2f} s  " + "  ".join(
                        f"{c} {sum(r['cpu_s'] for r in rows[c][-20:]) / 5:.3f}" for c in cases)
                        + f"  CPU s/s, load {os.getloadavg()[0]:.1f}", file=progress, flush=True)
        finally:
            gc.callbacks.remove(timer)
            gc.enable()
            for run in runs.values():
                run.close()
    return rows, {case: logging_period(s) for case, s in scenarios.items()}


def summarize(rows, width_s=5.0, skip_s=1.0, block_s=None):
    """Per window: CPU s per simulated second of every case and the ratios;
    the slope of each ratio against t (% per 10 s, from ``skip_s`` on)."""
    cases = list(rows)
    n = len(rows[cases[0]])
    per = round(width_s / CHUNK_S)
    windows = []
    for start in range(0, n, per):
        w = {"from_s": start * CHUNK_S}
        for case in cases:
            inside = rows[case][start:start + per]
            span = len(inside) * CHUNK_S
            w[case] = sum(r["cpu_s"] for r in inside) / span
            w[f"{case}_drain"] = sum(r["drain_cpu_s"] for r in inside) / span
            w[f"{case}_gc"] = sum(r["gc_cpu_s"] for r in inside) / span
            w[f"{case}_sys"] = sum(r.get("sys_s", 0.0) for r in inside) / span
            w[f"{case}_faults"] = sum(r.get("minor_faults", 0) for r in inside) / span
        windows.append(w)
    ratios = {}
    kept = slice(round(skip_s / CHUNK_S), None)
    t = np.array([r["t"] for r in rows[cases[0]]])[kept]
    for num, den in (("default", "fresh"), ("coarse", "fresh"), ("off", "fresh"), ("default", "off"),
                     ("every2", "off"), ("coarse", "off"), ("default", "every2")):
        if num in rows and den in rows:
            a = np.array([r["cpu_s"] for r in rows[num]])[kept]
            b = np.array([r["cpu_s"] for r in rows[den]])[kept]
            ratio = a / b
            slope = np.polyfit(t, ratio, 1)[0]
            # Totals over the first and the last quarter of the run.
            q = len(t) // 4
            ratios[f"{num}/{den}"] = {
                "slope_percent_per_10s": 100 * slope * 10 / ratio.mean(),
                "first_quarter": a[:q].sum() / b[:q].sum(),
                "last_quarter": a[-q:].sum() / b[-q:].sum(),
            }
            if block_s:  # ratios of totals per block of simulated time (each fresh run's life)
                a_all = np.array([r["cpu_s"] for r in rows[num]])
                b_all = np.array([r["cpu_s"] for r in rows[den]])
                per = round(block_s / CHUNK_S)
                ratios[f"{num}/{den}"]["blocks"] = [a_all[k:k + per].sum() / b_all[k:k + per].sum()
                                                    for k in range(0, n, per)]
    return windows, ratios


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--fresh-every", type=float, default=15.0)
    parser.add_argument("--cases", default=",".join(CASES))
    parser.add_argument("--gc", choices=("on", "off"), default="on")
    parser.add_argument("--window", type=float, default=5.0)
    parser.add_argument("--folder", type=Path, default=Path("out"), help="where the spools go (on disk)")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--bare", action="store_true", help="the loggers alone (BareRun), not the whole diagram")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    cases = tuple(args.cases.split(","))
    args.folder.mkdir(parents=True, exist_ok=True)
    load = [os.getloadavg()[0]]
    cpu0, wall0 = time.process_time(), time.perf_counter()
    rows, periods = measure(args.duration, cases=cases, fresh_every=args.fresh_every, gc_mode=args.gc,
                            folder=args.folder, progress=None if args.quiet else sys.stderr, bare=args.bare)
    load.append(os.getloadavg()[0])
    windows, ratios = summarize(rows, args.window, block_s=args.fresh_every)
    result = {"duration_s": args.duration, "bare": args.bare, "log_period_s": periods, "gc": args.gc,
              "cpu_s": time.process_time() - cpu0, "wall_s": time.perf_counter() - wall0,
              "load_average_start_end": load, "ratios": ratios, "windows": windows}
    # CPU s per simulated s of each case; then the first case's drain, gc,
    # system CPU s per simulated s and minor page faults per simulated s.
    first = cases[0]
    print("  from   " + "  ".join(f"{c:>8s}" for c in cases) + f"   {first}: drain     gc    sys  faults")
    for w in windows:
        print(f"  {w['from_s']:5.1f}  " + "  ".join(f"{w[c]:8.3f}" for c in cases)
              + f"   {w[first + '_drain']:.4f} {w[first + '_gc']:.4f} {w[first + '_sys']:.4f} "
              f"{w[first + '_faults']:6.0f}")
    print(json.dumps({k: v for k, v in result.items() if k != "windows"}, indent=1))
    if args.json is not None:
        args.json.write_text(json.dumps(result | {"rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
