"""Memory and cost of a long run: does a 10-minute kawasaki_experiment stay flat?

  python -m benchmarks.long_run [--duration 600] [--log-period 0.005] [--out DIR] [--json FILE]

(from the checkout's root). One ``simulate`` of kawasaki_experiment over
``--duration`` simulated seconds (the circle repeated to cover it, no replay)
into ``--out``, exactly as ``coop simulate`` runs it: the log streams to disk
during the run (``diagrams/results/log_store.py``) and ``log.npz`` is written from the
maps at the end. It records, at every progress line of the run (about every
2 s of wall time), the simulated time, the process's CPU time, its resident
memory (VmRSS) and the load average; at the end the peak resident memory
(VmHWM, ru_maxrss), the size of log.npz, and whether it loads back complete
(every sample from 0 to the duration, finite). Then, on the log read back, it
times the steps after the loop on their own: ``run_summary`` and the
controller's metrics (``kawasaki_metrics``).

What to compare: the CPU time per simulated second early in the run against
late in it (the machine is shared, so CPU time rather than wall time). Since
the load changes over 20 minutes, the first and the last ``--pair-window``
seconds (15) are also paired second by second with a fresh 15 s run advanced
in the same process right after each (``Pairing``): the ratio long / short
at the end is the comparison, the one at the start (both runs fresh) its
control. The short runs add their diagram to the resident memory measured.
Prints one JSON document (also written to ``--json``).
"""

import argparse
import copy
import json
import os
import re
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from coopmanip.diagrams.results.log_metrics import run_summary
from coopmanip.diagrams.results.log_store import LogSpool
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import make_simulator, simulate

_PROGRESS = re.compile(r"t =\s*([0-9.]+)\s*/")


def status_mb(field):
    """A memory field of /proc/self/status (VmRSS, VmHWM, ...) in MB."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    return float("nan")


class Recorder:
    """A progress stream that records (t, CPU s, wall s, RSS MB, load) at
    each progress line the run prints."""

    def __init__(self, echo=None, exclude=None):
        self.rows = []
        self._echo = echo
        # CPU seconds spent meanwhile on something else (the paired short
        # runs), left out of "cpu".
        self._exclude = exclude or (lambda: 0.0)
        self._cpu0 = time.process_time()
        self._wall0 = time.perf_counter()

    def write(self, text):
        for match in _PROGRESS.finditer(text):
            self.rows.append({
                "t": float(match.group(1)),
                "cpu": time.process_time() - self._cpu0 - self._exclude(),
                "wall": time.perf_counter() - self._wall0,
                "rss_mb": status_mb("VmRSS"),
                "load": os.getloadavg()[0],
            })
        if self._echo is not None:
            self._echo.write(text)
        return len(text)

    def flush(self):
        if self._echo is not None:
            self._echo.flush()


def cpu_per_simulated_second(rows, start, stop):
    """CPU seconds per simulated second between the progress lines nearest
    ``start`` and ``stop`` (simulated s), or None."""
    inside = [r for r in rows if start <= r["t"] <= stop]
    if len(inside) < 2:
        return None
    first, last = inside[0], inside[-1]
    return (last["cpu"] - first["cpu"]) / (last["t"] - first["t"])


def check_log(path, duration, period):
    """What a reader of log.npz finds: sample count, time span, finiteness."""
    with np.load(path) as data:
        t = data["time"]
        names = list(data.files)
        finite = all(np.isfinite(data[k]).all() for k in names)
        lengths = {len(data[k]) for k in names}
    expected = round(duration / period) + 1
    return {
        "signals": len(names),
        "samples": len(t),
        "expected_samples": expected,
        "t_first": float(t[0]),
        "t_last": float(t[-1]),
        "all_finite": bool(finite),
        "same_length": len(lengths) == 1,
        "complete": bool(len(t) == expected and abs(t[-1] - duration) < 1e-9 and finite and len(lengths) == 1),
    }


def time_post_run(scenario, out_dir):
    """Seconds of run_summary and of the controller's metrics on the log
    read back (into memory), and the resident memory they add."""
    built = MakeCooperativeDiagram(scenario)
    with np.load(out_dir / "log.npz") as data:
        log = {k: data[k] for k in data.files if not k.startswith(("lyapunov.", "object.wrench_e",
                                                                   "object.wrench_i", "object.position_d"))}
    rss0 = status_mb("VmRSS")
    t0 = time.process_time()
    run_summary(scenario, built, log, 1.0)
    t1 = time.process_time()
    built.controller.metrics(scenario, built, log)
    t2 = time.process_time()
    return {"run_summary_cpu_s": t1 - t0, "metrics_cpu_s": t2 - t1,
            "rss_added_mb": status_mb("VmRSS") - rss0}


class Pairing:
    """The run's CPU time per simulated second at its start and at its end,
    each second paired with a second of a fresh short run of the same
    scenario advanced right after it in the same process (the run loop's
    chunks, its log streamed the same way): the ratio of the two sees the
    same machine load, which a comparison between separate runs does not.

    ``events(duration)`` are run hooks (``built.events``) at every whole
    second of the two windows; the long run's second is the CPU time since
    the previous hook returned."""

    def __init__(self, scenario, window_s, spool_dir):
        self._scenario = copy.deepcopy(scenario)
        self._scenario.duration = window_s
        self._window = int(window_s)
        self._spool_dir = spool_dir
        self.pairs = {"start": [], "end": []}
        self._short = None
        self._mark = None
        # CPU seconds spent in the hooks (building and advancing the short
        # runs), for the recorder to leave out of the long run's.
        self.cpu_spent = 0.0

    def events(self, duration):
        end = int(duration)
        hooks = [(0.0, self._begin("start"))] + [(float(k), self._pair("start")) for k in range(1, self._window + 1)]
        first = end - self._window
        hooks += [(float(first), self._begin("end"))]
        hooks += [(float(k), self._pair("end")) for k in range(first + 1, end + 1)]
        return hooks

    def _begin(self, window):
        def begin(root):
            start = time.process_time()
            if self._short is not None:
                self._short[2].close()
            built = MakeCooperativeDiagram(self._scenario)
            simulator, _ = make_simulator(self._scenario, built)
            simulator.Initialize()
            self._short = (built, simulator, LogSpool(built.loggers, folder=self._spool_dir))
            self._mark = time.process_time()
            self.cpu_spent += self._mark - start
        return begin

    def _pair(self, window):
        def pair(root):
            entered = time.process_time()
            long_cpu = entered - self._mark
            _, simulator, spool = self._short
            t = simulator.get_context().get_time()
            start = time.process_time()
            for k in range(1, 5):  # the run loop's 0.25 s chunks
                simulator.AdvanceTo(t + 0.25 * k)
                spool.drain(simulator.get_mutable_context())
            short_cpu = time.process_time() - start
            self.pairs[window].append({"t_long": root.get_time(), "t_short": t + 1.0,
                                       "long_cpu": long_cpu, "short_cpu": short_cpu,
                                       "load": os.getloadavg()[0]})
            self._mark = time.process_time()
            self.cpu_spent += self._mark - entered
        return pair

    def report(self):
        """Per window: median CPU per simulated second of each run, the
        median and the total ratio long / short."""
        out = {}
        for window, rows in self.pairs.items():
            if not rows:
                continue
            rows = rows[1:]  # the first second holds the short run's start-up
            ratios = [r["long_cpu"] / r["short_cpu"] for r in rows]
            out[window] = {
                "seconds": len(rows),
                "long_cpu_per_sim_s_median": statistics.median(r["long_cpu"] for r in rows),
                "short_cpu_per_sim_s_median": statistics.median(r["short_cpu"] for r in rows),
                "ratio_median": statistics.median(ratios),
                "ratio_of_totals": sum(r["long_cpu"] for r in rows) / sum(r["short_cpu"] for r in rows),
            }
        return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=600.0)
    parser.add_argument("--log-period", type=float, default=None,
                        help="scenario log_period (s); default the scenario's")
    parser.add_argument("--out", type=Path, default=None, help="results folder (default out/long_run_<duration>)")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--no-post", action="store_true", help="skip timing the metrics on their own")
    parser.add_argument("--pair-window", type=float, default=15.0,
                        help="seconds at the start and at the end paired with a fresh short run (0: none)")
    parser.add_argument("--echo", action="store_true", help="show the progress lines")
    args = parser.parse_args(argv)

    scenario = load_scenario(name="kawasaki_experiment", text="{visualization: {record: false}}")
    scenario.duration = args.duration
    scenario.trajectory.revolutions = int(np.ceil(args.duration / scenario.trajectory.period))
    if args.log_period is not None:
        scenario.log_period = args.log_period
    period = scenario.log_period or scenario.controller.control_period
    out_dir = (args.out or Path("out") / f"long_run_{args.duration:g}").resolve()

    pairing = None
    if args.pair_window > 0:
        pairing = Pairing(scenario, args.pair_window, out_dir.parent)
    recorder = Recorder(echo=sys.stderr if args.echo else None,
                        exclude=None if pairing is None else lambda: pairing.cpu_spent)
    rss_start = status_mb("VmRSS")
    wall0, cpu0 = time.perf_counter(), time.process_time()
    summary = simulate(scenario, out_dir=out_dir, progress=recorder,
                       on_built=None if pairing is None else lambda built: built.events.extend(
                           pairing.events(scenario.duration)))
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    rows = recorder.rows
    if not rows:
        raise SystemExit("no progress lines recorded: did the progress format change?")
    loop_end = rows[-1]
    d = args.duration
    result = {
        "duration_s": d,
        "log_period_s": period,
        "revolutions": scenario.trajectory.revolutions,
        "rss_start_mb": rss_start,
        "rss_during_loop_mb": {"first": rows[0]["rss_mb"], "max": max(r["rss_mb"] for r in rows),
                               "last": loop_end["rss_mb"]},
        "vm_hwm_mb": status_mb("VmHWM"),
        "ru_maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "wall_s": wall,
        "cpu_s": cpu,
        "real_time_factor": summary.get("real_time_factor"),
        "cpu_per_sim_s": {
            "early (2-15 s)": cpu_per_simulated_second(rows, 2.0, 15.0),
            "late (last 60 s)": cpu_per_simulated_second(rows, d - 60.0, d) if d > 120 else None,
            "whole loop": cpu_per_simulated_second(rows, 0.0, d),
        },  # the short runs left out
        # CPU time after the loop (the log mapped back, summary, metrics,
        # figure, log.npz), without the short runs paired with it.
        "after_loop_cpu_s": cpu - (pairing.cpu_spent if pairing else 0.0) - loop_end["cpu"],
        "paired_short_runs_cpu_s": pairing.cpu_spent if pairing else 0.0,
        "log_npz_bytes": (out_dir / "log.npz").stat().st_size,
        "log_npz_bytes_per_sim_s": (out_dir / "log.npz").stat().st_size / d,
        "log": check_log(out_dir / "log.npz", d, period),
        "load_average": {"min": min(r["load"] for r in rows), "max": max(r["load"] for r in rows)},
        "beside_the_results": sorted(p.name for p in out_dir.parent.iterdir()),
        "summary": {k: summary.get(k) for k in ("complete", "object_position_error_rms_m",
                                                  "object_mass_estimate_kg", "max_grasp_violation_m")},
        "rows": rows,
    }
    if pairing is not None:
        result["paired"] = pairing.report()
        result["paired_rows"] = pairing.pairs
    if not args.no_post:
        result["post_run"] = time_post_run(scenario, out_dir)
    text = json.dumps(result, indent=1)
    if args.json is not None:
        args.json.write_text(text + "\n")
    print(json.dumps({k: v for k, v in result.items() if k not in ("rows", "paired_rows")}, indent=1))


if __name__ == "__main__":
    main()
