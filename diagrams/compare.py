"""Runs Kawasaki variants side by side on one scenario (the paper's Fig. 4 vs
Fig. 5: force-sensorless adaptive control against the proposed one)."""

import copy
import csv
import io
import sys

import numpy as np

from coopmanip.diagrams.errors import ScenarioError
from coopmanip.diagrams.results import write_results
from coopmanip.diagrams.scenario import KAWASAKI_VARIANTS
from coopmanip.diagrams.simulate import run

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
    columns = list(rows[0])
    width = max(len(c) for c in columns)
    lines = [f"{'':{width}}  " + "  ".join(f"{r['variant']:>12}" for r in rows)]
    for column in columns[1:]:
        lines.append(f"{column:{width}}  " + "  ".join(f"{r[column]:12.5g}" for r in rows))
    return "\n".join(lines)


def write_comparison_figure(path, logs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True, constrained_layout=True)
    for variant, log in logs.items():
        t = log["time"]
        error = np.linalg.norm(log["object.position_desired"][:, :2] - log["object.state_estimated"][:, :2], axis=1)
        force_error = np.linalg.norm(log["object.wrench_external"] - log["object.reference_model.wrench_desired"],
                                     axis=1)
        axes[0].plot(t, error * 1e3, lw=0.8, label=variant)
        axes[1].plot(t, force_error, lw=0.8, label=variant)
        axes[2].plot(t, np.linalg.norm(log["object.wrench_internal"], axis=1), lw=0.8, label=variant)
    axes[0].set(ylabel="|p_o^d - p_o| [mm]", title="object position error")
    axes[1].set(ylabel="|W F - F_o^d| [N]", title="external force error")
    axes[2].set(ylabel="|(I - W+W) F| [N]", xlabel="t [s]", title="internal force")
    for ax in axes:
        ax.set_yscale("log")
        ax.legend(loc="upper right")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def compare(scenario, *, variants=DEFAULT_VARIANTS, out_dir=None, progress=sys.stderr):
    """Runs ``scenario`` once per Kawasaki variant; returns the table rows.

    With ``out_dir``, writes ``compare.png``, ``compare.csv`` and
    ``compare.json`` (rows and each variant's summary) atomically.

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
            summary_name="compare.json",
            files={"compare.csv": table.getvalue()},
            figures={"compare.png": lambda path: write_comparison_figure(path, logs)},
        )
    return rows
