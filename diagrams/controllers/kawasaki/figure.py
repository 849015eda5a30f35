"""The figure of a Kawasaki et al. run (``kawasaki.png``), planar or spatial, one code path.

Every axis comes from the task space's names (systems/common/task_space.py):
one position-error axis per entry of ``position_names`` (planar x, z;
spatial x, y, z), the force entries of ``wrench_names``, and the
orientation error of ``pose_errors`` (planar |θ^d − θ|, spatial the angle
of R^d R_oᵀ).

The external force panel reconciles measured and desired. Each arm applies
u_i = Y_i σ̂_i + F_i^d − K_i s_i (K 26) and the distributor's shares sum to
the desired wrench, W F^d = F_o^d (K 17). With the arm's task-space dynamics
M_i r̈_i + C_i ṙ_i + g_i = u_i − F_i and Y_i σ_i = M_i r̈_ir + C_i ṙ_ir + g_i
(K 25), the measured net wrench is

    W F = F_o^d − Σ W_i K_i s_i + rest,
    rest = Σ W_i [Y_i (σ̂_i − σ_i) + M_i (r̈_ir − r̈_i) − C_i s_i]:

the desired wrench, the arms' velocity feedback, and what the arms' own
dynamics leave: the error of their parameter estimates (variants that adapt
them) and their inertia times the reference acceleration they do not
follow. The feedback is computed from the logged residuals
``{arm}.controller.residual`` (s_i) and the gains the controllers hold; the
rest is drawn as what is left (docs/figures/README.md has its parts for the
two reference runs).
"""

import numpy as np

from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.controllers.kawasaki.report import cycle_count
from coopmanip.diagrams.results.log_metrics import per_cycle
from coopmanip.systems.kawasaki.force_distributor import ObjectFrameDistribution

# Resolution of the written figures; panels are sized to be read at it.
FIGURE_DPI = 110
# Colours of the position and force elements, by the task space's axis
# names (the first letter after "f_" for forces).
AXIS_COLOURS = {"x": "tab:blue", "y": "tab:green", "z": "tab:orange"}
# Heights (inches) of the figure's rows: the path and orientation row, one
# row per position entry, the internal force and mass row, the force rows
# (the force and its reconciliation, one above the other).
_PATH_ROW_IN, _AXIS_ROW_IN, _ROW_IN, _FORCE_ROWS_IN = 3.4, 1.6, 2.9, 5.2
# The path panel magnifies the deviation from r^d until its largest value
# is about this fraction of the path's extent (from this list of factors).
_DEVIATION_FRACTION = 0.1
_MAGNIFICATIONS = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000)


def arm_gains(built, scenario):
    """{arm: K_i}, the diagonal each built arm controller holds (K 26)."""
    return {arm: np.asarray(built.controllers[f"{arm}.controller"].gains().K, dtype=float)
            for arm in scenario.arm_names()}


def arm_feedback_wrench(log, scenario, gains):
    """−Σ W_i K_i s_i (N, m): the arms' velocity feedback of K 26 as a net
    wrench on the object, with W_i at the measured pose (the W of W F), from
    the logged residuals s_i and ``gains`` = {arm: K_i}."""
    task_space = task_space_of(scenario)
    distribution = ObjectFrameDistribution([arm.grasp.position for arm in scenario.arms], task_space)
    Q = task_space.wrench_rotations(task_space.poses(log["object.state_estimated"]))
    K_s = np.stack([gains[arm] * log[f"{arm}.controller.residual"] for arm in scenario.arm_names()], axis=1)
    net, _ = distribution.net_and_internal(Q, K_s)
    return -net


def write_kawasaki_figure(path, log, scenario, built):
    """Writes ``kawasaki_figure`` to ``path`` (PNG at 110 dpi), with the gains
    of ``built``'s controllers; returns the Figure."""
    fig = kawasaki_figure(log, scenario, arm_gains(built, scenario))
    fig.savefig(path, dpi=FIGURE_DPI)
    return fig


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


def caption(ax, text):
    """``text`` in small print under the panel, left-aligned below its x
    label: why its curves differ, where they differ by design."""
    ax.annotate(text, xy=(0.0, 0.0), xycoords=("axes fraction", ax.xaxis.label), xytext=(0, -3),
                textcoords="offset points", ha="left", va="top", fontsize="small", color="0.25")


def path_plane(positions):
    """The indices of the two position entries along which ``positions``
    (N, position_size) extend most, in the task space's order: the plane
    the path panel shows (a circle in x-z shows as one)."""
    extent = np.ptp(positions, axis=0)
    return sorted(np.argsort(-extent, kind="stable")[:2].tolist())


def magnification(deviation, extent):
    """The largest factor of ``_MAGNIFICATIONS`` that keeps the largest
    ``deviation`` within ``_DEVIATION_FRACTION`` of ``extent`` (1 when
    the deviation is already that large, or nothing moves)."""
    if deviation <= 0 or extent <= 0:
        return 1
    fitting = [k for k in _MAGNIFICATIONS if k * deviation <= _DEVIATION_FRACTION * extent]
    return fitting[-1] if fitting else 1


def _axis_colour(name):
    return AXIS_COLOURS.get(name.removeprefix("f_"), "tab:gray")


def kawasaki_figure(log, scenario, gains):
    """The run as a matplotlib Figure (not drawn on screen), one panel per
    quantity the README reports, every axis named by the task space:

    (a) object path in the plane of its two widest position entries,
        desired and actual, the deviation magnified (the factor in the
        legend);
    (b) orientation error, the angle between R^d and R_o [mrad], log axis;
    (c) position error r^d − r_o, one axis per position entry [mm], log;
    (d) external force error W F − F_o^d, the force entries [N], log;
    (e) internal force ||(I − W⁺W) F|| (K 18) [N], log;
    (f) object mass estimate of K 15 against the true mass [g];
    (g) the first force entry of the external force (the paper's Fig. 4/5
        (c)), measured W F and desired F_o^d; beneath it (g') their
        difference, the arms' feedback −Σ W_i K_i s_i (``gains`` = {arm:
        K_i}) and the rest (module docstring).

    Bands beneath the curves are RMS values over each complete revolution:
    in (b), (d), (e) the summary's ``*_rms_per_cycle`` entries (the README's
    tables); in (c) each element's, whose root sum of squares is the
    summary's position entry.
    """
    # matplotlib is imported here, and through its object API rather than
    # pyplot, so that runs without figures (the sweeps) never load it and no
    # global figure state or backend is touched.
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    task_space = task_space_of(scenario)
    P = task_space.position_size
    position_names = task_space.position_names
    force_names = task_space.wrench_names[:P]
    t = log["time"]
    r_o = task_space.poses(log["object.state_estimated"])
    r_d = log["object.position_desired"]
    e = (r_d[:, :P] - r_o[:, :P]) * 1e3
    _, angle = task_space.pose_errors(r_d, r_o)
    F_o = log["object.wrench_external"]
    F_o_desired = log["object.reference_model.wrench_desired"]
    F_int = np.linalg.norm(log["object.wrench_internal"], axis=1)
    sigma_o = log["object.reference_model.parameter_estimate"]
    period, count = revolutions(scenario, t)

    heights = [_PATH_ROW_IN] + [_AXIS_ROW_IN] * P + [_ROW_IN, _FORCE_ROWS_IN]
    fig = Figure(figsize=(12, sum(heights) + 1.2), layout="constrained")
    grid = fig.add_gridspec(len(heights), 2, height_ratios=heights)
    ax_path, ax_angle = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
    position_axes = [fig.add_subplot(grid[1 + k, 0]) for k in range(P)]
    ax_force_error = fig.add_subplot(grid[1:1 + P, 1])
    ax_internal, ax_mass = fig.add_subplot(grid[1 + P, 0]), fig.add_subplot(grid[1 + P, 1])
    force_grid = grid[2 + P, :].subgridspec(2, 1)
    ax_force = fig.add_subplot(force_grid[0])
    ax_parts = fig.add_subplot(force_grid[1], sharex=ax_force)

    _draw_path(ax_path, task_space, r_o[:, :P] * 1e3, r_d[:, :P] * 1e3)

    ax = ax_angle
    ax.plot(t, angle * 1e3, color="tab:purple", lw=0.7, label="angle")
    draw_revolution_rms(ax, t, angle * 1e3, period, count, color="k", label="RMS per revolution")
    log_limits(ax, angle * 1e3)
    ax.set_ylabel("[mrad] (log)")
    title_and_legend(ax, r"(b) orientation error: angle between $R^d$ and $R_o$ [mrad]")

    for k, (ax, name) in enumerate(zip(position_axes, position_names)):
        colour = _axis_colour(name)
        ax.plot(t, np.abs(e[:, k]), color=colour, lw=0.7, label=f"$|e_{name}|$")
        draw_revolution_rms(ax, t, e[:, k], period, count, color=colour,
                            label=f"RMS of $e_{name}$ per revolution")
        log_limits(ax, e[:, k])
        ax.set_ylabel(f"$|e_{name}|$ [mm]")
        if k < P - 1:
            ax.tick_params(labelbottom=False)
    # One legend for the stack, above it: a legend inside an axis would
    # cover its curves, one between the axes the next axis.
    position_axes[0].legend(
        [Line2D([], [], color="0.3", lw=0.7), Line2D([], [], color="0.3", lw=5.0, alpha=0.4)],
        ["$|e_k|$ of each position entry k", "RMS of $e_k$ per revolution"],
        loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, fontsize="small", frameon=False,
        borderaxespad=0.1, handlelength=1.5, columnspacing=1.2)
    position_axes[0].set_title(r"(c) object position error $e = r^d - r_o$ per axis [mm] (log)", pad=20)
    norm_rms = per_cycle(t, np.linalg.norm(e, axis=1), period, count)
    caption(position_axes[-1], "Bands: each element's RMS per revolution; their root sum of squares\n"
            "is the RMS of |e| per revolution, " + (", ".join(f"{v:.3g}" for v in norm_rms) + " mm (the README's tables)"
                                   if norm_rms else "(no complete revolution logged)"))

    ax = ax_force_error
    dF = F_o - F_o_desired
    for k, name in enumerate(force_names):
        ax.plot(t, np.abs(dF[:, k]), color=_axis_colour(name), lw=0.7, label=f"$|\\Delta {name}|$")
    draw_revolution_rms(ax, t, np.linalg.norm(dF, axis=1), period, count, color="k",
                        label="norm, RMS per revolution")
    log_limits(ax, *dF[:, :P].T)
    ax.set_ylabel("[N] (log)")
    title_and_legend(ax, r"(d) external force error $\Delta F = W F - F_o^d$, forces [N]")
    caption(ax, "Band: the RMS per revolution of the whole wrench error's norm (moments included,\n"
                "N and N m together): the summary's external_force_error_rms_per_cycle_N. Panel (g')\n"
                "shows what its x element is made of.")

    ax = ax_internal
    ax.plot(t, F_int, color="tab:purple", lw=0.7, label=r"$\|(I - W^+W) F\|$")
    draw_revolution_rms(ax, t, F_int, period, count, color="k", label="RMS per revolution")
    log_limits(ax, F_int)
    ax.set_ylabel("[N] (log)")
    peak = int(np.argmax(F_int))
    title_and_legend(ax, f"(e) internal force of K 18 [N]: peak {F_int[peak]:.3g} N at t = {t[peak]:.3f} s")

    ax = ax_mass
    ax.plot(t, sigma_o[:, 0] * 1e3, color="tab:green", lw=1.5, label=r"estimate $\hat m$")
    ax.axhline(scenario.object.mass * 1e3, color="k", ls="--", lw=0.8, label="true m")
    ax.set_ylabel("mass [g]")
    title_and_legend(ax, f"(f) object mass estimate [g]: {sigma_o[-1, 0] * 1e3:.2f} at the end, "
                     f"true {scenario.object.mass * 1e3:g}")
    caption(ax, f"They differ by design: the estimate starts at {sigma_o[0, 0] * 1e3:.4g} g (the scenario's "
                "initial estimate)\nand adapts by K 15 only as the motion excites it.")

    _draw_force_reconciliation(ax_force, ax_parts, t, F_o, F_o_desired, arm_feedback_wrench(log, scenario, gains),
                               force_names[0])

    margin = 0.01 * (t[-1] - t[0])
    for ax in [ax_angle, *position_axes, ax_force_error, ax_internal, ax_mass, ax_force, ax_parts]:
        if ax not in position_axes[:-1] and ax is not ax_force:
            ax.set_xlabel("t [s]")
        # A margin keeps the start-up transient off the left spine.
        ax.set_xlim(t[0] - margin, t[-1] + margin)
        mark_revolutions(ax, period, count)
    fig.suptitle(f"{scenario.name}: kawasaki/{scenario.controller.kawasaki.variant}"
                 + ("   (grey lines: end of each revolution)" if count else ""))
    return fig


def _draw_path(ax, task_space, r_o, r_d):
    """(a): desired and actual paths (mm) in their widest plane, the
    actual one drawn as r^d + k (r_o − r^d) so that both show."""
    plane = path_plane(np.vstack([r_o, r_d]))
    names = [task_space.position_names[i] for i in plane]
    actual, desired = r_o[:, plane], r_d[:, plane]
    deviation = actual - desired
    extent = max(np.ptp(desired, axis=0).max(), np.ptp(actual, axis=0).max())
    k = magnification(np.linalg.norm(deviation, axis=1).max(), extent)
    shown = desired + k * deviation
    ax.plot(desired[:, 0], desired[:, 1], color="k", lw=1.0, label="desired $r^d$", zorder=2)
    ax.plot(shown[:, 0], shown[:, 1], color="tab:red", lw=1.0,
            label="object $r_o$" + (f", deviation ×{k}" if k > 1 else ""), zorder=3)
    ax.plot(shown[0, 0], shown[0, 1], "ko", ms=4, label="start", zorder=4)
    # Equal scales by widening the data limits, not by shrinking the panel:
    # a path with little extent in one axis (a hold) stays a readable panel.
    ax.set(xlabel=f"{names[0]} [mm]", ylabel=f"{names[1]} [mm]", aspect="equal", adjustable="datalim")
    ax.margins(0.08)
    title_and_legend(ax, f"(a) object path in the {names[0]}-{names[1]} plane [mm]")
    if k > 1:
        caption(ax, f"The object's deviation from $r^d$ (at most {np.linalg.norm(deviation, axis=1).max():.3g} mm) "
                    f"is drawn ×{k},\nso that the two paths part where they differ.")


def _draw_force_reconciliation(ax, ax_parts, t, F_o, F_o_desired, feedback, name):
    """(g): the first force entry (``name``), measured and desired, in
    ``ax``; their difference, the arms' feedback and the rest in
    ``ax_parts`` (module docstring)."""
    measured, desired, fb = F_o[:, 0], F_o_desired[:, 0], feedback[:, 0]
    gap = measured - desired
    rest = gap - fb
    colour = _axis_colour(name)
    ax.plot(t, measured, color=colour, lw=2.0, alpha=0.5, label=f"measured $(W F)_{{{name[2:]}}}$")
    ax.plot(t, desired, color="k", ls="--", lw=0.9, label=f"desired $F^d_{{o,{name[2:]}}}$")
    ax.set_ylabel(f"${name}$ [N]")
    ax.tick_params(labelbottom=False)
    title_and_legend(ax, f"(g) {name} element of the external force (the paper's Fig. 4/5 c) [N]")

    ax_parts.plot(t, gap, color=colour, lw=2.0, alpha=0.5, label="measured − desired")
    ax_parts.plot(t, fb, color="tab:red", ls="-.", lw=0.9, label=r"arms' feedback $-\sum W_i K_i s_i$")
    ax_parts.plot(t, rest, color="0.45", lw=0.8, label="rest = measured − desired − feedback")
    for a in (ax, ax_parts):
        a.axhline(0.0, color="0.8", lw=0.6, zorder=0)
    ax_parts.set_ylabel("[N]")
    title_and_legend(ax_parts, f"(g') where measured and desired {name} part: feedback + rest [N]")
    caption(ax_parts, "Why measured and desired differ: each arm adds its velocity feedback $-K_i s_i$ (K 26) "
                      "to its share $F_i^d$, so $W F = F_o^d - \\sum W_i K_i s_i$ + rest. The rest is what the arms' "
                      "own dynamics leave,\n$\\sum W_i\\,[Y_i(\\hat\\sigma_i - \\sigma_i) + M_i(\\ddot r_{ir} "
                      "- \\ddot r_i) - C_i s_i]$: the error of their parameter estimates, where they adapt them, and "
                      "their inertia times the reference acceleration\nthey do not follow. Here, RMS over the run: "
                      f"measured − desired {_rms(gap):.3g} N, feedback {_rms(fb):.3g} N, rest {_rms(rest):.3g} N.")


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))
