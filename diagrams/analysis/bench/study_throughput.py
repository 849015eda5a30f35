"""Throughput of studies: samples of ``kawasaki_experiment`` per hour, run
directly one after the other in this process and through ``coop sweep`` on a
LocalCluster of 1 and of 2 worker processes (issue targets: 1 worker within
10 % of the direct loop, 2 workers at least 1.8 times faster than it).

Each cluster is started before its timing, and every worker builds the
first sample's diagram once before the samples are submitted (``run_study``
warms them), as this process does before the direct loop: the ratios
compare steady throughput, not the one-off costs of a process (imports, the
arm regressors' derivation), which a real study pays once per worker. The machine's load is recorded beside the
numbers: on a loaded 2-core machine the cluster waits for cores and the
wall times mean little (the CPU time per sample says more).
"""

import os
import tempfile
import time
from pathlib import Path

from coopmanip.diagrams.analysis.sweep import Parameter, Study, make_tasks, run_sample, run_study
from coopmanip.diagrams.analysis.sweep.worker import warm

BENCH_SCENARIO = "kawasaki_experiment"


def throughput_study(samples, duration):
    """``samples`` runs of the adaptive scheme on the reference experiment,
    ``duration`` simulated seconds each, over the object's mass."""
    return Study(
        name="bench_throughput", kind="simulate", seed=1, samples=samples, scenario=BENCH_SCENARIO,
        scenario_text=(f"{{duration: {duration!r}, controller: {{type: kawasaki}}, "
                       "visualization: {record: false}}"),
        parameters=[Parameter(field="object.mass", distribution="uniform", low=0.04, high=0.06)],
    )


def _cpu_s():
    """CPU seconds of this process and its finished children."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def study_throughput(*, samples=4, duration=3.0):
    """{"direct" | "workers_1" | "workers_2": {wall_s, samples_per_hour, ...}}
    and the ratios the targets compare."""
    study = throughput_study(samples, duration)
    result = {"samples": samples, "simulated_s_per_sample": duration,
              "load_average_start": os.getloadavg()}
    tasks = make_tasks(study)
    warm(tasks[0])
    wall, cpu = time.perf_counter(), _cpu_s()
    for task in tasks:
        row = run_sample(task)
        if row["status"] != "ok":
            raise RuntimeError(f"bench sample {task.index} failed: {row['error']}")
    result["direct"] = _entry(samples, time.perf_counter() - wall, _cpu_s() - cpu)
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            summary = run_study(study, Path(out) / "study", workers=workers, progress=None)
            # From the first submission to the last row: the cluster's own
            # start-up (about 2 s) is outside, as it is once per study.
            entry = _entry(samples, summary["execution_wall_time_s"], None)
            entry.update(failed=summary["failed"], total_wall_s=summary["total_wall_time_s"])
            result[f"workers_{workers}"] = entry
    direct = result["direct"]["wall_s"]
    result["workers_1_over_direct"] = result["workers_1"]["wall_s"] / direct
    result["direct_over_workers_2"] = direct / result["workers_2"]["wall_s"]
    result["load_average_end"] = os.getloadavg()
    return result


def _entry(samples, wall, cpu):
    entry = {"wall_s": wall, "wall_s_per_sample": wall / samples, "samples_per_hour": 3600.0 * samples / wall}
    if cpu is not None:
        entry["cpu_s_per_sample"] = cpu / samples
    return entry
