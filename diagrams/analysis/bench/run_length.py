"""Does a simulated second cost the same in a long run as in a short one?

The bench's long-run case: ``kawasaki_experiment`` (no replay, the circle
repeated to cover the duration) over a short and a long duration (15 s and
120 s by default), back to back in one process, each run's loop timed as
``coop simulate`` runs it (``diagrams/run/simulate.py``'s ``advance``: 0.25 s
chunks, the log streamed after every chunk into anonymous files on disk),
building and the metrics after the loop left out. Both use the scenario's
logging rule (``log_period: 0``: every control tick up to 120,000 samples,
so the 120 s run logs every second tick).

The short run is run twice, before and after the long one (short, long,
short): the long run is compared with the mean of the two, which cancels a
load that drifts steadily over the measurement, and the two short runs'
ratio is the measurement's own control (how far apart two identical runs
came out).

Reported per run: wall and CPU seconds, the real-time factor (simulated
seconds per wall second) and the same per CPU second; the ratios long /
short of both. The CPU time is what the other processes of a shared
machine disturb least: the target is on its ratio.
"""

import os
import tempfile
import time

import numpy as np

from coopmanip.diagrams.analysis.bench.cases import BENCH_SCENARIO
from coopmanip.diagrams.results.log_store import LogSpool
from coopmanip.diagrams.run.build import MakeCooperativeDiagram, logging_period
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import advance, make_simulator

DEFAULT_DURATIONS = (15.0, 120.0)


def run_length_scenario(duration):
    """``BENCH_SCENARIO`` over ``duration`` s, its circle repeated to cover it, unrecorded."""
    scenario = load_scenario(name=BENCH_SCENARIO, text="{visualization: {record: false}}")
    scenario.duration = duration
    scenario.trajectory.revolutions = max(1, int(np.ceil(duration / scenario.trajectory.period - 1e-9)))
    return scenario


def time_run_loop(scenario, spool_dir):
    """{wall_s, cpu_s, ...} of the run loop of ``scenario``, its log streamed into ``spool_dir``."""
    built = MakeCooperativeDiagram(scenario)
    simulator, _ = make_simulator(scenario, built)
    with LogSpool(built.loggers, folder=spool_dir) as spool:
        simulator.Initialize()
        wall, cpu = time.perf_counter(), time.process_time()
        advance(scenario, built, simulator, spool)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        samples = spool.counts["time"]
    d = scenario.duration
    return {"simulated_s": d, "log_period_s": logging_period(scenario), "samples": samples,
            "wall_s": wall, "cpu_s": cpu, "real_time_factor": d / wall, "cpu_real_time_factor": d / cpu,
            "load_average": os.getloadavg()[0]}


def run_length(durations=DEFAULT_DURATIONS, spool_dir=None, progress=None):
    """The short, the long and the short run again, back to back; their
    rows and ratios."""
    short_s, long_s = durations
    rows = {}
    with tempfile.TemporaryDirectory(dir=spool_dir) as folder:
        for key, duration in (("short", short_s), ("long", long_s), ("short_again", short_s)):
            rows[key] = time_run_loop(run_length_scenario(duration), folder)
            if progress is not None:
                r = rows[key]
                print(f"  {duration:g} s simulated in {r['wall_s']:.1f} s (real-time factor "
                      f"{r['real_time_factor']:.3f}; CPU {r['cpu_s']:.1f} s, {r['cpu_real_time_factor']:.3f})",
                      file=progress, flush=True)
    out = dict(rows)
    for key in ("real_time_factor", "cpu_real_time_factor"):
        shorts = (rows["short"][key] + rows["short_again"][key]) / 2
        out[f"{key}_ratio"] = rows["long"][key] / shorts
        out[f"{key}_short_control"] = rows["short_again"][key] / rows["short"][key]
    return out
