"""Numbers computed from a run's log (the arrays of ``log.npz``), and the
summary every run has whatever its controller."""

import math

import numpy as np

from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.results.friction_metrics import friction_summary
from coopmanip.diagrams.station.hardware import saturation_report
from coopmanip.diagrams.station.station import grasp_errors
from coopmanip.systems.kawasaki.force_distributor import ObjectFrameDistribution


def grasp_violation(log, scenario, model):
    """Per arm, the distance (m) and angle (rad) between the wrist sensor
    frame and its grasp frame on the object, at every log sample
    (``station.grasp_errors``; ``model`` the run's StationModel)."""
    task_space = task_space_of(scenario)
    r_o = task_space.poses(log["object.state_estimated"])
    result = {}
    for arm in scenario.arms:
        kin = model.arm_kinematics[arm.name]
        q = log[f"{arm.name}.state_estimated"][:, :kin.num_joints]
        result[arm.name] = grasp_errors(task_space, kin, model.grasp_frames[arm.name], q, r_o)
    return result


def rms(x, axis=0):
    x = np.asarray(x)
    return np.sqrt(np.mean(x * x, axis=axis))


def per_cycle(time, values, period, cycles, reduce=rms):
    """``reduce`` of ``values`` (N, ...) over each complete cycle [j T, (j+1) T)
    that the log covers."""
    result = []
    for j in range(cycles):
        if (j + 1) * period > time[-1] + 1e-9:
            break
        mask = (time >= j * period) & (time < (j + 1) * period)
        result.append(float(reduce(values[mask])))
    return result


def measured_wrenches(log, scenario):
    """(N, k, m) wrist wrenches F_i, in arm order."""
    return np.stack([log[f"{name}.wrench_measured"] for name in scenario.arm_names()], axis=1)


def external_and_internal_forces(log, scenario):
    """F_o = W F (K 5) and the internal part (I - W^+ W) F (K 18) of the
    measured wrenches at every sample: (N, m) and (N, m k)."""
    task_space = task_space_of(scenario)
    distribution = ObjectFrameDistribution([arm.grasp.position for arm in scenario.arms], task_space)
    Q = task_space.wrench_rotations(task_space.poses(log["object.state_estimated"]))
    return distribution.net_and_internal(Q, measured_wrenches(log, scenario))


def run_summary(scenario, built, log, wall_time):
    """The summary entries of every run: timing, grasp, object motion,
    final wrist wrenches, with friction grasps their slip and utilization
    (``friction_grasp``, diagrams/results/friction_metrics.py) and, with
    torque limits, the saturation report."""
    violations = grasp_violation(log, scenario, built.model)
    task_space = task_space_of(scenario)
    r_o = task_space.poses(log["object.state_estimated"])
    p_o = r_o[:, : task_space.position_size]
    summary = {
        "scenario": scenario.name,
        "controller": built.controller.label(scenario),
        "arms": scenario.arm_names(),
        "duration_s": scenario.duration,
        "wall_time_s": wall_time,
        "real_time_factor": scenario.duration / wall_time if wall_time > 0 else math.inf,
        "max_grasp_violation_m": float(max(d.max() for d, _ in violations.values())),
        "max_grasp_angle_violation_rad": float(max(a.max() for _, a in violations.values())),
        "max_grasp_violation_per_arm_m": {k: float(d.max()) for k, (d, _) in violations.items()},
        "object_final_pose": r_o[-1].tolist(),
        # The largest distance of the object from where it started: a drift
        # for a hold, the path's extent (a circle's diameter) on a moving run.
        "object_max_distance_from_start_m": float(np.linalg.norm(p_o - p_o[0], axis=1).max()),
        "final_wrench_measured": {
            arm: log[f"{arm}.wrench_measured"][-1].tolist() for arm in scenario.arm_names()
        },
    }
    if built.model.pads:
        summary["friction_grasp"] = friction_summary(log, scenario, built.model)
    if built.interface is not None and built.interface.torque_limits:
        summary["torque_saturation"] = saturation_report(log, built.interface)
    return summary
