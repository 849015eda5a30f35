"""A study on 1 and 2 Dask workers against the same samples run directly in one
process, and the engine's cost per sample.

  python -m benchmarks.sweep_speedup [--samples N] [--duration S] [--trivial M] [--repeat R]

(from the checkout's root: the workers import the trivial kind from here).

1. The study: N samples of the hold controller, S simulated seconds each, over
   object.mass. Run directly, one after the other in this process
   (``run_sample``, no Dask), then with ``run_study`` on a LocalCluster of 1
   and of 2 worker processes. Each cluster is started and warmed first (every
   worker runs one sample), so the times are of the study, not of start-up.
   The direct, 1- and 2-worker runs alternate R times; the fastest of each counts
   (other work on the machine only ever slows a run down). Each run also
   says how many cores other programs kept busy meanwhile (/proc/stat less
   this process tree): a speed-up means something only where that is ~0.
   Beside the wall times, the CPU seconds a sample took (in this process
   run directly; in the nannies and workers on Dask), which other
   programs' load barely moves: the overhead of a worker shows there first.
   Targets: 1 worker within 10 % of the direct loop, 2 workers >= 1.8x
   faster than it.
2. The engine alone: M samples of a kind that returns at once, on 1 and 2
   workers: the wall time per sample is what Dask, the journal and the table
   cost on top of a sample's own work.

Prints one line per measurement and a summary; writes nothing but a
temporary folder. Not a test: the numbers depend on the machine and its load.
"""

import argparse
import os
import tempfile
import time
from pathlib import Path

from coopmanip.diagrams.analysis.sweep import Cluster, Parameter, Study, make_tasks, run_sample, run_study


def nothing(scenario):
    """A sample kind that does no work (for the engine's own cost)."""
    return {"mass": scenario.object.mass}


def _study(name, samples, *, kind="simulate", duration=1.0):
    return Study(
        name=name, kind=kind, seed=1, samples=samples,
        scenario_text=f"{{duration: {duration}, controller: {{type: hold}}, visualization: {{record: false}}}}",
        parameters=[Parameter(field="object.mass", distribution="uniform", low=0.03, high=0.1)],
    )


def _warm(task):
    run_sample(task)
    return os.getpid()


def _busy_cpu_s():
    """CPU seconds the whole machine has been busy (all cores, from /proc/stat)."""
    fields = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    idle = fields[3] + fields[4]  # idle, iowait
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _own_cpu_s(children_only=False):
    """CPU seconds of this process and its live children (the cluster), or of
    the children alone (nannies and workers: what the samples cost there)."""
    import psutil

    me = psutil.Process()
    total = 0.0
    for proc in ([] if children_only else [me]) + me.children(recursive=True):
        try:
            t = proc.cpu_times()
            total += t.user + t.system
        except psutil.NoSuchProcess:
            pass
    return total


def _on_cluster(study, workers, out):
    """run_study on a started, warmed LocalCluster; adds "other_load_cores",
    the cores other programs kept busy meanwhile, to the summary."""
    with Cluster(workers=workers) as cluster:
        warm_task = make_tasks(study)[0]
        cluster.client.run(_warm, warm_task)
        busy, own, workers_cpu = _busy_cpu_s(), _own_cpu_s(), _own_cpu_s(children_only=True)
        summary = run_study(study, out, scheduler=cluster.client.scheduler.address, progress=None)
        workers_cpu = _own_cpu_s(children_only=True) - workers_cpu
        others = (_busy_cpu_s() - busy) - (_own_cpu_s() - own)
    assert summary["ok"] == summary["samples"], summary
    summary["other_load_cores"] = max(0.0, others) / summary["total_wall_time_s"]
    # The workers' and nannies' CPU (not this process's: its table and
    # figures are no sample's cost).
    summary["cpu_s_per_sample"] = workers_cpu / summary["samples"]
    return summary


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=20, help="simulation samples (default 20)")
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds a sample (default 1)")
    parser.add_argument("--trivial", type=int, default=400, help="no-work samples (default 400)")
    parser.add_argument("--repeat", type=int, default=3, help="alternating runs of each (default 3)")
    args = parser.parse_args()
    print(f"cores: {len(os.sched_getaffinity(0))}, load average at start: "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    study = _study("bench_sim", args.samples, duration=args.duration)
    tasks = make_tasks(study)
    run_sample(tasks[0])  # imports and first build outside the timing
    times = {"direct": [], 1: [], 2: []}
    loads = {"direct": [], 1: [], 2: []}
    cpu = {"direct": [], 1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for repeat in range(args.repeat):
            busy, own = _busy_cpu_s(), _own_cpu_s()
            start = time.perf_counter()
            rows = [run_sample(task) for task in tasks]
            times["direct"].append(time.perf_counter() - start)
            own = _own_cpu_s() - own
            others = max(0.0, (_busy_cpu_s() - busy) - own) / times["direct"][-1]
            loads["direct"].append(others)
            cpu["direct"].append(own / len(tasks))
            assert all(row["status"] == "ok" for row in rows), [row["error"] for row in rows]
            print(f"direct, one process:  {times['direct'][-1]:7.2f} s for {len(tasks)} samples, "
                  f"{cpu['direct'][-1]:.3f} CPU s a sample (other programs kept {others:.2f} cores busy)")
            for workers in (1, 2):
                summary = _on_cluster(study, workers, tmp / f"sim{workers}-{repeat}")
                times[workers].append(summary["execution_wall_time_s"])
                loads[workers].append(summary["other_load_cores"])
                cpu[workers].append(summary["cpu_s_per_sample"])
                print(f"dask, {workers} worker{'s' if workers > 1 else ' '}:      {times[workers][-1]:7.2f} s, "
                      f"{cpu[workers][-1]:.3f} CPU s a sample "
                      f"(run_study in all, with table and figures: {summary['total_wall_time_s']:.2f} s; "
                      f"other programs kept {summary['other_load_cores']:.2f} cores busy)")
        fastest = {key: min(range(len(t)), key=t.__getitem__) for key, t in times.items()}
        load = {key: loads[key][i] for key, i in fastest.items()}
        times = {key: times[key][i] for key, i in fastest.items()}
        direct = times["direct"]
        trivial = _study("bench_trivial", args.trivial, kind="benchmarks.sweep_speedup:nothing")
        engine = {}
        for workers in (1, 2):
            summary = _on_cluster(trivial, workers, tmp / f"trivial{workers}")
            engine[workers] = summary["execution_wall_time_s"] / args.trivial
            print(f"no-work samples, {workers} worker{'s' if workers > 1 else ' '}: "
                  f"{engine[workers] * 1e3:6.2f} ms a sample ({args.trivial} samples)")
    print()
    if max(load.values()) > 0.1:
        print(f"WARNING: other programs kept up to {max(load.values()):.2f} cores busy during the fastest runs; "
              "the numbers below are not those of a quiet machine")
    print(f"1 worker against direct, wall:         {times[1] / direct:.2f}x the time (target <= 1.10x)")
    print(f"2 workers against direct, wall:        {direct / times[2]:.2f}x faster (target >= 1.8x)")
    print(f"speed-up of 2 workers over 1:          {times[1] / times[2]:.2f}x")
    least = {key: min(values) for key, values in cpu.items()}
    print(f"CPU a sample (least of {args.repeat}):           direct {least['direct']:.3f} s, "
          f"1 worker {least[1]:.3f} s ({least[1] / least['direct']:.2f}x), "
          f"2 workers {least[2]:.3f} s ({least[2] / least['direct']:.2f}x)")
    print(f"overhead a sample, 1 worker vs direct: {(times[1] - direct) / len(tasks) * 1e3:.1f} ms "
          f"on {direct / len(tasks):.2f} s samples")
    print(f"engine cost a no-work sample:          {engine[1] * 1e3:.2f} ms (1 worker), "
          f"{engine[2] * 1e3:.2f} ms (2 workers)")
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
