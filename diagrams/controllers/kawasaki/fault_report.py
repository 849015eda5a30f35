"""What each injected fault did to a run, from its log: the summary's
``faults`` entry.

Per fault (``faults.inject``): its window, which arms' wrist monitors
(systems/hardware/sensor_monitor.py) saw a check fail while it acted, after how long
(from a spike fault's first spike), which checks, and for how long (and
until when) they ran on the fallback (a wrench fault is ``detected`` when its own arm flags it, any
other fault when any arm does), and what the object
and the grasp did from the fault's start to ``AFTER_S`` past its end: the
largest object position and orientation error against the desired path
(planar: the (x, z) distance and |theta^d - theta|; spatial: the 3-D
distance and the angle of R^d R_o^T, as ``kawasaki_report.tracking_errors``),
the largest internal force |(I - W^+ W) F| (K 18) of the true wrist wrenches
(3k or 6k entries, ``kawasaki_report.object_forces``) and the
largest grasp violation, with the same numbers over the ``AFTER_S / 2``
before the fault (``_before``) and the last ``AFTER_S / 2`` of that span
(``_after``: has it recovered?). Per arm, the monitor's false alarms: ticks
flagged outside every wrench fault's window (and its hold-off). With the
arms' cross-checks (pose, wrist bias) also what they flagged, per fault
(``pose_check_flagged_by``, ``bias_check_flagged_by``: a fault they flag is
``detected``) and per arm (cross_check_report.py).
"""

import numpy as np

from coopmanip.diagrams.controllers.kawasaki.cross_check_report import bias_entries, pose_entries
from coopmanip.diagrams.controllers.kawasaki.report import tracking_errors
from coopmanip.diagrams.results.log_metrics import external_and_internal_forces, grasp_violation
from coopmanip.diagrams.station.desired_motion import make_reference
from coopmanip.diagrams.station.faults import make_fault, port_of
from coopmanip.diagrams.station.hardware import MEASURED_PREFIX
from coopmanip.systems.hardware.sensor_monitor import CHECK_NAMES

# Seconds after a fault's end still counted as its effect (a hold-off, the
# loops settling), and before its start as the comparison.
AFTER_S = 0.5


def _desired_pose(log, scenario):
    reference = make_reference(scenario)
    return np.array([reference(float(t))[0] for t in log["time"]])


def _intervals(t, flag):
    """[(start, end)] of the stretches where ``flag`` is true."""
    flag = np.asarray(flag, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flag.astype(int), [0]])))
    return [(float(t[a]), float(t[min(b, len(t) - 1)])) for a, b in zip(edges[::2], edges[1::2])]


def _max(values, mask):
    return float(np.max(values[mask])) if np.any(mask) else None


def _new_failures(count, watch):
    """(first sample, check names) of the checks whose failure count grows
    inside ``watch``, or None."""
    grew = np.diff(count, axis=0, prepend=count[:1]) > 0
    grew &= watch[:, None]
    rows = np.flatnonzero(grew.any(axis=1))
    if not len(rows):
        return None
    return int(rows[0]), [CHECK_NAMES[bit] for bit, hit in zip(CHECK_NAMES, grew.any(axis=0)) if hit]


def fault_report(log, scenario, built=None):
    """{"faults": [...], "false_alarms": {arm: ...}, "detection": {...}}
    for ``log`` (the run's signals, ``time`` first)."""
    t = log["time"]
    h = scenario.controller.control_period
    r_d = _desired_pose(log, scenario)
    position_error, angle_error = tracking_errors(log, scenario, r_d)
    _, F_int = external_and_internal_forces(log, scenario)
    internal = np.linalg.norm(F_int, axis=1)
    violation = None
    if built is not None:
        violation = np.max([d for d, _ in grasp_violation(log, scenario, built.model).values()], axis=0)
    hold_off = scenario.faults.detection.hold_off
    healthy = {arm: log.get(f"{arm}.controller.sensor_healthy") for arm in scenario.arm_names()}
    # Ticks each check has failed, cumulative: a one-tick spike shows in a
    # log sampled slower than the ticks.
    counts = {arm: log.get(f"{arm}.controller.sensor_check_counts") for arm in scenario.arm_names()}
    explained = {arm: np.zeros(len(t), dtype=bool) for arm in scenario.arm_names()}
    faults = []
    for i, f in enumerate(scenario.faults.inject):
        start = f.start
        end = f.start + (h if f.kind == "glitch" else max(f.duration, h))
        entry = {"index": i, "signal": f.signal, "kind": f.kind, "arm": f.arm or None,
                 "start_s": start, "end_s": end}
        onset = start
        if f.kind == "spike":
            # The first spike, not the window's start, is when there is
            # something to see.
            size = log[f"{MEASURED_PREFIX}{port_of(f)}"].shape[1]
            ticks = make_fault(f, i, size=size, num_joints=0, period=h, random_seed=scenario.sensors.random_seed).ticks
            entry["spike_times_s"] = [k * h for k in ticks]
            onset = ticks[0] * h
        window = (t >= start - 1e-9) & (t <= end + AFTER_S)
        before = (t >= start - AFTER_S / 2) & (t < start)
        after = (t > end + AFTER_S / 2) & (t <= end + AFTER_S)
        for name, values in (("position_error_m", position_error), ("angle_error_rad", angle_error),
                             ("internal_force_N", internal), ("grasp_violation_m", violation)):
            if values is None:
                continue
            entry[f"max_{name}"] = _max(values, window)
            entry[f"max_{name}_before"] = _max(values, before)
            entry[f"max_{name}_after"] = _max(values, after)
        watch = (t >= start - 1e-9) & (t <= end + hold_off + AFTER_S)
        flagged = {}
        for arm, flag in healthy.items():
            if flag is None:
                continue
            explained[arm] |= watch
            new_checks = _new_failures(counts[arm], watch)
            if new_checks is None:
                continue
            first, names = new_checks
            fallback = (flag[:, 0] < 0.5) & watch
            flagged[arm] = {"delay_s": float(t[first] - onset), "checks": names,
                            "fallback_s": float(fallback.sum() * (t[1] - t[0] if len(t) > 1 else h))}
            if fallback.any():
                last = np.flatnonzero(fallback)[-1]
                flagged[arm]["healthy_again_s"] = float(t[min(last + 1, len(t) - 1)])
        entry["flagged_by"] = flagged
        if f.signal == "wrench":
            # The faulty sensor's own arm must see it.
            entry["detected"] = f.arm in flagged
            if f.arm in flagged:
                entry["detection_delay_s"] = flagged[f.arm]["delay_s"]
        else:
            entry["detected"] = bool(flagged)
        faults.append(entry)
    false_alarms = {}
    for arm, count in counts.items():
        if count is None:
            continue
        stray = np.diff(count, axis=0, prepend=count[:1]).sum(axis=1) > 0
        stray &= ~explained[arm]
        failed = np.diff(count, axis=0, prepend=count[:1])[stray].sum(axis=0) > 0
        false_alarms[arm] = {"count": len(_intervals(t, stray)), "intervals_s": _intervals(t, stray)[:10],
                             "checks": [CHECK_NAMES[bit] for bit, hit in zip(CHECK_NAMES, failed) if hit]}
    d = scenario.faults.detection
    report = {"faults": faults, "false_alarms": false_alarms,
              "detection": {"enabled": d.enabled, "fallback": d.fallback,
                            "monitored_arms": [arm for arm, flag in healthy.items() if flag is not None]}}
    # Each arm's cross-checks (pose, wrist bias), where the scenario has them:
    # who flagged which fault when (diagrams/controllers/kawasaki/cross_check_report.py).
    for key, entries in (("pose_check", pose_entries), ("bias_check", bias_entries)):
        found = entries(log, scenario, built.model, scenario.faults.inject) if built is not None else None
        if found is None:
            continue
        report[key] = found[0]
        for entry, flagged in zip(faults, found[1]):
            entry[f"{key}_flagged_by"] = flagged
            if flagged and (entry["signal"] != "wrench" or entry["arm"] in flagged):
                entry["detected"] = True
    return report
