"""What each arm's cross-checks (diagrams/controllers/kawasaki/cross_checks.py)
saw in a run, from its log: the fault report's ``pose_check`` and
``bias_check`` entries.

Both read counters the systems keep in their state, so a log sampled slower
than the ticks misses nothing: the pose check's ``pose_failed_ticks`` (ticks
that disagreed so far) and ``pose_healthy``; the bias check's ``bias_alarm``
(alarm at the last tick, alarm ticks so far, the first alarm's tick).

Per arm: the thresholds, the largest disagreement (pose: distance and angle;
bias: |b^ - tare| per entry, from the tare's end), and the ticks flagged
outside every fault that the check is there to see (false alarms): any
``object_pose`` fault for the pose check (to its end plus the hold-off and
``AFTER_S``), a ``wrench`` fault of the arm's own sensor for the bias check.
Per fault: which arms flagged it, when first and after how long, and when
the pose check trusted the measurement again.
"""

import numpy as np

from coopmanip.diagrams.controllers.kawasaki.cross_checks import bias_check, pose_check

# Seconds after a fault's end its flags still count as its own.
AFTER_S = 0.5


def _window(t, fault, h, extra):
    end = fault.start + max(fault.duration, h)
    return (t >= fault.start - 1e-9) & (t <= end + extra + AFTER_S)


def _grown(count):
    return np.diff(count, prepend=count[:1]) > 0


def pose_entries(log, scenario, model, faults):
    """(per-arm summary, [per-fault {arm: ...}]) of the pose checks, or None."""
    names = [a for a in scenario.arm_names() if f"{a}.pose_check.pose_failed_ticks" in log]
    if not names:
        return None
    t, h = log["time"], scenario.controller.control_period
    hold = scenario.faults.detection.pose_hold_off
    windows = [_window(t, f, h, hold) for f in faults]
    mine = [w if f.signal == "object_pose" else np.zeros(len(t), dtype=bool) for f, w in zip(faults, windows)]
    summary, per_fault = {}, [{} for _ in faults]
    for arm in names:
        count = log[f"{arm}.pose_check.pose_failed_ticks"][:, 0]
        healthy = log[f"{arm}.pose_check.pose_healthy"][:, 0] > 0.5
        d = log[f"{arm}.pose_check.pose_disagreement"]
        check = pose_check(scenario, model, arm)
        grew = _grown(count)
        explained = np.any(mine, axis=0) if mine else np.zeros(len(t), dtype=bool)
        stray = grew & ~explained
        summary[arm] = {"max_distance_m": check.max_distance, "max_angle_rad": check.max_angle,
                        "failed_ticks": int(count[-1]), "false_alarm_ticks": int(np.sum(np.diff(count, prepend=0)[stray])),
                        "largest_distance_m": float(np.max(d[:, 0])), "largest_angle_rad": float(np.max(d[:, 1]))}
        for j, (fault, window) in enumerate(zip(faults, mine)):
            rows = np.flatnonzero(grew & window)
            if not len(rows):
                continue
            inside = np.flatnonzero(window)
            before = count[inside[0] - 1] if inside[0] > 0 else 0.0
            entry = {"first_s": float(t[rows[0]]), "delay_s": float(t[rows[0]] - fault.start),
                     "failed_ticks": int(count[inside[-1]] - before)}
            unhealthy = np.flatnonzero(~healthy & window)
            if len(unhealthy):
                entry["healthy_again_s"] = float(t[min(unhealthy[-1] + 1, len(t) - 1)])
            per_fault[j][arm] = entry
    return summary, per_fault


def bias_entries(log, scenario, model, faults):
    """(per-arm summary, [per-fault {arm: ...}]) of the bias checks, or None."""
    names = [a for a in scenario.arm_names() if f"{a}.momentum_observer.bias_alarm" in log]
    if not names:
        return None
    t, h = log["time"], scenario.controller.control_period
    summary, per_fault = {}, [{} for _ in faults]
    for arm in names:
        alarm = log[f"{arm}.momentum_observer.bias_alarm"]
        bias = log[f"{arm}.momentum_observer.wrench_bias"]
        check = bias_check(scenario, model.task_space, arm)
        tared = t >= check.tare_end_ticks * h - 1e-9
        # The check's tare: the mean b^ over its window (a log at the ticks; else its samples there).
        window = (t >= check.tare_start_ticks * h - 1e-9) & ~tared
        tare = bias[window].mean(axis=0) if window.any() else np.zeros(bias.shape[1])
        own = [f.signal == "wrench" and f.arm == arm for f in faults]
        explained = np.zeros(len(t), dtype=bool)
        for f, is_own in zip(faults, own):
            if is_own:
                explained |= _window(t, f, h, 0.0)
        grew = _grown(alarm[:, 1])
        first = int(alarm[-1, 2])
        summary[arm] = {"threshold": list(check.threshold), "alarm_ticks": int(alarm[-1, 1]),
                        "first_alarm_s": first * h if first >= 0 else None,
                        "false_alarm_ticks": int(np.sum(np.diff(alarm[:, 1], prepend=0)[grew & ~explained])),
                        "largest_deviation": np.max(np.abs(bias[tared] - tare), axis=0).tolist() if tared.any() else None}
        for j, (fault, is_own) in enumerate(zip(faults, own)):
            rows = np.flatnonzero(grew & _window(t, fault, h, 0.0)) if is_own else []
            if len(rows):
                # The first alarm tick is exact (the observer's state), the log's row may be later.
                onset = first * h if fault.start - 1e-9 <= first * h <= t[rows[0]] + 1e-9 else float(t[rows[0]])
                per_fault[j][arm] = {"first_s": onset, "delay_s": onset - fault.start}
    return summary, per_fault
