"""Runs Kawasaki variants side by side on one scenario (the paper's Fig. 4 vs
Fig. 5: force-sensorless adaptive control against the proposed one)."""

import copy
import csv
import io
import sys

import numpy as np

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.controllers.kawasaki.config import KAWASAKI_VARIANTS
from coopmanip.diagrams.controllers.kawasaki.figure import (
    FIGURE_DPI,
    draw_revolution_rms,
    log_limits,
    mark_revolutions,
    revolutions,
)
from coopmanip.diagrams.results.writer import write_results
from coopmanip.diagrams.run.simulate import run

DEFAULT_VARIANTS = ("sensorless", "adaptive")

# (column, summary key, index into the per-cycle list or None, scale, unit)
_COLUMNS = [
    ("position error RMS, first rev", "object_position_error_rms_per_cycle_m", 0, 1e3, "mm"),
    ("position error RMS, last rev", "object_position_error_rms_per_cycle_m", -1, 1e3, "mm"),
    ("external force error RMS, first rev", "external_force_error_rms_per_cycle_N", 0, 1.0, "N"),
    ("external force error RMS, last rev", "external_force_error_rms_per_cycle_N", -1, 1.0, "N"),
    ("internal force RMS, first rev", "internal_force_rms_per_cycle_N", 0, 1.0, "N"),
    ("internal force RMS, last rev", "internal_force_rms_per_cycle_N", -1, 1.0, "N"),
    ("mass estimate, end", "object_mass_estimate_kg", None, 1e3, "g"),
    ("max grasp violation", "max_grasp_violation_m", None, 1e6, "um"),
]


def comparison_rows(summaries):
    """[{"variant": v, column: value}] from the summaries of each variant."""
    rows = []
    for variant, summary in summaries.items():
        row = {"variant": variant}
        for column, key, index, scale, unit in _COLUMNS:
            value = summary[key]
            if index is not None:
                value = value[index] if value else float("nan")
            row[f"{column} [{unit}]"] = value * scale
        rows.append(row)
    return rows


def format_table(rows):
    """The rows as a plain-text table: one column per variant, one line per
    quantity (its unit in its name), every column as wide as its widest
    entry."""
    columns = list(rows[0])
    width = max(len(c) for c in columns)
    cells = [[f"{r[c]:.4g}" for c in columns[1:]] for r in rows]
    widths = [max(12, len(r["variant"]), *(len(v) for v in cell)) for r, cell in zip(rows, cells)]
    lines = [f"{'':{width}}  " + "  ".join(f"{r['variant']:>{w}}" for r, w in zip(rows, widths))]
    for i, column in enumerate(columns[1:]):
        lines.append(f"{column:{width}}  " + "  ".join(f"{cell[i]:>{w}}" for cell, w in zip(cells, widths)))
    return "\n".join(lines)


def write_comparison_figure(path, logs, scenario):
    """Writes ``comparison_figure`` to ``path`` (PNG at 110 dpi); returns the
    Figure."""
    fig = comparison_figure(logs, scenario)
    fig.savefig(path, dpi=FIGURE_DPI)
    return fig


def comparison_figure(logs, scenario, *, bands=True):
    """The variants' runs of ``scenario`` side by side, one colour per
    variant, as a matplotlib Figure: (a) object position error (every
    position entry of the scenario's task space), (b) external force error,
    (c) internal force (all norms, log axes), (d) object mass estimate
    against the true mass (dashed).

    With ``bands``, the RMS over each complete revolution is drawn as a
    thick step in the variant's colour (the table's "first rev" and "last
    rev" are its first and last steps).
    """
    # matplotlib through its object API, imported here: loading it is only
    # needed when a figure is written, and no pyplot state is touched.
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    task_space = task_space_of(scenario)
    period, count = revolutions(scenario, next(iter(logs.values()))["time"])
    fig = Figure(figsize=(12, 8.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    (ax_e, ax_f), (ax_i, ax_m) = axes
    series = {ax_e: [], ax_f: [], ax_i: []}
    handles = []
    for k, (variant, log) in enumerate(logs.items()):
        colour = f"C{k}"
        t = log["time"]
        error = 1e3 * task_space.pose_errors(log["object.position_desired"],
                                             log["object.state_estimated"][:, :task_space.pose_size])[0]
        force_error = np.linalg.norm(log["object.wrench_external"] - log["object.reference_model.wrench_desired"],
                                     axis=1)
        internal = np.linalg.norm(log["object.wrench_internal"], axis=1)
        for ax, values in ((ax_e, error), (ax_f, force_error), (ax_i, internal)):
            ax.plot(t, values, color=colour, lw=0.7, alpha=0.7)
            series[ax].append(values)
            if bands:
                draw_revolution_rms(ax, t, values, period, count, color=colour)
        ax_m.plot(t, 1e3 * log["object.reference_model.parameter_estimate"][:, 0], color=colour, lw=1.5)
        handles.append(Line2D([], [], color=colour, lw=1.5, label=variant))
    for ax, values in series.items():
        log_limits(ax, *values)
    ax_m.axhline(scenario.object.mass * 1e3, color="k", ls="--", lw=0.8)
    if bands:
        handles.append(Line2D([], [], color="0.3", lw=5.0, alpha=0.4, label="RMS per revolution"))
    handles.append(Line2D([], [], color="k", ls="--", lw=0.8, label="true mass"))
    for ax in axes.flat:
        mark_revolutions(ax, period, count)
    ax_e.set(ylabel="[mm] (log)", title=r"(a) object position error $\|r^d - r_o\|$ [mm]")
    ax_f.set(ylabel="[N] (log)", title=r"(b) external force error $\|W F - F_o^d\|$ [N]")
    ax_i.set(ylabel="[N] (log)", title=r"(c) internal force $\|(I - W^+W) F\|$ [N]")
    ax_m.set(ylabel="[g]", title=r"(d) object mass estimate $\hat m$ [g]")
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    # One legend for all panels, below them, where it covers no curve.
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False)
    fig.suptitle(f"{scenario.name}: Kawasaki variants side by side"
                 + ("   (grey lines: end of each revolution)" if count else ""))
    return fig


def compare(scenario, *, variants=DEFAULT_VARIANTS, out_dir=None, progress=sys.stderr):
    """Runs ``scenario`` once per Kawasaki variant; returns the table rows.

    With ``out_dir``, writes ``compare.png``, ``compare.csv`` and
    ``compare.json`` (rows and each variant's summary) atomically, with the
    resolved scenario (each variant is it with ``controller.type: kawasaki``
    and that ``controller.kawasaki.variant``) and ``provenance.json``.

    Raises:
        ScenarioError: an unknown variant, or a run shorter than one
            revolution of the desired circle (the table compares revolutions).
    """
    for variant in variants:
        if variant not in KAWASAKI_VARIANTS:
            raise ScenarioError("--variants", variant, f"must be among {tuple(KAWASAKI_VARIANTS)}")
    t = scenario.trajectory
    if t.type != "circle" or t.revolutions < 1 or scenario.duration < t.period:
        raise ScenarioError("duration", scenario.duration,
                            f"the comparison is per revolution: it needs a circle trajectory and a run of at "
                            f"least one revolution (trajectory.period = {t.period:g} s)")
    logs, summaries = {}, {}
    for variant in variants:
        s = copy.deepcopy(scenario)
        s.controller.type = "kawasaki"
        s.controller.kawasaki.variant = variant
        if progress is not None:
            print(f"running {variant} ...", file=progress, flush=True)
        log, summary, _ = run(s, progress=progress)
        logs[variant], summaries[variant] = log, summary
    rows = comparison_rows(summaries)
    if out_dir is not None:
        table = io.StringIO()
        writer = csv.DictWriter(table, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
        write_results(
            out_dir, {}, {"scenario": scenario.name, "rows": rows, "summaries": summaries},
            scenario=scenario, summary_name="compare.json",
            files={"compare.csv": table.getvalue()},
            figures={"compare.png": lambda path: write_comparison_figure(path, logs, scenario)},
        )
    return rows
