"""Runs a scenario and writes its results.

``simulate(scenario, out_dir=...)`` builds the diagram, simulates it, and
writes into ``out_dir``: ``log.npz``, ``summary.json``, ``recording.html`` (and
figures where the controller has them). Everything is written into a
temporary sibling folder first and moved into place at the end, so a failed
run never leaves a folder that looks complete.
"""

import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from coopmanip.diagrams.analysis import grasp_violation
from coopmanip.diagrams.build import MakeCooperativeDiagram
from coopmanip.diagrams.guard import (
    DivergenceError,
    DivergenceGuard,
    RunInterrupted,
    check_desired_path,
    stopped_run,
    write_incomplete_results,
)
from coopmanip.diagrams.replay import animate_wrench_arrows, draw_paths
from coopmanip.diagrams.scenario import ScenarioError
from coopmanip.diagrams.sensors import saturation_report
from coopmanip.diagrams.station import MakeStation

# Simulated time advanced between progress checks.
_PROGRESS_CHUNK_S = 0.25


def run(scenario, *, meshcat=None, record=False, progress=None):
    """Simulates ``scenario``; returns (log dict, summary dict, built diagram).

    Args:
        meshcat: a Meshcat to draw in, or None.
        record: record a meshcat replay (needs ``meshcat``).
        progress: a text stream for progress lines, or None.
    """
    built = MakeCooperativeDiagram(scenario, meshcat=meshcat)
    return run_built(scenario, built, meshcat=meshcat, record=record, progress=progress)


def make_simulator(scenario, built):
    """(Simulator, guard or None) set up for a run of ``built``: the context
    prepared for the mode, noise sources seeded, the divergence guard as the
    monitor. Not yet initialized."""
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


def run_built(scenario, built, *, meshcat=None, record=False, progress=None):
    """``run`` on a diagram already built from ``scenario``."""
    simulator, guard = make_simulator(scenario, built)
    root = simulator.get_mutable_context()
    events = sorted(built.events, key=lambda event: event[0])
    wall_start = time.perf_counter()
    last_report = wall_start
    t = 0.0
    try:
        simulator.Initialize()
        if record and built.visualizer is not None:
            built.visualizer.StartRecording(set_transforms_while_recording=False)
        while t < scenario.duration - 1e-12:
            t = min(scenario.duration, t + _PROGRESS_CHUNK_S)
            while events and events[0][0] <= t:
                event_time, change = events.pop(0)
                simulator.AdvanceTo(event_time)
                change(root)
            simulator.AdvanceTo(t)
            now = time.perf_counter()
            if progress is not None and now - last_report > 2.0:
                rtf = t / (now - wall_start)
                left = (scenario.duration - t) / rtf
                print(f"  t = {t:6.2f} / {scenario.duration:g} s   real-time factor {rtf:5.2f}   "
                      f"{left:5.1f} s left", file=progress, flush=True)
                last_report = now
        if guard is not None and guard.monitor(root) is not None:
            raise RuntimeError("divergence guard")
    except ScenarioError:
        raise
    except (Exception, KeyboardInterrupt) as e:  # noqa: BLE001 - any failure keeps the log so far
        # The divergence guard, a failure inside the simulation (a singular
        # matrix in a diverged controller, the plant refusing NaN) or Ctrl-C
        # stopped the run: raise DivergenceError / RunInterrupted carrying
        # the log so far.
        raise stopped_run(e, scenario=scenario, built=built, simulator=simulator, guard=guard,
                          wall_time=time.perf_counter() - wall_start) from None
    wall = time.perf_counter() - wall_start
    log = collect_log(built, simulator.get_context())
    summary = summarize(scenario, built, log, wall)
    summary["complete"] = True
    if scenario.controller.type == "kawasaki":
        from coopmanip.diagrams.kawasaki_report import kawasaki_metrics

        summary.update(kawasaki_metrics(log, scenario, built))
    elif scenario.controller.type == "choi":
        from coopmanip.diagrams.choi import choi_summary

        choi_summary(scenario, built, log, summary)
    if record and built.visualizer is not None:
        built.visualizer.StopRecording()
        desired = log.get("object.position_desired")
        draw_paths(meshcat, log, None if desired is None else desired[:, :2])
        animate_wrench_arrows(meshcat, built.visualizer.get_mutable_recording(), log, scenario,
                              scenario.visualization.publish_period)
        built.visualizer.PublishRecording()
    return log, summary, built


def collect_log(built, root_context):
    """{"time": t, name: samples x size} from every logger."""
    log = {}
    for name, logger in built.loggers.items():
        data = logger.FindLog(root_context)
        if "time" not in log:
            log["time"] = data.sample_times().copy()
        log[name] = data.data().T.copy()
    return log


def summarize(scenario, built, log, wall_time):
    violations = grasp_violation(log, scenario, built.model.arm_kinematics)
    r_o = log["object.state_estimated"][:, :3]
    controller = scenario.controller.type
    if controller == "kawasaki":
        controller = f"kawasaki/{scenario.controller.kawasaki.variant}"
    summary = {
        "scenario": scenario.name,
        "controller": controller,
        "arms": scenario.arm_names(),
        "duration_s": scenario.duration,
        "wall_time_s": wall_time,
        "real_time_factor": scenario.duration / wall_time if wall_time > 0 else math.inf,
        "max_grasp_violation_m": float(max(d.max() for d, _ in violations.values())),
        "max_grasp_angle_violation_rad": float(max(a.max() for _, a in violations.values())),
        "max_grasp_violation_per_arm_m": {k: float(d.max()) for k, (d, _) in violations.items()},
        "object_final_pose": r_o[-1].tolist(),
        "object_max_drift_m": float(np.linalg.norm(r_o[:, :2] - r_o[0, :2], axis=1).max()),
        "final_wrench_measured": {
            arm: log[f"{arm}.wrench_measured"][-1].tolist() for arm in scenario.arm_names()
        },
    }
    interface = getattr(built, "interface", None)
    if interface is not None and interface.torque_limits:
        summary["torque_saturation"] = saturation_report(log, interface)
    return summary


def write_results(out_dir, log, summary, *, html=None, figures=None, files=None,
                  summary_name="summary.json"):
    """Writes the results into ``out_dir`` atomically: everything goes into a
    temporary sibling folder, renamed into place only once complete (the
    summary last of all). An existing ``out_dir`` is replaced then.

    Args:
        log: arrays for ``log.npz`` (nothing written if empty).
        summary: the JSON summary.
        html: the meshcat replay, or None.
        figures: {file name: writer(path)}.
        files: {file name: text}.
    """
    out_dir = Path(out_dir).resolve()
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    try:
        tmp.chmod(0o755)
        if log:
            np.savez(tmp / "log.npz", **log)
        if html is not None:
            (tmp / "recording.html").write_text(html)
        for name, text in (files or {}).items():
            (tmp / name).write_text(text)
        for name, writer in (figures or {}).items():
            writer(tmp / name)
        (tmp / summary_name).write_text(json.dumps(summary, indent=2) + "\n")
        if out_dir.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old-", dir=out_dir.parent))
            out_dir.rename(old / out_dir.name)
            tmp.rename(out_dir)
            shutil.rmtree(old)
        else:
            tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir


def preflight(scenario):
    """Raises ScenarioError if the scenario cannot be built (an arm that
    cannot take its grasp, a model that does not parse) or its desired path
    takes an arm out of reach or near a singularity (diagrams/guard.py),
    before anything starts or is written."""
    _, model = MakeStation(scenario)
    check_desired_path(scenario, model)


def simulate(scenario, *, out_dir=None, meshcat=None, progress=sys.stderr):
    """Runs ``scenario``; with ``out_dir``, writes its results there.

    A replay is recorded when ``scenario.visualization.record`` is set; a
    loopback-only Meshcat is made for it when none is given.

    Returns:
        The summary dict (also written as ``summary.json``).
    """
    record = scenario.visualization.record and out_dir is not None
    preflight(scenario)
    if record and meshcat is None:
        from coopmanip.diagrams.viewer import StartMeshcat

        meshcat = StartMeshcat()
    try:
        log, summary, built = run(scenario, meshcat=meshcat, record=record, progress=progress)
    except (DivergenceError, RunInterrupted) as stopped:
        # The log so far, marked incomplete ("complete": false, INCOMPLETE).
        if out_dir is not None:
            write_incomplete_results(out_dir, stopped)
        raise
    if out_dir is not None:
        html = meshcat.StaticHtml() if record else None
        write_results(out_dir, log, summary, html=html, figures=figures_for(scenario, log))
    return summary


def figures_for(scenario, log):
    """{file name: writer(path)} of the figures a run's controller has."""
    if scenario.controller.type == "kawasaki":
        from coopmanip.diagrams.kawasaki_report import write_kawasaki_figure

        return {"kawasaki.png": lambda path: write_kawasaki_figure(path, log, scenario)}
    if scenario.controller.type == "choi":
        from coopmanip.diagrams.choi import choi_figure

        return {"choi.png": choi_figure(scenario, log)}
    return {}
