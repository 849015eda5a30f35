"""What a run of Choi's controller reports: its numbers and its figure.

``choi_metrics``: tracking of the desired configuration of C 8 per phase (the
closed chain: object and grasp errors; the open chain: joint errors and how
far the block moved in its fixture), and for "switch" the goal reached. On
the open chain the generic grasp numbers of the run summary measure nothing
(the welds are off), so they give way to the closed-chain part.
``choi_figure``: object pose against desired, joint errors, the grasp time.
"""

import numpy as np

from coopmanip.diagrams.controllers.choi.schedule import REFERENCE_NAME
from coopmanip.diagrams.results.log_metrics import grasp_violation
from coopmanip.diagrams.station.station import OBJECT_NAME
from coopmanip.systems.common.rotations import rotation_vector, rpy_matrix
from coopmanip.systems.common.task_space import PLANAR

# Entries of the generic run summary (diagrams.analysis.run_summary) that
# measure the welds, off on an open chain.
GRASP_KEYS = ("max_grasp_violation_m", "max_grasp_angle_violation_rad", "max_grasp_violation_per_arm_m")


def _spatial_errors(r_o, desired):
    """(position error (m), angle error (rad)) per sample of spatial poses
    (p, rpy) against the desired ones: |p - p_d| and the angle of R R_d^T."""
    R, R_d = rpy_matrix(r_o[:, 3:6]), rpy_matrix(desired[:, 3:6])
    angle = np.array([np.linalg.norm(rotation_vector(a @ b.T)) for a, b in zip(R, R_d)])
    return np.linalg.norm(r_o[:, :3] - desired[:, :3], axis=1), angle


def choi_metrics(scenario, built, log):
    """Numbers of a Choi run (a dict for the run summary, applied after the
    generic entries): tracking and, per phase, grasp and object errors
    (spatial: the position error's norm and the angle of R R_d^T)."""
    c = scenario.controller.choi
    t = log["time"]
    desired = log[f"{REFERENCE_NAME}.desired_state"]
    schedule = built.controllers[REFERENCE_NAME].schedule
    if schedule.layout.task_space is not PLANAR:
        return _spatial_metrics(scenario, built, log, schedule)
    r_o = log[f"{OBJECT_NAME}.state_estimated"][:, :3]
    q = np.hstack([log[f"{arm}.state_estimated"][:, :3] for arm in scenario.arm_names()])
    out = {}
    closed = np.array([schedule.closed_at(ti) for ti in t])
    joint_error = np.abs(np.angle(np.exp(1j * (q - desired[:, :6])))).max(axis=1)
    object_error = np.linalg.norm(r_o[:, :2] - desired[:, 6:8], axis=1)
    if closed.any():
        out["closed_chain_max_object_error_m"] = float(object_error[closed].max())
        out["closed_chain_final_object_error_m"] = float(object_error[-1])
        out["closed_chain_final_object_angle_error_rad"] = float(abs(r_o[-1, 2] - desired[-1, 8]))
        violations = grasp_violation(log, scenario, built.model)
        out["closed_chain_max_grasp_violation_m"] = float(
            max(d[closed].max() for d, _ in violations.values())
        )
    if (~closed).any():
        out["open_chain_final_joint_error_rad"] = float(joint_error[~closed][-1])
        out["open_chain_object_drift_m"] = float(
            np.linalg.norm(r_o[~closed][:, :2] - r_o[0, :2], axis=1).max()
        )
    if c.mode == "switch":
        out["grasp_time_s"] = c.schedule.grasp_time
        out["goal_pose"] = list(c.schedule.goal_pose)
        out["final_object_pose"] = r_o[-1].tolist()
        out["final_goal_error_m"] = float(np.linalg.norm(r_o[-1, :2] - np.asarray(c.schedule.goal_pose[:2])))
        out["final_goal_angle_error_rad"] = float(abs(r_o[-1, 2] - c.schedule.goal_pose[2]))
    if c.mode != "closed":
        out.update(dict.fromkeys(GRASP_KEYS))
        out["max_grasp_violation_m"] = out.get("closed_chain_max_grasp_violation_m")
    return out


def _spatial_metrics(scenario, built, log, schedule):
    """``choi_metrics`` of a spatial run: the same entries, the object errors
    as position norms and rotation angles (and the closed chain's largest
    angle error besides)."""
    c = scenario.controller.choi
    n, m = schedule.layout.n, schedule.layout.m
    t = log["time"]
    desired = log[f"{REFERENCE_NAME}.desired_state"]
    r_o = log[f"{OBJECT_NAME}.state_estimated"][:, :m]
    q = np.hstack([log[f"{arm}.state_estimated"][:, :n] for arm in scenario.arm_names()])
    closed = np.array([schedule.closed_at(ti) for ti in t])
    joint_error = np.abs(np.angle(np.exp(1j * (q - desired[:, : 2 * n])))).max(axis=1)
    position_error, angle_error = _spatial_errors(r_o, desired[:, 2 * n : 2 * n + m])
    out = {}
    if closed.any():
        out["closed_chain_max_object_error_m"] = float(position_error[closed].max())
        out["closed_chain_max_object_angle_error_rad"] = float(angle_error[closed].max())
        out["closed_chain_final_object_error_m"] = float(position_error[-1])
        out["closed_chain_final_object_angle_error_rad"] = float(angle_error[-1])
        violations = grasp_violation(log, scenario, built.model)
        out["closed_chain_max_grasp_violation_m"] = float(max(d[closed].max() for d, _ in violations.values()))
    if (~closed).any():
        out["open_chain_final_joint_error_rad"] = float(joint_error[~closed][-1])
        out["open_chain_object_drift_m"] = float(np.linalg.norm(r_o[~closed][:, :3] - r_o[0, :3], axis=1).max())
    if c.mode == "switch":
        goal = np.asarray(c.schedule.goal_pose, dtype=float)[None]
        goal_position, goal_angle = _spatial_errors(r_o[-1:], goal)
        out["grasp_time_s"] = c.schedule.grasp_time
        out["goal_pose"] = list(c.schedule.goal_pose)
        out["final_object_pose"] = r_o[-1].tolist()
        out["final_goal_error_m"] = float(goal_position[0])
        out["final_goal_angle_error_rad"] = float(goal_angle[0])
    if c.mode != "closed":
        out.update(dict.fromkeys(GRASP_KEYS))
        out["max_grasp_violation_m"] = out.get("closed_chain_max_grasp_violation_m")
    return out


def choi_figure(scenario, log):
    """A writer of the run's figure: object pose vs desired, joint errors, mode."""

    def write(path):
        # matplotlib is imported only when a figure is drawn (a heavy import
        # that runs and sweeps without figures do not need).
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        if scenario.task_space != "planar":
            _spatial_figure(plt, scenario, log, path)
            return
        t = log["time"]
        desired = log[f"{REFERENCE_NAME}.desired_state"]
        r_o = log[f"{OBJECT_NAME}.state_estimated"][:, :3]
        q = np.hstack([log[f"{arm}.state_estimated"][:, :3] for arm in scenario.arm_names()])
        fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        for k, label in enumerate(("x", "z")):
            axes[0].plot(t, 1e3 * (r_o[:, k] - desired[:, 6 + k]), label=f"{label} - {label}_d")
        axes[0].set_ylabel("object position error (mm)")
        ax = axes[0].twinx()
        ax.plot(t, r_o[:, 2] - desired[:, 8], color="C2", label="theta - theta_d")
        ax.set_ylabel("object angle error (rad)")
        axes[0].legend(loc="upper left", fontsize=8)
        ax.legend(loc="upper right", fontsize=8)
        for k, label in enumerate(("x", "z", "theta")):
            axes[1].plot(t, r_o[:, k] - r_o[0, k], label=f"{label} - {label}(0)")
            axes[1].plot(t, desired[:, 6 + k] - r_o[0, k], "--", color=f"C{k}", lw=0.8)
        axes[1].set_ylabel("object motion (m, rad)")
        axes[1].legend(fontsize=8, title="solid: actual, dashed: desired", title_fontsize=7)
        _joint_errors_and_save(plt, fig, axes, scenario, t, q, desired, path, n=3, legend=(3, 7))

    return write


def _spatial_figure(plt, scenario, log, path, n=6, m=6):
    """``choi_figure`` of a spatial run: position errors and the angle of
    R R_d^T, the object's motion against desired, the joint errors."""
    t = log["time"]
    desired = log[f"{REFERENCE_NAME}.desired_state"]
    r_o = log[f"{OBJECT_NAME}.state_estimated"][:, :m]
    r_d = desired[:, 2 * n : 2 * n + m]
    q = np.hstack([log[f"{arm}.state_estimated"][:, :n] for arm in scenario.arm_names()])
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for k, label in enumerate("xyz"):
        axes[0].plot(t, 1e3 * (r_o[:, k] - r_d[:, k]), label=f"{label} - {label}_d")
    axes[0].set_ylabel("object position error (mm)")
    ax = axes[0].twinx()
    ax.plot(t, _spatial_errors(r_o, r_d)[1], color="C3", label="angle of R R_d^T")
    ax.set_ylabel("object angle error (rad)")
    axes[0].legend(loc="upper left", fontsize=8)
    ax.legend(loc="upper right", fontsize=8)
    for k, label in enumerate(("x", "y", "z", "roll", "pitch", "yaw")):
        axes[1].plot(t, r_o[:, k] - r_o[0, k], color=f"C{k}", label=f"{label} - {label}(0)")
        axes[1].plot(t, r_d[:, k] - r_o[0, k], "--", color=f"C{k}", lw=0.8)
    axes[1].set_ylabel("object motion (m, rad)")
    axes[1].legend(ncol=2, fontsize=7, title="solid: actual, dashed: desired", title_fontsize=7)
    _joint_errors_and_save(plt, fig, axes, scenario, t, q, desired, path, n=n, legend=(4, 6))


def _joint_errors_and_save(plt, fig, axes, scenario, t, q, desired, path, *, n, legend):
    """The last panel of both Choi figures (every joint's error, wrapped),
    the grasp time of a mode switch, the title; writes and closes ``fig``.

    Args:
        n: joints per arm; ``desired`` starts with the 2 n desired joints.
        legend: (columns, font size) of the joint legend.
    """
    err = np.angle(np.exp(1j * (q - desired[:, : 2 * n])))
    for j in range(2 * n):
        axes[2].plot(t, err[:, j], lw=0.8, label=f"{scenario.arm_names()[j // n]} q{j % n + 1}")
    axes[2].set_ylabel("joint error (rad)")
    axes[2].set_xlabel("t (s)")
    axes[2].legend(ncol=legend[0], fontsize=legend[1])
    c = scenario.controller.choi
    if c.mode == "switch":
        for ax in axes:
            ax.axvline(c.schedule.grasp_time, color="k", lw=0.8, ls=":")
    fig.suptitle(f"{scenario.name}: Choi, mode {c.mode}, decoupling {c.decoupling}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
