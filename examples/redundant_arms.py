"""The numbers of Kawasaki et al. on redundant arms (issue 18; README, docs/redundant_arms.md).

    python examples/redundant_arms.py [--duration S] [--json FILE] [--figure FILE]

Runs three shipped scenarios through ``run()`` (as ``coop simulate`` does,
nothing recorded) and prints one table:

- ``panda_kawasaki``: two Franka Pandas (n = 7 > m = 6) carry the 2 kg box
  around the spatial reference path, 3 revolutions, with the null-space
  damping K_n and the posture term nu = -k_nu grad Phi;
- the same without the null-space term (K_n = 0, k_nu = 0: the plain
  pseudo-inverse q'_r = J^+ r'_ir);
- ``mixed_ur5_panda_kawasaki``: a UR5 (square law) and a Panda.

Per run: the box's position and orientation RMS error per revolution, the
mass estimate against 2 kg, the largest grasp violation (micrometres), V's
largest growth between samples after the start-up against the growth that
sampling a non-increasing function explains (1/2 max |h^2 V''|), V's
null-space part 1/2 s_n^T H s_n at its largest as a share of V, and per
redundant arm the self-motion drift d(t) = |N(q) (q - q_bar)| (q_bar the
middle of the joint ranges) at its largest per revolution, how far d(t) is
from d(t - T) a revolution before (from the second revolution on: 0 for a
cyclic joint path), |q(kT) - q(0)| after each revolution k, and the least
joint margin.

``--figure`` draws d(t) of each Panda with and without the null-space term;
``--json`` writes the numbers.
"""

import argparse
import json
import sys

import numpy as np

from coopmanip.diagrams.controllers.kawasaki.self_motion_report import self_motion_drift
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run

QUIET = "{visualization: {record: false}}"
# Zeros spelled out: an overlay merges into the scenario's map, so {} would keep "all".
WITHOUT_NULL_SPACE = "{controller: {kawasaki: {null_space_damping: {all: [0, 0, 0, 0, 0, 0, 0]}, posture_gain: 0.0}}}"
RUNS = {
    "panda_kawasaki": ("panda_kawasaki", []),
    "panda_kawasaki, no null-space term": ("panda_kawasaki", [WITHOUT_NULL_SPACE]),
    "mixed_ur5_panda_kawasaki": ("mixed_ur5_panda_kawasaki", []),
}
# V is judged after the first wrist readings (docs/kawasaki.md, Theorem 1).
AFTER_STARTUP_S = 0.05


def numbers(log, summary, built):
    """The table's entries of one run."""
    t, V = log["time"], log["lyapunov.V"]
    after = V[np.searchsorted(t, AFTER_STARTUP_S):]
    out = {
        "complete": summary["complete"],
        "position_rms_per_revolution_mm": [1e3 * x for x in summary["object_position_error_rms_per_cycle_m"]],
        "orientation_rms_per_revolution_mrad": [1e3 * x for x in summary["object_orientation_error_rms_per_cycle_rad"]],
        "mass_estimate_kg": summary["object_mass_estimate_kg"],
        "grasp_violation_max_um": 1e6 * summary["max_grasp_violation_m"],
        "V_start_after_startup": float(after[0]),
        "V_end": float(V[-1]),
        "V_largest_growth": float(np.max(np.diff(after))),
        "V_growth_sampling_explains": float(0.5 * np.max(np.abs(np.diff(after, 2)))),
        "V_first_rise_beyond_sampling_s": None,
        "V_null_space_max_share": summary["lyapunov_null_space"]["max_share_of_V"],
        "arms": {},
    }
    rises = np.flatnonzero(np.diff(after) > out["V_growth_sampling_explains"])
    if len(rises):
        out["V_first_rise_beyond_sampling_s"] = float(t[np.searchsorted(t, AFTER_STARTUP_S) + rises[0] + 1])
    for arm, s in summary["self_motion"].items():
        out["arms"][arm] = {
            "drift_max_per_revolution_rad": s["drift_max_per_cycle_rad"],
            "return_per_revolution_rad": s["return_per_cycle_rad"],
            "drift_change_per_revolution_rad": s["drift_change_per_cycle_rad"],
            "least_joint_margin_rad": s["least_joint_margin_rad"],
            "least_margin_joint": s["least_margin_joint"],
            "drift": self_motion_drift(log, arm, built),
        }
    return out


def _fmt(values, scale=1.0, digits=3):
    return ", ".join(f"{scale * v:.{digits}g}" for v in values)


def print_table(results, out=sys.stdout):
    for label, r in results.items():
        print(f"\n## {label} ({'complete' if r['complete'] else 'STOPPED'})", file=out)
        print(f"  box position RMS per revolution:    {_fmt(r['position_rms_per_revolution_mm'])} mm", file=out)
        print(f"  box orientation RMS per revolution: {_fmt(r['orientation_rms_per_revolution_mrad'])} mrad",
              file=out)
        m = r["mass_estimate_kg"]
        print(f"  mass estimate: {m:.4f} kg ({100 * (m / 2.0 - 1):+.2f} % of 2 kg)", file=out)
        print(f"  grasp violation, largest: {r['grasp_violation_max_um']:.1f} um", file=out)
        print(f"  V: {r['V_start_after_startup']:.4g} after start-up -> {r['V_end']:.4g}; largest growth "
              f"{r['V_largest_growth']:.3g} against {r['V_growth_sampling_explains']:.3g} from sampling "
              f"(first beyond it at t = {r['V_first_rise_beyond_sampling_s']} s); "
              f"null-space part at most {100 * r['V_null_space_max_share']:.3g} % of V", file=out)
        for arm, a in r["arms"].items():
            print(f"  {arm}: drift |N(q - q_bar)| max per revolution {_fmt(a['drift_max_per_revolution_rad'])} rad; "
                  f"max |d(t) - d(t - T)| from revolution 2 {_fmt(a['drift_change_per_revolution_rad'])} rad; "
                  f"|q(kT) - q(0)| {_fmt(a['return_per_revolution_rad'])} rad; least joint margin "
                  f"{a['least_joint_margin_rad']:.3f} rad ({a['least_margin_joint']})", file=out)


def draw(results, logs, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), sharey=True)
    for ax, arm in zip(axes, ("arm_a", "arm_b"), strict=True):
        for label in ("panda_kawasaki", "panda_kawasaki, no null-space term"):
            ax.plot(logs[label], results[label]["arms"][arm]["drift"], label=label)
        ax.set_title(f"panda_kawasaki {arm}")
        ax.set_xlabel("t (s)")
        ax.grid(True)
    axes[0].set_ylabel("|N(q) (q - q_bar)| (rad)")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None, help="simulated s (default: the scenarios' 12 s)")
    parser.add_argument("--json", default=None, help="write the numbers here")
    parser.add_argument("--figure", default=None, help="draw the self-motion drift here (PNG)")
    args = parser.parse_args(argv)
    results, times = {}, {}
    for label, (name, texts) in RUNS.items():
        extra = [] if args.duration is None else [f"{{duration: {args.duration}}}"]
        log, summary, built = run(load_scenario(name=name, text=[QUIET, *texts, *extra]))
        results[label], times[label] = numbers(log, summary, built), log["time"]
        print(f"ran {label}", file=sys.stderr, flush=True)
    print_table(results)
    if args.figure:
        draw(results, times, args.figure)
    if args.json:
        for r in results.values():
            for a in r["arms"].values():
                a.pop("drift")
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
