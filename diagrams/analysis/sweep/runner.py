"""Running a study on Dask: the cluster, resume from the journal, the
samples submitted and collected as they finish, progress lines, and the
study's outputs.

The samples run on ``dask.distributed``: a ``LocalCluster`` (worker
processes, one thread each, on 127.0.0.1 only) by default, or the scheduler
at ``scheduler`` (e.g. one started by dask-jobqueue, or ``dask scheduler``
and ``dask worker`` by hand). The output folder holds ``results.jsonl`` (the
journal; a rerun of the same study into the same folder skips the samples it
holds), ``results.csv`` (rewritten from the journal at the end, and when
stopped), ``figures/{field}.png``, ``study.yaml`` (the study as run),
``scenario.yaml`` (its base scenario resolved) and ``provenance.json``
(diagrams/results/provenance.py), and ``summary.json`` (counts and times).
"""

import contextlib
import json
import math
import os
import sys
import time
import uuid
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed

from coopmanip.diagrams.analysis.sweep.figures import write_figures
from coopmanip.diagrams.analysis.sweep.metric_check import check_metrics
from coopmanip.diagrams.analysis.sweep.sampling import base_scenario, make_tasks
from coopmanip.diagrams.analysis.sweep.study import require
from coopmanip.diagrams.analysis.sweep.table import read_journal, write_atomic, write_journal, write_table
from coopmanip.diagrams.analysis.sweep.worker import failed_row, run_sample, warm
from coopmanip.diagrams.config.errors import ScenarioError, StudyError
from coopmanip.diagrams.results.provenance import record_files
from coopmanip.diagrams.run.scenarios import apply_scenario_text

# Shortest time (s) between two progress lines.
_PROGRESS_PERIOD_S = 2.0
# Dask settings of the LocalCluster (its scheduler and workers). A sample
# is one long call holding the GIL (Python systems called from Drake's C++
# at 2 kHz); the worker's statistical profiler samples that thread's stack
# every 10 ms and the admin tick wakes the event loop every 20 ms, each
# taking the GIL from it: measured, +15 % CPU in the sample's thread and
# +25-30 % in the worker process for 1 s hold samples (benchmarks/
# sweep_speedup.py), for a profile nobody reads (no dashboard). BLAS
# threads are already 1 (distributed.nanny.pre-spawn-environ). A scheduler
# given by address keeps its own settings.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def _local_workers():
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


class Cluster:
    """A Dask client: on the scheduler at ``address``, or on a LocalCluster
    of ``workers`` processes bound to 127.0.0.1 (closed on exit)."""

    def __init__(self, address=None, workers=None):
        self._address = address
        self._workers = workers
        self._cluster = None
        self.client = None

    def __enter__(self):
        import logging

        # Deferred: distributed takes ~1 s to import, and every coop command
        # imports this package to register `coop sweep`.
        import dask
        from distributed import Client, LocalCluster

        if self._address:
            try:
                # Connect timeout: dask's distributed.comm.timeouts.connect.
                self.client = Client(self._address)
            except (OSError, TimeoutError, ValueError) as e:
                raise StudyError("--scheduler", self._address, f"cannot connect ({e})") from None
            return self
        # The nannies hand the configuration in force to their worker processes.
        with dask.config.set(LOCAL_CLUSTER_CONFIG):
            self._cluster = LocalCluster(
                n_workers=self._workers or _local_workers(), threads_per_worker=1, processes=True,
                host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
            )
        try:
            self.client = Client(self._cluster)
        except BaseException:
            self._cluster.close()
            raise
        return self

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def describe(self):
        workers = len(self.client.nthreads())
        where = f"scheduler {self._address}" if self._address else "a local cluster"
        return f"{where} with {workers} worker{'s' if workers != 1 else ''}"


def _clock(seconds):
    seconds = round(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Progress:
    """Progress lines for the whole study: done, failed, time left."""

    def __init__(self, stream, total, already_done, already_failed):
        self._stream = stream
        self._total = total
        self._done = already_done
        self._failed = already_failed
        self._start_done = already_done
        self._start = time.perf_counter()
        self._last = -math.inf

    def add(self, row):
        self._done += 1
        self._failed += row["status"] != "ok"
        now = time.perf_counter()
        if now - self._last >= _PROGRESS_PERIOD_S or self._done == self._total:
            self._last = now
            self.report()

    def report(self):
        if self._stream is None:
            return
        elapsed = time.perf_counter() - self._start
        ran = self._done - self._start_done
        left = self._total - self._done
        eta = _clock(elapsed / ran * left) if ran else "?"
        print(f"  {self._done}/{self._total} done, {self._failed} failed, "
              f"{_clock(elapsed)} elapsed, ~{eta} left", file=self._stream, flush=True)


def check_resume(rows, tasks, out_dir):
    """The journal rows that stand for this study's samples; raises
    StudyError if the folder holds another study's samples."""
    kept = {}
    for index, row in rows.items():
        if index >= len(tasks):
            continue
        identity = tasks[index].identity()
        theirs = {key: row.get(key) for key in identity}
        require(theirs == identity, "--out", str(out_dir),
                f"holds results of a different study (sample {index} differs); "
                "use another folder or remove it")
        kept[index] = row
    return kept


def _check_options(study, scheduler, workers):
    if scheduler and workers:
        raise StudyError("--workers", workers, "applies to the local cluster, not to --scheduler")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise StudyError("--workers", workers, "must be a whole number >= 1")


def _check_types(tasks, base):
    """Raises StudyError if a sample's values do not parse as the fields'
    types (a string for a number): the study's error, not the sample's. A
    value the scenario's validation refuses is left to the sample's row.
    One sample of each combination of value types is enough."""
    seen = set()
    for task in tasks:
        types = tuple(type(value).__name__ for value in task.values.values())
        if types in seen:
            continue
        seen.add(types)
        try:
            apply_scenario_text(task.scenario_text, source="parameters", defaults=base)
        except ScenarioError as e:
            raise StudyError("parameters", task.values, str(e)) from None


def run_study(study, out_dir, *, scheduler=None, workers=None, progress=sys.stderr):
    """Runs every sample of ``study`` not yet in ``out_dir``; writes the
    table, figures and summary there.

    Args:
        scheduler: address of a Dask scheduler ("tcp://host:8786"); None
            starts a LocalCluster on 127.0.0.1.
        workers: worker processes of the LocalCluster (default: one per core).
        progress: a text stream for progress lines, or None.

    Returns:
        The study summary (also written as ``summary.json``).

    Raises:
        StudyError (or ScenarioError): bad input, before anything is written.
    """
    started = time.perf_counter()
    _check_options(study, scheduler, workers)
    base = base_scenario(study)
    tasks = make_tasks(study, base)
    _check_types(tasks, base)
    check_metrics(study, tasks)
    out_dir = Path(out_dir)
    journal = out_dir / "results.jsonl"
    written = read_journal(journal)
    rows = check_resume(written, tasks, out_dir)
    todo = [task for task in tasks if task.index not in rows]
    say = (lambda text: print(text, file=progress, flush=True)) if progress is not None else (lambda text: None)
    run_wall = 0.0
    with contextlib.ExitStack() as stack:
        # Connect before writing anything: a bad --scheduler leaves no folder.
        cluster = stack.enter_context(Cluster(scheduler, workers)) if todo else None
        say(f"sweep '{study.name}': {len(tasks)} samples of '{study.kind}'"
            + (f", {len(rows)} already in {journal}" if rows else ""))
        out_dir.mkdir(parents=True, exist_ok=True)
        # Rewrite the journal without a torn last line before appending to it
        # (rows past a shrunk study's end stay, for when it grows again).
        write_journal(journal, written)
        write_atomic(out_dir / "study.yaml", lambda tmp: tmp.write_text(yaml_dump_typed(study)))
        # The base scenario resolved, and the provenance (each sample's own
        # resolved scenario is in its row).
        for name, text in record_files(base).items():
            write_atomic(out_dir / name, lambda tmp, text=text: tmp.write_text(text))
        interrupted = True
        try:
            if todo:
                failed = sum(row["status"] != "ok" for row in rows.values())
                # Every worker builds the first sample's diagram once before
                # any sample is submitted, so that no sample pays a process's
                # one-off costs (a failure there is the samples' to report).
                with contextlib.suppress(Exception):
                    cluster.client.run(warm, todo[0])
                say(f"running {len(todo)} on {cluster.describe()}")
                run_wall = run_tasks(cluster.client, todo, rows, journal,
                                     Progress(progress, len(tasks), len(rows), failed))
            interrupted = False
        finally:
            _, table = write_table(out_dir / "results.csv", study, rows)
            if interrupted:
                say(f"stopped with {len(rows)}/{len(tasks)} samples in {journal}; "
                    "run the same command again to resume")
    write_figures(out_dir, study, table)
    ok = sum(row["status"] == "ok" for row in rows.values())
    succeeded = sum(bool(row["success"]) for row in table)
    summary = {
        "study": study.name,
        "kind": study.kind,
        "samples": len(tasks),
        "ran_now": len(todo),
        "resumed": len(tasks) - len(todo),
        "ok": ok,
        "failed": len(tasks) - ok,
        "success": succeeded,
        "success_rate": succeeded / len(tasks),
        "execution_wall_time_s": run_wall,
        "total_wall_time_s": time.perf_counter() - started,
        "table": str(out_dir / "results.csv"),
    }
    write_atomic(out_dir / "summary.json", lambda tmp: tmp.write_text(json.dumps(summary, indent=2) + "\n"))
    return summary


def run_tasks(client, todo, rows, journal, progress):
    """Runs ``todo`` on Dask, appending each row to the journal (and to
    ``rows``) as it comes; returns the wall time (s) from submission to the
    last row."""
    # Deferred with Cluster's import of distributed (see there).
    from distributed import as_completed

    with open(journal, "a") as log:
        # A fresh key per run: a scheduler shared between runs must not hand
        # back a previous run's result for the same sample.
        token = uuid.uuid4().hex[:8]
        start = time.perf_counter()
        futures = {
            client.submit(run_sample, task, key=f"coop-sample-{task.index}-{token}"): task for task in todo
        }
        for future in as_completed(futures):
            task = futures[future]
            if future.status == "finished":
                row = future.result()
            else:  # the worker died (KilledWorker) or the task was cancelled: still a row
                row = failed_row(task, future.exception() if future.status == "error" else f"task {future.status}")
            future.release()
            log.write(json.dumps(row) + "\n")
            log.flush()
            rows[task.index] = row
            progress.add(row)
        return time.perf_counter() - start
