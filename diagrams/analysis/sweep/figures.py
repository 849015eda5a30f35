"""The study's figures, ``figures/{field}.png``: the success rate (and the
rate of samples that failed to run) and each study metric against each swept
field, binned for a continuous draw, grouped for a grid or a choice."""

import math
import re
from pathlib import Path

import numpy as np

from coopmanip.diagrams.analysis.sweep.table import metric_value, write_atomic


def _numeric(values):
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def slug(field):
    """A file name for a field path."""
    return re.sub(r"[^\w.-]+", "_", field).strip("_")


def _groups(parameter, xs):
    """(positions, [(position, mask)], labels or None) of the x values."""
    if not _numeric(xs):
        labels = list(dict.fromkeys(str(v) for v in xs))
        groups = [(k, np.array([str(v) == label for v in xs])) for k, label in enumerate(labels)]
        return list(range(len(labels))), groups, labels
    x = np.array(xs, float)
    unique = np.unique(x)
    if parameter.distribution in ("grid", "choice") or len(unique) == 1:
        groups = [(u, x == u) for u in unique]
    else:  # a continuous draw: about sqrt(n) bins of equal width
        bins = int(np.clip(round(math.sqrt(len(x))), 1, 12))
        edges = (np.geomspace if parameter.log else np.linspace)(x.min(), x.max(), bins + 1)
        which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
        centers = np.sqrt(edges[:-1] * edges[1:]) if parameter.log else 0.5 * (edges[:-1] + edges[1:])
        groups = [(centers[b], which == b) for b in range(len(edges) - 1) if np.any(which == b)]
    return [g for g, _ in groups], groups, None


def _plot_metric(ax, field, name, ok_rows, at, labels):
    points = []
    for row in ok_rows:
        try:
            points.append((row[field], float(metric_value(row, name)), bool(row["success"])))
        except (KeyError, TypeError, ValueError):
            continue
    ax.set_ylabel(name, fontsize="small")
    if not points:
        ax.text(0.5, 0.5, "no values", transform=ax.transAxes, ha="center")
        return
    ys = np.array([y for _, y, _ in points])
    good = np.array([s for _, _, s in points])
    if labels is None:
        px = np.array([p for p, _, _ in points], float)
    else:
        position = {label: k for k, label in enumerate(labels)}
        px = np.array([position[str(p)] for p, _, _ in points], float)
        ax.boxplot([ys[px == k] for k in at], positions=at, widths=0.5, showfliers=False)
        # Jitter (seeded: a rerun draws the same figure) spreads the points of a category.
        px = px + np.random.default_rng(0).uniform(-0.15, 0.15, len(px))
    ax.scatter(px[good], ys[good], s=12, color="tab:green", alpha=0.7, label="success")
    ax.scatter(px[~good], ys[~good], s=12, color="tab:red", alpha=0.7, label="no success")
    finite = ys[np.isfinite(ys)]
    if len(finite) and finite.min() > 0 and finite.max() / finite.min() > 100:
        ax.set_yscale("log")


def plot_field(path, study, parameter, table, metrics):
    """Success and failure rate, and each metric, against one swept field."""
    # Deferred: matplotlib costs ~0.3 s to import, and every coop command
    # imports this package to register `coop sweep`.
    from matplotlib.figure import Figure

    field = parameter.field
    xs = [row[field] for row in table]
    at, groups, labels = _groups(parameter, xs)
    fig = Figure(figsize=(6.4, 1.2 + 2.1 * (1 + len(metrics))), layout="constrained")
    axes = fig.subplots(1 + len(metrics), 1, sharex=True, squeeze=False)[:, 0]
    success = np.array([bool(row["success"]) for row in table])
    failed = np.array([row["status"] != "ok" for row in table])
    ax = axes[0]
    ax.plot(at, [success[m].mean() for _, m in groups], "o-", color="tab:green", label="success")
    ax.plot(at, [failed[m].mean() for _, m in groups], "s--", color="tab:red", label="failed to run")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("rate")
    ax.legend(loc="best", fontsize="small")
    ax.set_title(f"{study.name}: {len(table)} samples against {field}", fontsize="medium")
    ok_rows = [row for row in table if row["status"] == "ok"]
    for ax, name in zip(axes[1:], metrics):
        _plot_metric(ax, field, name, ok_rows, at, labels)
    if labels is None:
        if parameter.log:
            axes[-1].set_xscale("log")
    else:
        axes[-1].set_xticks(at, labels)
        axes[-1].set_xlim(-0.5, len(labels) - 0.5)
    axes[-1].set_xlabel(field)
    write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=100))


def write_figures(out_dir, study, table):
    """One figure a swept field, into ``out_dir/figures``; returns their paths."""
    metrics = list(study.metrics) or list(dict.fromkeys(c.metric for c in study.success))
    written = []
    for p in study.parameters:
        path = Path(out_dir) / "figures" / f"{slug(p.field)}.png"
        plot_field(path, study, p, table, metrics)
        written.append(path)
    return written
