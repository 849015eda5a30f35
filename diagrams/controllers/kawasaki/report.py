"""Metrics, Theorem 1 monitor and figures of a Kawasaki et al. run (K §6), planar or spatial.

Tracking errors: the position error is the distance of the object centre
from its desired position (planar (x, z), spatial (x, y, z)); the
orientation error is the angle |theta^d - theta| (wrapped) in the plane and
the norm of the rotation vector of R^d R_o^T spatially (the e_R of K 13).
The internal force is (I - W^+ W) F of the measured wrenches (K 18), its norm
over the 3k or 6k entries (newtons and newton-metres together).

The Theorem 1 monitor V of K 35 (K 39, K 41) takes the true object inertia
M_o (planar diag(m, m, I), spatial blockdiag(m I, R I_b R^T) at every sample)
and each arm's task-space inertia M_i = J^-T H J^-1 from the arm's own model
plant (its arm kind's ``plant``).
"""

import numpy as np

from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.controllers.kawasaki.config import KAWASAKI_VARIANTS
from coopmanip.diagrams.results.log_metrics import external_and_internal_forces, per_cycle, rms
from coopmanip.diagrams.station.desired_motion import make_reference
from coopmanip.systems.kawasaki.lyapunov import kawasaki_lyapunov


def true_object_parameters(scenario):
    """sigma_o of the simulated object (the task space's entries of its
    inertia about its centre, in its own frame: planar (m, I), spatial
    (m, Ixx, Iyy, Izz, Ixy, Ixz, Iyz))."""
    return task_space_of(scenario).object_parameters(scenario.object.mass, scenario.object.inertia_tensor())


def desired_object_motion(log, scenario):
    """(r^d, r'^d) at the log's sample times."""
    reference = make_reference(scenario)
    samples = [reference(t) for t in log["time"]]
    return np.array([s[0] for s in samples]), np.array([s[1] for s in samples])


def tracking_errors(log, scenario, r_d):
    """(position error (N) in m, orientation error (N) in rad) of the logged
    object against the desired poses ``r_d`` (the task space's
    ``pose_errors``: the distance of the centres, the rotation angle)."""
    task_space = task_space_of(scenario)
    return task_space.pose_errors(task_space.poses(r_d), task_space.poses(log["object.state_estimated"]))


def task_space_inertia(plant, kinematics, q):
    """M_i = J^-T H J^-1 (K 8) at every sample of q (N, n), from ``plant``
    (the arm's true model: the one its regressor was derived from)."""
    context = plant.CreateDefaultContext()
    m = np.shape(kinematics.jacobian(q[0]))[0]
    M = np.empty((len(q), m, m))
    for j, qj in enumerate(q):
        plant.SetPositions(context, qj)
        J = kinematics.jacobian(qj)
        H = plant.CalcMassMatrix(context)
        J_inv_H = np.linalg.solve(J.T, H)
        M[j] = np.linalg.solve(J.T, J_inv_H.T).T
    return M


def lyapunov_from_log(log, scenario, built):
    """V of K 35 (K 39, K 41 for the variants that know parameters), with the
    gains the built systems hold (not re-read from the scenario)."""
    gains = scenario.controller.kawasaki
    variant = KAWASAKI_VARIANTS[gains.variant]
    task_space = task_space_of(scenario)
    sigma_o = true_object_parameters(scenario)
    arms = []
    for arm in scenario.arms:
        controller = built.controllers[f"{arm.name}.controller"]
        n = built.model.arm_kinematics[arm.name].num_joints
        q = log[f"{arm.name}.state_estimated"][:, :n]
        sigma_i = controller.regressor().true_parameters()
        arms.append({
            "s": log[f"{arm.name}.controller.residual"],
            "M": task_space_inertia(built.model.arm_kinds[arm.name].plant, built.model.arm_kinematics[arm.name], q),
            "dsigma": log[f"{arm.name}.controller.parameter_estimate"] - sigma_i if variant.adapt_arms else None,
            "Gamma": controller.gains().Gamma,
            "eta": log[f"{arm.name}.controller.force_integral"] if variant.use_force else None,
            "Psi": controller.gains().Psi,
        })
    return kawasaki_lyapunov(
        s_o=log["object.reference_model.residual"],
        M_o=task_space.object_mass_matrices(sigma_o, task_space.poses(log["object.state_estimated"])),
        dsigma_o=(log["object.reference_model.parameter_estimate"] - sigma_o) if variant.adapt_object else None,
        Gamma_o=built.controllers["object.reference_model"].gains().Gamma,
        arms=arms,
    )


def cycle_count(scenario, t):
    """How many revolutions the per-revolution entries cover at most."""
    traj = scenario.trajectory
    return max(1, traj.revolutions) if traj.type == "circle" else max(1, int(t[-1] // traj.period))


def kawasaki_metrics(log, scenario, built):
    """The summary entries of issue 3 for a Kawasaki run; adds "lyapunov.V"
    and the derived force signals to ``log``."""
    t = log["time"]
    traj = scenario.trajectory
    task_space = task_space_of(scenario)
    cycles = cycle_count(scenario, t)
    r_d, _ = desired_object_motion(log, scenario)
    position_error, orientation_error = tracking_errors(log, scenario, r_d)
    F_o, F_int = external_and_internal_forces(log, scenario)
    F_o_desired = log["object.reference_model.wrench_desired"]
    V = lyapunov_from_log(log, scenario, built)
    log["lyapunov.V"] = V
    log["object.wrench_external"] = F_o
    log["object.wrench_internal"] = F_int
    log["object.position_desired"] = r_d
    sigma_hat_o = log["object.reference_model.parameter_estimate"][-1]
    increases = np.diff(V)
    return {
        "object_position_error_rms_per_cycle_m": per_cycle(t, position_error, traj.period, cycles),
        "object_orientation_error_rms_per_cycle_rad": per_cycle(t, orientation_error, traj.period, cycles),
        "internal_force_rms_per_cycle_N": per_cycle(t, np.linalg.norm(F_int, axis=1), traj.period, cycles),
        "external_force_error_rms_per_cycle_N": per_cycle(
            t, np.linalg.norm(F_o - F_o_desired, axis=1), traj.period, cycles),
        "object_position_error_rms_m": float(rms(position_error)),
        "object_orientation_error_rms_rad": float(rms(orientation_error)),
        "object_mass_estimate_kg": float(sigma_hat_o[0]),
        "object_parameter_estimates": task_space.object_parameter_entries(sigma_hat_o),
        "object_true_parameters": task_space.object_parameter_entries(true_object_parameters(scenario)),
        "arm_parameter_estimates": {
            arm: log[f"{arm}.controller.parameter_estimate"][-1].tolist() for arm in scenario.arm_names()
        },
        "lyapunov": {
            "V_start": float(V[0]),
            "V_end": float(V[-1]),
            "V_max": float(V.max()),
            "largest_increase": float(max(0.0, increases.max())) if len(increases) else 0.0,
            "largest_increase_time_s": float(t[1:][np.argmax(increases)]) if len(increases) else 0.0,
        },
    }


def write_kawasaki_figure(path, log, scenario):
    """Writes ``kawasaki_figure`` to ``path`` (PNG at 110 dpi); returns the
    Figure."""
    fig = kawasaki_figure(log, scenario)
    fig.savefig(path, dpi=FIGURE_DPI)
    return fig


# Resolution of the written figures; panels are sized to be read at it.
FIGURE_DPI = 110
# Colours of the x and z elements in every panel that shows both.
AXIS_COLOURS = {"x": "tab:blue", "z": "tab:orange"}


def revolutions(scenario, t):
    """(period, number of complete revolutions the log covers), as
    ``kawasaki_metrics`` counts them for its per-revolution entries."""
    traj = scenario.trajectory
    return traj.period, len(per_cycle(t, t, traj.period, cycle_count(scenario, t)))


def draw_revolution_rms(ax, t, values, period, count, **style):
    """The RMS of ``values`` over each complete revolution as a wide,
    translucent horizontal band across it, beneath the curves (the numbers
    of the README's per-revolution tables)."""
    style = {"lw": 5.0, "alpha": 0.4, "zorder": 1.5, "solid_capstyle": "butt", **style}
    for j, value in enumerate(per_cycle(t, values, period, count)):
        ax.plot([j * period, (j + 1) * period], [value, value], label=style.pop("label", None), **style)


def mark_revolutions(ax, period, count):
    for j in range(1, count + 1):
        ax.axvline(j * period, color="0.85", lw=0.8, zorder=0)


def log_limits(ax, *series):
    """A log y axis from half the 5th percentile of the smallest series to
    twice the largest value: a sign change of one element (|e_x| crossing
    zero) would otherwise stretch the axis over decades of nothing, while
    the level a decaying error settles to stays in view."""
    positive = [np.abs(s)[np.abs(s) > 0] for s in series]
    positive = [p for p in positive if len(p)]
    ax.set_yscale("log")
    if positive:
        ax.set_ylim(min(np.percentile(p, 5) for p in positive) / 2, max(p.max() for p in positive) * 2)


def title_and_legend(ax, title):
    """The panel's title with its legend in one row between it and the
    plot, where the legend covers no curve whatever the run did."""
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=len(labels),
              fontsize="small", frameon=False, borderaxespad=0.1, handlelength=1.5, columnspacing=1.2)
    ax.set_title(title, pad=20)


def kawasaki_figure(log, scenario):
    """The run as a matplotlib Figure (not drawn on screen), one panel per
    quantity the README reports:

    (a) object path in the x-z plane, desired on top of the actual one;
    (b) position error r^d - r_o, |x| and |z| elements [mm], log axis;
    (c) external force error W F - F_o^d, |x| and |z| elements [N], log;
    (d) internal force ||(I - W+ W) F|| (K 18) [N], log;
    (e) object mass estimate of K 15 against the true mass [g];
    (f) x element of the external force, measured W F and desired F_o^d
        (the paper's Fig. 4/5 (c)) [N].

    Panels (b)-(d) draw the RMS of the norm over each complete revolution as
    a wide grey band beneath the curves: the summary's ``*_rms_per_cycle``
    entries, the README's per-revolution table.
    """
    # matplotlib is imported here, and through its object API rather than
    # pyplot, so that runs without figures (the sweeps) never load it and no
    # global figure state or backend is touched.
    from matplotlib.figure import Figure

    t = log["time"]
    # The x and z entries of positions and forces: planar (x, z, theta),
    # spatial (x, y, z, ...): the spatial figure is the x-z view of the path.
    task_space = task_space_of(scenario)
    xz = [task_space.pose_names.index("x"), task_space.pose_names.index("z")]
    r_o = log["object.state_estimated"][:, xz]
    r_d = log["object.position_desired"][:, xz]
    e = (r_d - r_o) * 1e3
    F_o = log["object.wrench_external"][:, xz]
    F_o_desired = log["object.reference_model.wrench_desired"][:, xz]
    dF = F_o - F_o_desired
    F_int = np.linalg.norm(log["object.wrench_internal"], axis=1)
    sigma_o = log["object.reference_model.parameter_estimate"]
    period, count = revolutions(scenario, t)
    rms_style = {"color": "k", "label": "norm, RMS per revolution"}

    fig = Figure(figsize=(12, 11), layout="constrained")
    axes = fig.subplots(3, 2)
    ax = axes[0, 0]
    ax.plot(r_o[:, 0] * 1e3, r_o[:, 1] * 1e3, color="tab:green", lw=2.5, alpha=0.6, label="object $r_o$")
    ax.plot(r_d[:, 0] * 1e3, r_d[:, 1] * 1e3, "k--", lw=0.8, label="desired $r^d$")
    ax.plot(r_o[0, 0] * 1e3, r_o[0, 1] * 1e3, "ko", ms=4, label="start")
    # Equal scales by widening the data limits, not by shrinking the panel:
    # a path with little extent in x (a hold) stays a readable panel.
    ax.set(xlabel="x [mm]", ylabel="z [mm]", aspect="equal", adjustable="datalim")
    ax.margins(0.08)
    title_and_legend(ax, "(a) object path in the x-z plane [mm]")

    ax = axes[0, 1]
    for k, name in enumerate("xz"):
        ax.plot(t, np.abs(e[:, k]), color=AXIS_COLOURS[name], lw=0.7, label=f"$|e_{name}|$")
    # The band is the summary's: the distance in the plane or in space.
    p = task_space.position_size
    e_norm = np.linalg.norm(log["object.position_desired"][:, :p] - log["object.state_estimated"][:, :p], axis=1)
    draw_revolution_rms(ax, t, e_norm * 1e3, period, count, **rms_style)
    log_limits(ax, e[:, 0], e[:, 1])
    ax.set_ylabel("$|e_x|$, $|e_z|$ [mm] (log)")
    title_and_legend(ax, "(b) object position error $e = r^d - r_o$, x and z [mm]")

    ax = axes[1, 0]
    for k, name in ((0, "x"), (1, "z")):
        ax.plot(t, np.abs(dF[:, k]), color=AXIS_COLOURS[name], lw=0.7, label=f"$|\\Delta f_{name}|$")
    # The band is the summary's: the norm of the whole wrench error.
    dF_norm = np.linalg.norm(log["object.wrench_external"] - log["object.reference_model.wrench_desired"], axis=1)
    draw_revolution_rms(ax, t, dF_norm, period, count, **rms_style)
    log_limits(ax, dF[:, 0], dF[:, 1])
    ax.set_ylabel(r"$|\Delta f_x|$, $|\Delta f_z|$ [N] (log)")
    title_and_legend(ax, r"(c) external force error $\Delta F = W F - F_o^d$, x and z [N]")

    ax = axes[1, 1]
    ax.plot(t, F_int, color="tab:purple", lw=0.7, label=r"$\|(I - W^+W) F\|$")
    draw_revolution_rms(ax, t, F_int, period, count, **{**rms_style, "label": "RMS per revolution"})
    log_limits(ax, F_int)
    ax.set_ylabel("internal force [N] (log)")
    peak = int(np.argmax(F_int))
    title_and_legend(ax, f"(d) internal force of K 18 [N]: peak {F_int[peak]:.3g} N at t = {t[peak]:.3f} s")

    ax = axes[2, 0]
    ax.plot(t, sigma_o[:, 0] * 1e3, color="tab:green", lw=1.5, label=r"estimate $\hat m$")
    ax.axhline(scenario.object.mass * 1e3, color="k", ls="--", lw=0.8, label="true m")
    ax.set_ylabel("mass [g]")
    title_and_legend(ax, f"(e) object mass estimate [g]: {sigma_o[-1, 0] * 1e3:.2f} at the end, "
                     f"true {scenario.object.mass * 1e3:g}")

    ax = axes[2, 1]
    ax.plot(t, F_o[:, 0], color=AXIS_COLOURS["x"], lw=2.0, alpha=0.6, label="measured $(W F)_x$")
    ax.plot(t, F_o_desired[:, 0], "k--", lw=0.8, label="desired $F^d_{o,x}$")
    ax.set_ylabel("$f_x$ [N]")
    title_and_legend(ax, "(f) x element of the external force (paper's Fig. 4/5 c) [N]")

    margin = 0.01 * (t[-1] - t[0])
    for ax in axes.flat[1:]:
        ax.set_xlabel("t [s]")
        # A margin keeps the start-up transient off the left spine.
        ax.set_xlim(t[0] - margin, t[-1] + margin)
        mark_revolutions(ax, period, count)
    fig.suptitle(f"{scenario.name}: kawasaki/{scenario.controller.kawasaki.variant}"
                 + ("   (grey lines: end of each revolution)" if count else ""))
    return fig
