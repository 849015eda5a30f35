"""Runs a scenario and writes its results.

``simulate(scenario, out_dir=...)`` builds the diagram once (the station, the
path check, the controller), simulates it, and writes into ``out_dir``:
``log.npz``, ``summary.json``, ``recording.html`` (and the controller's
figures), the resolved ``scenario.yaml`` and ``provenance.json``,
atomically (``diagrams/results/writer.py``). The log streams to disk
during the run (``diagrams/results/log_store.py``: anonymous files beside
``out_dir``, or in the temporary folder without one), so memory does not
grow with the duration.

A run that stops early raises a ``RunStopped`` carrying its log so far
(``diagrams/config/errors.py``): ``DivergenceError`` for the divergence guard or a
failure of the simulation itself (the plant refusing a NaN, a solver that
cannot factor a diverged state), ``RunCrashed`` for a programming error in a
system (a Python ``TypeError``, ``IndexError``, ...: a bug, not physics),
``RunInterrupted`` for Ctrl-C. ``simulate`` writes such a run's log marked
incomplete.
"""

import sys
import time
import traceback
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from coopmanip.diagrams.config.errors import (
    DivergenceError,
    KinematicsError,
    RunCrashed,
    RunInterrupted,
    RunStopped,
    ScenarioError,
)
from coopmanip.diagrams.results.friction_metrics import friction_figures
from coopmanip.diagrams.results.log_metrics import run_summary
from coopmanip.diagrams.results.log_store import LogSpool
from coopmanip.diagrams.results.replay import decorate_replay, frame_start
from coopmanip.diagrams.results.writer import (
    collect_log,
    finite_or_null,
    write_incomplete_results,
    write_results,
)
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.guard import DivergenceGuard
from coopmanip.diagrams.station.viewer import StartMeshcat

# Simulated time advanced between progress checks (and log drains).
CHUNK_S = 0.25
# Exceptions from Python code inside a run that are programming errors, not a
# diverging physical loop (the simulator's own failures are RuntimeErrors;
# numpy's on a diverged state are LinAlgError, FloatingPointError).
_PROGRAMMING_ERRORS = (TypeError, AttributeError, IndexError, KeyError, NameError, AssertionError,
                       ImportError, NotImplementedError, ZeroDivisionError, RecursionError, ValueError)
# ValueErrors that are physics (a singular solve, an unreachable pose of a
# diverging loop), not bugs.
_PHYSICAL_VALUE_ERRORS = (np.linalg.LinAlgError, KinematicsError)


def run(scenario, *, meshcat=None, record=False, progress=None, spool_dir=None):
    """Builds and simulates ``scenario``; returns (log, summary, built).

    Args:
        meshcat: a Meshcat to draw in, or None.
        record: record a meshcat replay (needs ``meshcat``).
        progress: a text stream for progress lines, or None.
        spool_dir: where the log streams to during the run (``run_built``).
    """
    built = MakeCooperativeDiagram(scenario, meshcat=meshcat)
    return run_built(scenario, built, meshcat=meshcat, record=record, progress=progress, spool_dir=spool_dir)


def make_simulator(scenario, built):
    """(Simulator, guard or None) set up for a run of ``built``: the context
    prepared for the controller's start, noise sources seeded, the divergence
    guard as the monitor. Not yet initialized."""
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    if built.prepare_context is not None:
        built.prepare_context(root)
    if built.interface is not None:
        built.interface.seed_noise(root)
    guard = DivergenceGuard(scenario, built) if scenario.guard.enabled else None
    if guard is not None:
        simulator.set_monitor(guard.monitor)
    return simulator, guard


def run_built(scenario, built, *, meshcat=None, record=False, progress=None, spool_dir=None):
    """``run`` on a diagram already built from ``scenario``.

    The loggers stream to disk as the run goes (``LogSpool``,
    diagrams/results/log_store.py: drained after every chunk), so memory stays flat
    however long the run; the log returned is bit for bit what the loggers
    would have held.

    Args:
        spool_dir: the folder (on disk, not a tmpfs) to stream the log into,
            as anonymous files that never show there and vanish with the
            process whatever stops it; the log returned is then
            memory-mapped from them (``simulate`` writes ``log.npz`` from the
            maps). None: the temporary folder, and the log is copied into
            memory (callers that keep many logs: compare, sweep, tests). The
            spool is closed before this returns or raises; the maps stay
            valid.
    """
    simulator, guard = make_simulator(scenario, built)
    with LogSpool(built.loggers, folder=spool_dir) as spool:
        return _run(scenario, built, simulator, guard, spool, meshcat=meshcat, record=record, progress=progress,
                    in_memory=spool_dir is None)


def advance(scenario, built, simulator, spool, *, progress=None, wall_start=None):
    """Advances ``simulator`` (initialized) of ``built`` to
    ``scenario.duration`` as every run does: in ``CHUNK_S``
    chunks, the run's events applied at their times, ``spool`` drained
    after every chunk, a progress line on ``progress`` every 2 s of wall
    time (the real-time factor counted from ``wall_start``, default now).
    ``coop bench`` times this loop."""
    root = simulator.get_mutable_context()
    events = sorted(built.events, key=lambda event: event[0])
    wall_start = time.perf_counter() if wall_start is None else wall_start
    last_report = wall_start
    t = 0.0
    while t < scenario.duration - 1e-12:
        t = min(scenario.duration, t + CHUNK_S)
        while events and events[0][0] <= t:
            event_time, change = events.pop(0)
            simulator.AdvanceTo(event_time)
            change(root)
        simulator.AdvanceTo(t)
        spool.drain(root)
        now = time.perf_counter()
        if progress is not None and now - last_report > 2.0:
            rtf = t / (now - wall_start)
            left = (scenario.duration - t) / rtf
            print(f"  t = {t:6.2f} / {scenario.duration:g} s   real-time factor {rtf:5.2f}   "
                  f"{left:5.1f} s left", file=progress, flush=True)
            last_report = now


def _run(scenario, built, simulator, guard, spool, *, meshcat, record, progress, in_memory):
    root = simulator.get_mutable_context()
    wall_start = time.perf_counter()
    try:
        simulator.Initialize()
        if record and built.visualizer is not None:
            built.visualizer.StartRecording(set_transforms_while_recording=False)
        advance(scenario, built, simulator, spool, progress=progress, wall_start=wall_start)
        if guard is not None and guard.monitor(root) is not None:
            raise RuntimeError("divergence guard")
    except ScenarioError:
        raise
    except (Exception, KeyboardInterrupt) as e:  # any failure keeps the log so far
        raise stopped_run(e, scenario=scenario, built=built, simulator=simulator, guard=guard,
                          wall_time=time.perf_counter() - wall_start, spool=spool, in_memory=in_memory) from e
    wall = time.perf_counter() - wall_start
    log = collect_log(built, simulator.get_context(), spool=spool, in_memory=in_memory)
    summary = run_summary(scenario, built, log, wall)
    summary["complete"] = True
    summary.update(built.controller.metrics(scenario, built, log))
    if record and built.visualizer is not None:
        built.visualizer.StopRecording()
        decorate_replay(meshcat, built.visualizer.get_mutable_recording(), log, scenario, built.model,
                        frame_period=scenario.visualization.publish_period)
        built.visualizer.PublishRecording()
    return log, summary, built


def _programming_error(error):
    """The programming error behind ``error``, or None: Drake re-raises a
    Python system's exception as it was, so its type tells."""
    if isinstance(error, _PHYSICAL_VALUE_ERRORS):
        return None
    return error if isinstance(error, _PROGRAMMING_ERRORS) else None


def stopped_run(error, *, scenario, built, simulator, guard, wall_time, spool=None, in_memory=False):
    """The RunStopped to raise for ``error`` (the guard's stop, any failure
    inside the simulation, a programming error, or a KeyboardInterrupt),
    with the log so far (from ``spool`` when the run streamed it) and a
    partial summary."""
    root = simulator.get_context()
    t = root.get_time()
    bug = _programming_error(error)
    if isinstance(error, KeyboardInterrupt):
        kind, signal, reason = RunInterrupted, None, "interrupted (SIGINT)"
    elif bug is not None:
        kind, signal = RunCrashed, "program"
        reason = f"a programming error: {type(bug).__name__}: {bug}"
    else:
        kind = DivergenceError
        found = guard.tripped if guard is not None else None
        if found is not None:
            t, signal, reason = found
        else:
            try:
                found = guard.check(root) if guard is not None else None
            except Exception:  # noqa: BLE001 - the failure that stopped the run may recur here
                found = None
            first_line = (str(error).strip().splitlines() or [""])[0]
            if not isinstance(error, RuntimeError):
                first_line = f"{type(error).__name__}: {first_line}"
            if found is not None:
                signal, reason = found[0], f"{found[1]} ({first_line})"
            else:
                signal, reason = "simulator", first_line
    try:
        log = collect_log(built, root, spool=spool, in_memory=in_memory)
    except Exception:  # noqa: BLE001 - the run is already lost; keep what can be kept
        log = {}
    if signal is None:
        message = f"run stopped at t = {t:.4f} s: {reason}"
    elif signal == "simulator":
        message = f"run stopped at t = {t:.4f} s: the simulator failed: {reason}"
    elif signal == "program":
        message = f"run stopped at t = {t:.4f} s by {reason}"
    else:
        message = f"run stopped at t = {t:.4f} s: {signal} {reason}"
    summary = partial_summary(scenario, built, log, wall_time, time=t, signal=signal, reason=reason)
    if bug is not None:
        summary["traceback"] = "".join(traceback.format_exception(bug))
    return kind(message, time=t, signal=signal, log=log, summary=summary, built=built)


def partial_summary(scenario, built, log, wall_time, *, time, signal, reason):
    """The summary of a stopped run: what could be computed from its log,
    ``"complete": false`` and the reason; NaN and infinities as null."""
    summary = {"scenario": scenario.name, "duration_s": scenario.duration}
    if log.get("time") is not None and len(log["time"]) > 1:
        for compute in (lambda: run_summary(scenario, built, log, wall_time),
                        lambda: built.controller.metrics(scenario, built, log)):
            try:
                summary.update(compute())
            except Exception as e:  # noqa: BLE001 - a diverged log may defeat any metric
                summary.setdefault("metrics_errors", []).append(f"{type(e).__name__}: {e}")
    if wall_time > 0 and "real_time_factor" in summary:
        summary["real_time_factor"] = float(time) / wall_time
    summary.update(
        complete=False,
        stopped_at_s=float(time),
        stop_signal=signal,
        stop_reason=reason,
        logged_until_s=float(log["time"][-1]) if log.get("time") is not None and len(log["time"]) else None,
    )
    return finite_or_null(summary)


def simulate(scenario, *, out_dir=None, meshcat=None, progress=sys.stderr, on_built=None, figures=True):
    """Runs ``scenario``; with ``out_dir``, writes its results there.

    A replay is recorded when ``scenario.visualization.record`` is set; a
    loopback-only Meshcat is made for it when none is given.

    Args:
        on_built: called with the CooperativeDiagram once it is built and its
            path checked, before the run (the command line announces the run
            there, so that bad input prints nothing but its error).
        figures: write the controller's figures (``kawasaki.png``, ...) with
            the results. Drawing them costs about 2 s, as much as a simulated
            second of the planar experiment: batches that read the log and
            the summary alone leave them out.

    Returns:
        The summary dict (also written as ``summary.json``).

    Raises:
        ScenarioError: before anything is simulated or written.
        RunStopped: after writing the log so far, marked incomplete.
    """
    record = scenario.visualization.record and out_dir is not None
    if record and meshcat is None:
        meshcat = StartMeshcat()
    built = MakeCooperativeDiagram(scenario, meshcat=meshcat)
    if meshcat is not None:
        # A live view opens on the cell; the replay is framed again at the end.
        frame_start(meshcat, scenario, built.model)
    if on_built is not None:
        on_built(built)
    # The log streams beside the results (the folder write_results renames
    # into place is there too), not to the temporary folder: /tmp may be a
    # tmpfs, that is memory.
    spool_dir = None
    if out_dir is not None:
        spool_dir = Path(out_dir).resolve().parent
        spool_dir.mkdir(parents=True, exist_ok=True)
    try:
        log, summary, built = run_built(scenario, built, meshcat=meshcat, record=record, progress=progress,
                                        spool_dir=spool_dir)
    except RunStopped as stopped:
        if out_dir is not None:
            write_incomplete_results(out_dir, stopped, scenario=scenario)
        raise
    if out_dir is not None:
        html = meshcat.StaticHtml() if record else None
        drawn = ({**built.controller.figures(scenario, built, log), **friction_figures(scenario, built.model, log)}
                 if figures else {})
        write_results(out_dir, log, summary, scenario=scenario, html=html, figures=drawn)
    return summary
