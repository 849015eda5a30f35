"""The bench's targets and tables, from a bench.json dict."""

import math
import os
import platform
from importlib.metadata import PackageNotFoundError, version

import numpy as np

# The targets of the performance issue: (key, what, how it is compared, bound).
TARGETS = (
    ("kawasaki_ratio", "adaptive pipeline / plant alone", "<=", 2.0),
    ("choi_ratio", "Choi (closed chain) / plant alone", "<=", 2.0),
    ("analytic_configurations_per_s", "analytic stability check, configurations/s", ">=", 10000.0),
    ("linearize_ms_per_configuration", "Linearize stability check, ms/configuration", "<=", 100.0),
    ("kawasaki_real_time_factor", "kawasaki_experiment ({main:g} s) real-time factor", ">=", 3.0),
    ("workers_1_over_direct", "study on 1 worker / direct loop, wall", "<=", 1.1),
    ("direct_over_workers_2", "direct loop / study on 2 workers, wall", ">=", 1.8),
    ("spatial_kawasaki_ratio", "spatial adaptive pipeline / spatial plant alone", "<=", 3.0),
    ("spatial_choi_ratio", "spatial Choi (closed chain) / spatial plant alone", "<=", 3.0),
    ("spatial_run_wall_s", "spatial_kawasaki (12 s) wall time, s", "<=", 120.0),
    ("run_length_late_over_early", "{long:g} s run, last {short:g} s / first {short:g} s real-time factor (paired)",
     ">=", 0.97),
)



def _spatial_runs(what, runs):
    """The heading and table of one spatial pair's runs ({key: row})."""
    some = next(iter(runs.values()))
    lines = ["", (f"## Spatial: {what}, {1e3 / some['control_rate_hz']:g} ms, "
                  f"{some['simulated_s']:g} s simulated (median of {len(some['wall_s_runs'])})"), ""]
    return lines + _table(["run", "wall (s)", "real-time factor", "µs per tick", "× plant alone", "CPU (s)",
                           "× plant, CPU"], [
        [row["label"], f"{row['wall_s']:.2f}", f"{row['real_time_factor']:.2f}", f"{row['us_per_tick']:.0f}",
         f"{row['ratio_to_plant']:.2f}", f"{row['cpu_s']:.2f}", f"{row['cpu_ratio_to_plant']:.2f}"]
        for row in runs.values()])

def evaluate_targets(result):
    runs, stability = result["runs"], result["stability"]
    values = {
        "kawasaki_ratio": runs["kawasaki"].get("ratio_to_plant"),
        "choi_ratio": runs["choi"].get("ratio_to_plant"),
        "analytic_configurations_per_s": stability.get("analytic_configurations_per_s"),
        "linearize_ms_per_configuration": stability.get("linearize_ms_per_configuration"),
        "kawasaki_real_time_factor": runs["kawasaki"].get("real_time_factor"),
        "workers_1_over_direct": result.get("studies", {}).get("workers_1_over_direct"),
        "direct_over_workers_2": result.get("studies", {}).get("direct_over_workers_2"),
        "spatial_kawasaki_ratio": result.get("spatial", {}).get("runs", {}).get("spatial_kawasaki", {})
        .get("ratio_to_plant"),
        "spatial_choi_ratio": result.get("spatial", {}).get("runs", {}).get("spatial_choi", {})
        .get("ratio_to_plant"),
        "spatial_run_wall_s": _full_spatial_wall(result),
        "run_length_late_over_early": result.get("run_length", {}).get("late_over_early"),
    }
    # The labels name the durations this bench ran.
    short_s, long_s = result.get("options", {}).get("long_run_durations") or (15.0, 120.0)
    main_s = runs["kawasaki"].get("simulated_s", 15.0)
    targets = []
    for key, what, relation, bound in TARGETS:
        what = what.format(short=short_s, long=long_s, main=main_s)
        value = values[key]
        met = None if value is None else (value <= bound if relation == "<=" else value >= bound)
        targets.append({"key": key, "what": what, "target": f"{relation} {bound:g}", "value": value,
                        "met": met})
    return targets


def _full_spatial_wall(result):
    """The whole spatial run's wall time, scaled to its 12 s if shorter."""
    run = result.get("spatial", {}).get("whole_run")
    if not run:
        return None
    return run["wall_s"] * 12.0 / run["simulated_s"]


def machine():
    try:
        drake = version("drake")
    except PackageNotFoundError:
        drake = "?"
    return {
        "cores": len(os.sched_getaffinity(0)),
        "load_average_start": os.getloadavg(),
        "python": platform.python_version(),
        "drake": drake,
        "numpy": np.__version__,
        "platform": platform.platform(),
    }



def _table(header, rows, align=None):
    """A Markdown table; ``align`` one of "l", "r" per column (default: the
    first left, the others right)."""
    align = align or "l" + "r" * (len(header) - 1)
    rule = ["---" if a == "l" else "---:" for a in align]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(rule) + " |"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines


def format_report(result):
    """The tables ``coop bench`` prints (Markdown)."""
    m = result["machine"]
    end_load = m.get("load_average_end", [math.nan])[0]
    lines = [(f"machine: {m['cores']} cores, Python {m['python']}, drake {m['drake']}, numpy {m['numpy']}; "
              f"load average {m['load_average_start'][0]:.2f} at start, {end_load:.2f} at the end")]
    runs = result["runs"]
    some = next(r for r in runs.values() if r.get("available"))
    lines += ["", (f"## kawasaki_experiment, {some['arms']} arms, {1e3 / some['control_rate_hz']:g} ms, "
                   f"{some['simulated_s']:g} s simulated (median of {len(some['wall_s_runs'])})"), ""]
    rows = []
    for row in runs.values():
        if not row.get("available"):
            rows.append([row["label"], f"not available: {row['reason']}", "", "", "", "", ""])
            continue
        rows.append([row["label"], f"{row['wall_s']:.2f}", f"{row['real_time_factor']:.2f}",
                     f"{row['us_per_tick']:.0f}", f"{row['ratio_to_plant']:.2f}", f"{row['cpu_s']:.2f}",
                     f"{row['cpu_ratio_to_plant']:.2f}"])
    lines += _table(["run", "wall (s)", "real-time factor", "µs per tick", "× plant alone", "CPU (s)",
                     "× plant, CPU"], rows)
    lines += ["", "## Per-tick cost of every Python system (profiled µs per tick; callbacks per tick)", ""]
    for row in runs.values():
        if "profile" not in row:
            continue
        p = row["profile"]
        lines += [f"{row['label']}: profiled total {p['total_us_per_tick']:.0f} µs per tick", ""]
        calls = p["callbacks_per_tick"]
        lines += _table(["system", "µs per tick", "callbacks per tick"], [
            [name, f"{us:.1f}", f"{calls[name]:.0f}" if name in calls else ""]
            for name, us in p["us_per_tick"].items()
        ])
        lines.append("")
    functions = result.get("kawasaki_functions") or []
    if functions:
        lines += ["Kawasaki adaptive, top functions by own time (cProfile, µs per tick):", ""]
        lines += _table(["function", "calls per tick", "own µs", "cumulative µs"], [
            [f"`{r['function']}`", f"{r['calls_per_tick']:.1f}", f"{r['own_us_per_tick']:.1f}",
             f"{r['cumulative_us_per_tick']:.1f}"]
            for r in functions
        ])
        lines.append("")
    options = result["options"]
    for axis, title, unit in (("arms", "number of arms", "arms"), ("rate", "control rate", "Hz")):
        table = result["scaling"][axis]
        if not table:
            continue
        lines += [(f"## Scaling with the {title} ({options['scaling_duration']:g} s simulated, "
                   f"median of {options['scaling_repeats']})"), ""]
        lines += _table(
            [unit, "plant µs/tick", "plant real-time factor", "adaptive µs/tick", "adaptive real-time factor",
             "× plant", "× plant, CPU"],
            [[r[axis], f"{r['plant_us_per_tick']:.0f}", f"{r['plant_real_time_factor']:.2f}",
              f"{r['kawasaki_us_per_tick']:.0f}", f"{r['kawasaki_real_time_factor']:.2f}",
              f"{r['ratio']:.2f}", f"{r['cpu_ratio']:.2f}"] for r in table],
            align="r" * 7,
        )
        lines.append("")
    s = result["stability"]
    lines += ["## Stability analysis throughput", ""]
    if s.get("available"):
        cpu = (f"; {s['analytic_configurations_per_cpu_s']:.0f} per CPU second, fastest of "
               f"{s['analytic_repeats']}" if "analytic_cpu_s" in s else "")
        lines.append(f"- analytic check: {s['analytic_configurations_per_s']:.0f} configurations/s "
                     f"({s['analytic_configurations']} grid poses, {s['analytic_reachable']} reachable, "
                     f"in {s['analytic_s']:.3f} s{cpu})")
        lines.append(f"- Drake check: {s['linearize_ms_per_configuration']:.0f} ms per configuration "
                     f"(median of {s['linearize_configurations']}; of which the Linearize call "
                     f"{s['linearize_call_ms']:.0f} ms)")
    else:
        lines.append(f"not available: {s['reason']}")
    spatial = result.get("spatial")
    if spatial:
        lines += _spatial_runs("two UR5s and the box", spatial["runs"])
        panda = spatial.get("panda_runs")
        if panda:
            lines += _spatial_runs("two Pandas (7 joints) and the box", panda)
        lines += ["", "Regressor Y_q(q, v, v_r, a_r), one call:", ""]
        lines += _table(["arm model", "joints", "parameters", "µs per call"], [
            [f"`{model}`", r["joints"], r["parameters"], f"{r['us_per_call']:.1f}"]
            for model, r in spatial["regressor"].items()], align="lrrr")
        w = spatial["whole_run"]
        lines += ["", (f"Whole spatial_kawasaki run through simulate(): {w['simulated_s']:g} s simulated in "
                       f"{w['wall_s']:.1f} s wall (real-time factor {w['real_time_factor']:.2f}, build and "
                       f"metrics included)")]
    grasp = result.get("grasp")
    if grasp:
        some = next(iter(grasp["runs"].values()))
        lines += ["", (f"## The plant with each grasp: spatial_hold's station, torques frozen, "
                       f"{some['simulated_s']:g} s simulated (median of {len(some['wall_s_runs'])})"), ""]
        lines += _table(["grasp", "µs per tick", "× weld", "CPU (s)", "× weld, CPU"], [
            [row["label"], f"{row['us_per_tick']:.0f}", f"{row['ratio_to_plant']:.2f}", f"{row['cpu_s']:.2f}",
             f"{row['cpu_ratio_to_plant']:.2f}"] for row in grasp["runs"].values()])
    studies = result.get("studies")
    if studies:
        lines += ["", (f"## Study throughput ({studies['samples']} samples of kawasaki_experiment, "
                       f"{studies['simulated_s_per_sample']:g} s each; load average "
                       f"{studies['load_average_start'][0]:.1f} at the start)"), ""]
        lines += _table(["run", "wall s/sample", "samples/hour"], [
            [label, f"{studies[key]['wall_s_per_sample']:.2f}", f"{studies[key]['samples_per_hour']:.0f}"]
            for key, label in (("direct", "direct, one process"), ("workers_1", "coop sweep, 1 worker"),
                               ("workers_2", "coop sweep, 2 workers"))
        ], align="lrr")
    long_run = result.get("run_length")
    if long_run:
        short, long, again = long_run["short"], long_run["long"], long_run["short_again"]
        lines += ["", (f"## Long run: {long['simulated_s']:g} s of kawasaki_experiment, a fresh "
                       f"{short['simulated_s']:g} s run beside its first and its last {short['simulated_s']:g} s "
                       "(the run loop, log streamed)"), ""]
        lines += _table(["run", "logged every", "wall (s)", "real-time factor", "CPU (s)", "per CPU second"], [
            [label, f"{1e3 * r['log_period_s']:g} ms", f"{r['wall_s']:.1f}", f"{r['real_time_factor']:.3f}",
             f"{r['cpu_s']:.1f}", f"{r['cpu_real_time_factor']:.3f}"]
            for label, r in ((f"{short['simulated_s']:g} s, beside the first window", short),
                             (f"{long['simulated_s']:g} s", long),
                             (f"{again['simulated_s']:g} s, beside the last window", again))], align="lrrrrr")
        lines += ["", (f"long run's CPU time over the fresh run's beside it: {long_run['paired_start']:.3f} "
                       f"(first window), {long_run['paired_end']:.3f} (last window); real-time factor of its last "
                       f"window over its first, so measured: {long_run['late_over_early']:.3f}. Whole runs, "
                       f"long / mean of the short: {long_run['real_time_factor_ratio']:.3f} (wall), "
                       f"{long_run['cpu_real_time_factor_ratio']:.3f} (CPU). Load average "
                       f"{short['load_average']:.1f}, {again['load_average']:.1f}, {long['load_average']:.1f} "
                       "at the windows' and the long run's ends")]
    lines += ["", "## Targets", ""]
    lines += _table(["target", "bound", "measured", "met"], [
        [t["what"], t["target"], "n/a" if t["value"] is None else f"{t['value']:.4g}",
         "n/a" if t["met"] is None else ("yes" if t["met"] else "NO")]
        for t in result["targets"]
    ], align="lrrl")
    return "\n".join(lines)


