"""What a run of Choi's controller reports: its numbers and its figure.

``choi_metrics``: tracking of the desired configuration of C 8 per phase (the
closed chain: object and grasp errors; the open chain: joint errors and how
far the block moved in its fixture), and for "switch" the goal reached. The
object errors are the task space's (``pose_errors``: the distance of the
positions and the rotation angle between the orientations). On the open
chain the generic grasp numbers of the run summary measure nothing (the
welds are off), so they give way to the closed-chain part.
``choi_figure``: object pose against desired, joint errors, the grasp time.
"""

import numpy as np

from coopmanip.diagrams.controllers.choi.schedule import REFERENCE_NAME
from coopmanip.diagrams.results.log_metrics import grasp_violation
from coopmanip.diagrams.station.station import OBJECT_NAME
from coopmanip.systems.common.rotations import wrap_angle

# Entries of the generic run summary (diagrams.analysis.run_summary) that
# measure the welds, off on an open chain.
GRASP_KEYS = ("max_grasp_violation_m", "max_grasp_angle_violation_rad", "max_grasp_violation_per_arm_m")


def _logged(layout, log):
    """(object poses, desired object poses, joint positions, desired joint
    positions) of a run's log, in the task space's and Choi's orders."""
    ts, arms = layout.task_space, layout.num_arm_joints
    desired = log[f"{REFERENCE_NAME}.desired_state"]
    r_o = log[f"{OBJECT_NAME}.state_estimated"][:, : ts.pose_size]
    q = np.hstack([log[f"{arm}.state_estimated"][:, :n] for arm, n in zip(layout.arm_names, layout.arm_sizes)])
    return r_o, desired[:, arms : arms + ts.pose_size], q, desired[:, :arms]


def choi_metrics(scenario, built, log):
    """Numbers of a Choi run (a dict for the run summary, applied after the
    generic entries): tracking and, per phase, grasp and object errors."""
    c = scenario.controller.choi
    schedule = built.controllers[REFERENCE_NAME].schedule
    ts = schedule.layout.task_space
    r_o, r_d, q, q_d = _logged(schedule.layout, log)
    closed = np.array([schedule.closed_at(ti) for ti in log["time"]])
    joint_error = np.abs(wrap_angle(q - q_d)).max(axis=1)
    position_error, angle_error = ts.pose_errors(r_d, r_o)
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
        out["open_chain_object_drift_m"] = float(ts.pose_errors(r_o[~closed], r_o[0])[0].max())
    if c.mode == "switch":
        goal_position, goal_angle = ts.pose_errors(np.asarray(c.schedule.goal_pose, dtype=float), r_o[-1])
        out["grasp_time_s"] = c.schedule.grasp_time
        out["goal_pose"] = list(c.schedule.goal_pose)
        out["final_object_pose"] = r_o[-1].tolist()
        out["final_goal_error_m"] = float(goal_position)
        out["final_goal_angle_error_rad"] = float(goal_angle)
    if c.mode != "closed":
        out.update(dict.fromkeys(GRASP_KEYS))
        out["max_grasp_violation_m"] = out.get("closed_chain_max_grasp_violation_m")
    return out


def choi_figure(scenario, built, log):
    """A writer of the run's figure: the object's position errors and the
    rotation angle between its orientation and the desired one, its motion
    against the desired motion, every joint's error, the grasp time."""

    def write(path):
        # matplotlib is imported only when a figure is drawn (runs and sweeps
        # without figures do not need it), through its object API: no
        # backend or global figure state is touched.
        from matplotlib.figure import Figure

        layout = built.controllers[REFERENCE_NAME].schedule.layout
        ts = layout.task_space
        t = log["time"]
        r_o, r_d, q, q_d = _logged(layout, log)
        fig = Figure(figsize=(8, 9))
        axes = fig.subplots(3, 1, sharex=True)
        for k, label in enumerate(ts.position_names):
            axes[0].plot(t, 1e3 * (r_o[:, k] - r_d[:, k]), label=f"{label} - {label}_d")
        axes[0].set_ylabel("object position error (mm)")
        ax = axes[0].twinx()
        ax.plot(t, ts.pose_errors(r_d, r_o)[1], color=f"C{ts.position_size}", label="angle of R R_d^T")
        ax.set_ylabel("object angle error (rad)")
        axes[0].legend(loc="upper left", fontsize=8)
        ax.legend(loc="upper right", fontsize=8)
        for k, label in enumerate(ts.pose_names):
            axes[1].plot(t, r_o[:, k] - r_o[0, k], color=f"C{k}", label=f"{label} - {label}(0)")
            axes[1].plot(t, r_d[:, k] - r_o[0, k], "--", color=f"C{k}", lw=0.8)
        axes[1].set_ylabel("object motion (m, rad)")
        axes[1].legend(ncol=2, fontsize=7, title="solid: actual, dashed: desired", title_fontsize=7)
        err = wrap_angle(q - q_d)
        o = layout.offsets(closed=False)
        for i, arm in enumerate(layout.arm_names):
            for j in range(o[i], o[i + 1]):
                axes[2].plot(t, err[:, j], lw=0.8, label=f"{arm} q{j - o[i] + 1}")
        axes[2].set_ylabel("joint error (rad)")
        axes[2].set_xlabel("t (s)")
        axes[2].legend(ncol=4, fontsize=6)
        c = scenario.controller.choi
        if c.mode == "switch":
            for ax in axes:
                ax.axvline(c.schedule.grasp_time, color="k", lw=0.8, ls=":")
        fig.suptitle(f"{scenario.name}: Choi, mode {c.mode}, decoupling {c.decoupling}")
        fig.tight_layout()
        fig.savefig(path, dpi=110)

    return write
