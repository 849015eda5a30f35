"""A friction grasp's run in numbers and in a figure: slip, utilization, squeeze (docs/friction_grasp.md).

From the station's per-pad outputs in the log (diagrams/station/pads.py:
``{arm}.pad_slip`` = (d_x, d_y, ψ, d_z, tilt), ``{arm}.friction_utilization``
= (N, u_t, u_τ, combined, cop_ratio)) and, when the controller logs it, the
squeeze it commanded (``squeeze.squeeze`` of systems/kawasaki/squeeze.py's
``SqueezeSource``: λ applied, the rule's λ, its bounds, the limiting pad):

- ``friction_summary``: per pad the largest slip, twist and tilt and the
  largest utilizations, each with its time, and over the pads the largest
  slip and utilization with the pad and the time; the squeeze's range; and
  the friction cones' prediction ``squeeze_predicted_n``;
- ``predicted_squeeze``: λ*, the least fixed squeeze that the friction cones
  allow along the desired motion (c = 1, no floor): the largest over the
  path of the combined bound of the squeeze rule for the true object's
  Newton–Euler wrench, F_o = Y_o(r^d, ṙ^d, r̈^d) σ_o (K 7 with the
  desired motion); for a static hold m g / (2 μ) per pair of pads;
- ``write_friction_figure``: ``friction_grasp.png``;
- ``slip_onsets`` and ``write_onset_figure``: from a squeeze study's rows
  (studies/friction_squeeze.yaml), per μ the largest squeeze that slipped
  and the least that held against the prediction λ*, and the figure of the
  slip against λ / λ* with the bound at 1.

The log's first sample precedes the plant's first step, whose sampled
contact results it reports (none: N = 0): the utilizations are taken from
the first step on.
"""

import numpy as np

from coopmanip.diagrams.station.desired_motion import make_reference, sample_times
from coopmanip.diagrams.station.pads import cone_rule

# The Kawasaki controller's squeeze log (diagrams/controllers/kawasaki/wiring.py).
SQUEEZE_LOG = "squeeze.squeeze"
FIGURE_NAME = "friction_grasp.png"
# Step (s) of the desired motion sampled for the prediction.
PREDICTION_STEP_S = 0.005


# The utilization columns (diagrams/station/pads.py) the summary reports.
_UTILIZATIONS = {"tangential": 1, "torsional": 2, "combined": 3}


def _largest(t, values):
    """(the largest value, its time)."""
    i = int(np.argmax(values))
    return float(values[i]), float(t[i])


def pad_summary(t, slip, t_use, use):
    """One pad's largest slip, twist, tilt (over ``t``, ``slip``) and
    utilizations (over ``t_use``, ``use``), each with its time."""
    out = {}
    distance = np.hypot(slip[:, 0], slip[:, 1])
    out["max_slip_m"], out["max_slip_time_s"] = _largest(t, distance)
    out["max_twist_rad"], out["max_twist_time_s"] = _largest(t, np.abs(slip[:, 2]))
    out["max_tilt_rad"], out["max_tilt_time_s"] = _largest(t, slip[:, 4])
    out["final_slip_m"], out["final_press_m"] = float(distance[-1]), float(slip[-1, 3])
    for key, column in _UTILIZATIONS.items():
        out[f"max_{key}_utilization"], out[f"max_{key}_time_s"] = _largest(t_use, use[:, column])
    out["max_cop_ratio"] = float(np.max(use[:, 4]))
    out["min_normal_force_n"], out["max_normal_force_n"] = float(use[:, 0].min()), float(use[:, 0].max())
    return out


def predicted_squeeze(scenario, model, *, step=PREDICTION_STEP_S):
    """λ* (N) of the module docstring, or None unless every arm has a pad."""
    if len(model.pads) != len(scenario.arms):
        return None
    task_space = model.task_space
    rule = cone_rule(scenario, model)
    gravity = -float(model.plant.gravity_field().gravity_vector()[2])
    sigma_o = task_space.object_parameters(scenario.object.mass, scenario.object.inertia_tensor())
    reference = make_reference(scenario)
    worst = 0.0
    for t in sample_times(scenario, step):
        r, rd, rdd = reference(t)
        motion = task_space.split_object_state(np.concatenate([r, rd]))
        F_o = task_space.object_regressor(motion.R, motion.omega, rd, rdd, gravity) @ sigma_o
        worst = max(worst, rule(motion.R, F_o)[0].combined)
    return float(worst)


def friction_summary(log, scenario, model):
    """The summary entries of a run with friction grasps (module docstring)."""
    t = log["time"]
    first = t >= model.plant.time_step() * (1 - 1e-9)
    pads = {name: pad_summary(t, log[f"{name}.pad_slip"], t[first], log[f"{name}.friction_utilization"][first])
            for name in model.pads}
    out = {}
    for key, value in (("slip", "max_slip_m"), ("twist", "max_twist_rad"), ("combined", "max_combined_utilization"),
                       ("tangential", "max_tangential_utilization")):
        pad = max(pads, key=lambda name: pads[name][value])
        out[value], out[f"max_{key}_pad"], out[f"max_{key}_time_s"] = \
            pads[pad][value], pad, pads[pad][f"max_{key}_time_s"]
    out["pads"] = pads
    if SQUEEZE_LOG in log:
        q = log[SQUEEZE_LOG][first]
        limiting = q[:, 6]
        out["squeeze"] = {
            "applied_min_n": float(q[:, 0].min()), "applied_max_n": float(q[:, 0].max()),
            "applied_mean_n": float(q[:, 0].mean()), "rule_max_n": float(q[:, 1].max()),
            "rule_max_time_s": float(t[first][np.argmax(q[:, 1])]),
            "floor_share": float(np.mean(limiting < 0)),
        }
    prediction = predicted_squeeze(scenario, model)
    if prediction is not None:
        out["squeeze_predicted_n"] = prediction
    return out


def write_friction_figure(path, log, scenario, model):
    """``friction_grasp.png``: per pad the slip and twist since the grasp
    closed, the utilizations with the squeeze's margin, and the normal force
    beside the squeeze commanded."""
    # matplotlib only when a figure is drawn (runs and sweeps that write none
    # do not pay for its import), through its object API (no display).
    from matplotlib.figure import Figure

    t = log["time"]
    first = t >= model.plant.time_step() * (1 - 1e-9)
    figure = Figure(figsize=(9.0, 10.0))
    axes = figure.subplots(4, 1, sharex=True)
    margin = scenario.controller.squeeze.margin if scenario.controller.squeeze.mode == "rule" else None
    for name in model.pads:
        slip = log[f"{name}.pad_slip"]
        use = log[f"{name}.friction_utilization"]
        axes[0].plot(t, 1e6 * np.hypot(slip[:, 0], slip[:, 1]), label=f"{name}: |slip|")
        axes[1].plot(t, 1e3 * slip[:, 2], label=f"{name}: twist ψ")
        axes[1].plot(t, 1e3 * slip[:, 4], ls=":", label=f"{name}: tilt")
        line, = axes[2].plot(t[first], use[first, 3], label=f"{name}: combined")
        axes[2].plot(t[first], use[first, 1], ls="--", color=line.get_color(), label=f"{name}: tangential u_t")
        axes[3].plot(t[first], use[first, 0], label=f"{name}: normal force N")
    if margin is not None:
        axes[2].axhline(margin, color="k", ls=":", lw=1, label=f"margin c = {margin:g}")
    axes[2].axhline(1.0, color="tab:red", lw=1, label="cone (slip)")
    if SQUEEZE_LOG in log:
        axes[3].plot(t[first], log[SQUEEZE_LOG][first, 0], "k--", lw=1, label="squeeze λ commanded")
    axes[0].set_ylabel("slip on the face [µm]")
    axes[1].set_ylabel("[mrad]")
    axes[2].set_ylabel("friction utilization")
    axes[3].set_ylabel("[N]")
    axes[3].set_xlabel("time [s]")
    axes[0].set_title(f"{scenario.name}: the pads on the object's faces since the grasp closed")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    figure.tight_layout()
    figure.savefig(path, dpi=110)


def friction_figures(scenario, model, log):
    """{file name: writer(path)} of a run with friction grasps (none without)."""
    if not model.pads:
        return {}
    return {FIGURE_NAME: lambda path: write_friction_figure(path, log, scenario, model)}


# The squeeze study's columns (studies/friction_squeeze.yaml's results.csv).
STUDY_MU = "object.friction.mu_dynamic"
STUDY_SQUEEZE = "controller.squeeze.value"
STUDY_SLIP = "friction_grasp.max_slip_m"
STUDY_PREDICTED = "friction_grasp.squeeze_predicted_n"


def slip_onsets(rows, *, max_slip=1e-3):
    """{mu: {"predicted_n", "slipped_n" (the largest squeeze whose slip
    exceeded ``max_slip``, or None), "held_n" (the least that did not, or
    None)}} of a squeeze study's rows (dicts of its columns)."""
    out = {}
    for row in rows:
        mu, squeeze, slip = float(row[STUDY_MU]), float(row[STUDY_SQUEEZE]), float(row[STUDY_SLIP])
        entry = out.setdefault(mu, {"predicted_n": float(row[STUDY_PREDICTED]), "slipped_n": None, "held_n": None})
        if slip > max_slip:
            entry["slipped_n"] = max(squeeze, entry["slipped_n"] or -np.inf)
        else:
            entry["held_n"] = min(squeeze, entry["held_n"] or np.inf)
    return dict(sorted(out.items()))


def write_onset_figure(path, rows, *, max_slip=1e-3):
    """The largest slip of every sample against its squeeze over the
    cone's λ*, one series per μ, the bound λ = λ* and the slip limit."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7.0, 4.5))
    ax = figure.subplots()
    for mu in sorted({float(row[STUDY_MU]) for row in rows}):
        mine = sorted((float(r[STUDY_SQUEEZE]) / float(r[STUDY_PREDICTED]), float(r[STUDY_SLIP]))
                      for r in rows if float(r[STUDY_MU]) == mu)
        ratio, slip = zip(*mine)
        ax.semilogy(ratio, slip, "o-", label=f"μ = {mu:g}")
    ax.axvline(1.0, color="tab:red", lw=1, label="predicted λ* = m g / (2 μ)")
    ax.axhline(max_slip, color="k", ls=":", lw=1, label=f"slip {max_slip * 1e3:g} mm")
    ax.set_xlabel("fixed squeeze λ / λ*")
    ax.set_ylabel("largest pad slip [m]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
