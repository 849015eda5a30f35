"""Numbers computed from a run's log (the arrays of ``log.npz``), and the
summary every run has whatever its controller."""

import math

import numpy as np

from coopmanip.diagrams.station.hardware import saturation_report
from coopmanip.diagrams.station.station import grasp_errors, position_size, task_space_of
from coopmanip.systems.common.grasp import grasp_matrix, grasp_pseudo_inverse, rotate_planar


def grasp_violation(log, scenario, arm_kinematics):
    """Per arm, the distance (m) and angle (rad) between the wrist sensor
    frame and its grasp frame on the object, at every log sample
    (``station.grasp_errors``, both task spaces)."""
    task_space = task_space_of(scenario)
    r_o = log["object.state_estimated"][:, :task_space.m]
    result = {}
    for arm in scenario.arms:
        kin = arm_kinematics[arm.name]
        q = log[f"{arm.name}.state_estimated"][:, :kin.num_joints]
        result[arm.name] = grasp_errors(task_space, kin, arm.grasp, q, r_o)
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
    """(N, k, 3) wrist wrenches F_i, in arm order."""
    return np.stack([log[f"{name}.wrench_measured"] for name in scenario.arm_names()], axis=1)


def external_and_internal_forces(log, scenario):
    """F_o = W F and the internal part (I - W^+ W) F of the measured wrenches.

    Returns (F_o (N, 3), F_int (N, 3k)).
    """
    F = measured_wrenches(log, scenario)
    theta = log["object.state_estimated"][:, 2]
    N, k, _ = F.shape
    F_o = np.empty((N, 3))
    F_int = np.empty((N, 3 * k))
    for j in range(N):
        p = [rotate_planar(theta[j], arm.grasp.position) for arm in scenario.arms]
        W = grasp_matrix(p)
        Fj = F[j].ravel()
        F_o[j] = W @ Fj
        F_int[j] = Fj - grasp_pseudo_inverse(W) @ (W @ Fj)
    return F_o, F_int


def run_summary(scenario, built, log, wall_time):
    """The summary entries of every run: timing, grasp, object motion,
    final wrist wrenches and, with torque limits, the saturation report."""
    violations = grasp_violation(log, scenario, built.model.arm_kinematics)
    task_space = task_space_of(scenario)
    r_o = log["object.state_estimated"][:, :task_space.m]
    p_o = r_o[:, :position_size(task_space)]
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
    if built.interface is not None and built.interface.torque_limits:
        summary["torque_saturation"] = saturation_report(log, built.interface)
    return summary
