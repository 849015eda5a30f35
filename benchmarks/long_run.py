"""Memory and cost of a long run: does a 10-minute kawasaki_experiment stay flat?

  python -m benchmarks.long_run [--duration 600] [--log-period 0.005] [--out DIR] [--json FILE]

(from the checkout's root). One ``simulate`` of kawasaki_experiment over
``--duration`` simulated seconds (the circle repeated to cover it, no replay)
into ``--out``, exactly as ``coop simulate`` runs it: the log streams to disk
during the run (``diagrams/log_store.py``) and ``log.npz`` is written from the
maps at the end. It records, at every progress line of the run (about every
2 s of wall time), the simulated time, the process's CPU time, its resident
memory (VmRSS) and the load average; at the end the peak resident memory
(VmHWM, ru_maxrss), the size of log.npz, and whether it loads back complete
(every sample from 0 to the duration, finite). Then, on the log read back, it
times the steps after the loop on their own: ``run_summary`` and the
controller's metrics (``kawasaki_metrics``).

What to compare: the CPU time per simulated second early in the run against
late in it (the machine is shared, so CPU time rather than wall time), and
against a short run of the same settings (``--duration 15``) run at the same
time as the long one. Prints one JSON document (also written to ``--json``).
"""

import argparse
import json
import os
import re
import resource
import sys
import time
from pathlib import Path

import numpy as np

from coopmanip.diagrams.analysis import run_summary
from coopmanip.diagrams.build import MakeCooperativeDiagram
from coopmanip.diagrams.scenario import load_scenario
from coopmanip.diagrams.simulate import simulate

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

    def __init__(self, echo=None):
        self.rows = []
        self._echo = echo
        self._cpu0 = time.process_time()
        self._wall0 = time.perf_counter()

    def write(self, text):
        for match in _PROGRESS.finditer(text):
            self.rows.append({
                "t": float(match.group(1)),
                "cpu": time.process_time() - self._cpu0,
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=600.0)
    parser.add_argument("--log-period", type=float, default=None,
                        help="scenario log_period (s); default the scenario's")
    parser.add_argument("--out", type=Path, default=None, help="results folder (default out/long_run_<duration>)")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--no-post", action="store_true", help="skip timing the metrics on their own")
    parser.add_argument("--echo", action="store_true", help="show the progress lines")
    args = parser.parse_args(argv)

    scenario = load_scenario(name="kawasaki_experiment", text="{visualization: {record: false}}")
    scenario.duration = args.duration
    scenario.trajectory.revolutions = int(np.ceil(args.duration / scenario.trajectory.period))
    if args.log_period is not None:
        scenario.log_period = args.log_period
    period = scenario.log_period or scenario.controller.control_period
    out_dir = (args.out or Path("out") / f"long_run_{args.duration:g}").resolve()

    recorder = Recorder(echo=sys.stderr if args.echo else None)
    rss_start = status_mb("VmRSS")
    wall0, cpu0 = time.perf_counter(), time.process_time()
    summary = simulate(scenario, out_dir=out_dir, progress=recorder)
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
        },
        "after_loop_cpu_s": cpu - loop_end["cpu"],
        "log_npz_bytes": (out_dir / "log.npz").stat().st_size,
        "log_npz_bytes_per_sim_s": (out_dir / "log.npz").stat().st_size / d,
        "log": check_log(out_dir / "log.npz", d, period),
        "load_average": {"min": min(r["load"] for r in rows), "max": max(r["load"] for r in rows)},
        "leftover_spools": sorted(p.name for p in out_dir.parent.glob(".log-spool-*")),
        "summary": {k: summary.get(k) for k in ("complete", "object_position_error_rms_m",
                                                  "object_mass_estimate_kg", "max_grasp_violation_m")},
        "rows": rows,
    }
    if not args.no_post:
        result["post_run"] = time_post_run(scenario, out_dir)
    text = json.dumps(result, indent=1)
    if args.json is not None:
        args.json.write_text(text + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "rows"}, indent=1))


if __name__ == "__main__":
    main()
