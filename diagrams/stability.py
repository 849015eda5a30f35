"""Stability of Choi's scheme (C 9-23, SPEC §5): analysis and ``coop stability``.

At each configuration (an object pose, the arms by inverse kinematics, at
rest) and for each chain the scenario's mode uses (closed, open, or both for
"switch"):

(a) decoupling residuals: the Frobenius norms of the blocks C 10 (and C 12)
    ask to vanish, of P K_1 + R and P K_2 at the configuration;
(b) ``eigenvalues_analytic``: the closed loop linearized about the rest
    configuration, restricted to the constraint manifold. At rest R = 0 and
    the r_ij terms of k_12, k_21 vanish, and P (C_hat - C) = 0 at every state
    (``systems.choi_controller``), so the linearization is
    x'' = -P K_1 x' - P K_2 x. With x = N z, N = [A_1^{-1}; A_2^{-1}; I]
    (alpha_x N = 0, z the object pose error) and range(P) in range(N):
    z'' + D_r z' + K_r z = 0 with K_r = N^+ P K_2 N, D_r = N^+ P K_1 N; the
    eigenvalues are those of [[0, I], [-K_r, -D_r]] (2n). Open chain:
    x = (q_1, q_2), K_r = M^{-1} K_2, D_r = M^{-1} K_1 (4n);
(c) ``eigenvalues_drake``: ``Linearize`` of the discrete loop
    (``diagrams.choi.MakeLinearizationDiagram``: SAP plant with the weld
    constraints, controller, settled at the configuration), each discrete
    eigenvalue z mapped to log(z)/h; the slow ones (as many as (b) has,
    smallest |log z / h|) are matched one to one to (b), the others are the
    compliant weld's fast modes, listed apart (open chain: the arms' states
    only; the locked object's are ``fixture``). Linearize's matrix is
    checked against central differences of the same discrete update
    (``linearize_vs_finite_difference``);
(d) ``lyapunov``: C 13-23 as corrected by SPEC §5, on the reduced loop of
    (b): K_d = diag(D_r), K_p = diag(K_r) (the diagonal entries), Q the rest,
    so ||Q|| <= lambda_2 (||z|| + ||z'||) with
    lambda_2 = max(||K_r - K_p||_2, ||D_r - K_d||_2); lambda_d, lambda_p the
    least diagonal entries of K_d, K_p, lambda_3 = max(2, max diag K_d),
    Lambda_2 = lambda_d min(lambda_p, 1) / (2 lambda_3), certified iff
    lambda_d > 0, lambda_p > 0 and lambda_2 < Lambda_2. The units are SI
    (m and rad in z), and the split is coordinate dependent: the condition
    is a sufficient one in these coordinates. ``lyapunov_3n`` is the same
    test on the paper's 3n x 3n matrices of C 9, unrestricted;
(e) ``verdict`` from (b): "asymptotically_stable" (every real part < 0),
    "marginally_stable" (none > 0, some = 0: |Re| < MARGINAL_FLOOR =
    0.01 1/s, so the error does not decay; with repeated zeros it can drift),
    "unstable"; and ``max_real_part``. ``verdict_drake`` is the same test
    on the slow Drake modes.

``analyze`` does it at one pose, along the scenario's desired object path
or over a grid of object poses; ``write_report`` writes ``stability.json``
and ``stability.png``; ``simulate_perturbed`` runs the closed loop from a
perturbed start (item 5 of the issue).
"""

import argparse
import copy
import itertools
import math
import time
from pathlib import Path

import numpy as np
from pydrake.systems.framework import InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize

from coopmanip.diagrams.choi import MakeChainModel, MakeLinearizationDiagram, choi_configuration
from coopmanip.diagrams.errors import ScenarioError
from coopmanip.systems import closed_chain as cc
from coopmanip.systems.choi_controller import ChoiGains, closed_loop_matrices, decoupling_residuals, gain_matrices

# |Re(lambda)| below max(MARGINAL_FLOOR, MARGINAL_TOLERANCE * max |lambda|)
# counts as zero. The floor (1/s: a time constant over 100 s, longer than any
# run here) covers the square-root sensitivity of repeated zero eigenvalues:
# with the object gains zero, K_r is ~1e-12 (rounding) and its eigenvalues
# ~1e-6; Drake's, with the compliant welds, ~1e-3.
MARGINAL_TOLERANCE = 1e-6
MARGINAL_FLOOR = 1e-2
# Default grid: 10 x 10 object positions, +- 40 mm about the start, theta fixed.
DEFAULT_GRID = (10, 10)
DEFAULT_EXTENT = (0.04, 0.04)
DEFAULT_SAMPLES = 24


def chains_of(scenario):
    """The chains a scenario's mode uses: ["closed"], ["open"] or both."""
    mode = scenario.controller.choi.mode
    return {"closed": ["closed"], "open": ["open"], "switch": ["open", "closed"]}[mode]


# --- (b) and (d): the reduced closed loop ------------------------------------------


def reduced_closed_loop(terms, K1, K2, layout=None):
    """(K_r, D_r, leak) of the loop linearized at rest (module docstring).

    ``leak`` is ||(I - N N^+) P K N|| / ||P K N||: how far the closed-loop
    matrices leave the manifold (rounding level if range(P) is in null(alpha_x)).
    """
    A1, A2 = closed_loop_matrices(terms, K1, K2)
    if not terms.closed:
        return A2, A1, 0.0
    N = cc.manifold_basis(layout, terms.x, J=terms.J, p=terms.p_oc)
    N_pinv = np.linalg.pinv(N)
    KN, DN = A2 @ N, A1 @ N
    leak = max(
        np.linalg.norm(KN - N @ (N_pinv @ KN)) / max(np.linalg.norm(KN), 1e-300),
        np.linalg.norm(DN - N @ (N_pinv @ DN)) / max(np.linalg.norm(DN), 1e-300),
    )
    return N_pinv @ KN, N_pinv @ DN, float(leak)


def second_order_eigenvalues(K, D):
    """Eigenvalues of [[0, I], [-K, -D]] (z'' + D z' + K z = 0)."""
    m = K.shape[0]
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-K, -D]])
    return np.linalg.eigvals(A)


def lyapunov_condition(K, D):
    """SPEC §5's corrected C 13-23 sufficient condition for z'' + D z' + K z = 0.

    Returns:
        {"lambda_d", "lambda_p", "lambda_3", "lambda_2", "Lambda_2",
        "certified"} (floats and a bool).
    """
    kd, kp = np.diag(D).real, np.diag(K).real
    lam_d, lam_p = float(kd.min()), float(kp.min())
    lam_3 = float(max(2.0, kd.max()))
    lam_2 = float(max(np.linalg.norm(K - np.diag(kp), 2), np.linalg.norm(D - np.diag(kd), 2)))
    Lambda_2 = lam_d * min(lam_p, 1.0) / (2.0 * lam_3)
    certified = bool(lam_d > 0 and lam_p > 0 and lam_2 < Lambda_2)
    return {"lambda_d": lam_d, "lambda_p": lam_p, "lambda_3": lam_3, "lambda_2": lam_2,
            "Lambda_2": float(Lambda_2), "certified": certified}


def verdict_of(eigenvalues):
    """(verdict, max_real_part) of continuous-time eigenvalues."""
    eigenvalues = np.asarray(eigenvalues)
    max_real = float(eigenvalues.real.max())
    tol = max(MARGINAL_FLOOR, MARGINAL_TOLERANCE * float(np.abs(eigenvalues).max()))
    if max_real > tol:
        return "unstable", max_real
    if max_real < -tol:
        return "asymptotically_stable", max_real
    return "marginally_stable", max_real


# --- (c): Drake -----------------------------------------------------------------


def _match(analytic, drake):
    """Pairs each analytic eigenvalue with one Drake eigenvalue (a one-to-one
    assignment minimizing the total distance); returns the Drake ones in
    the analytic order."""
    analytic, drake = list(analytic), list(drake)
    m = len(analytic)
    if m <= 7:
        best = min(itertools.permutations(range(m)),
                   key=lambda perm: sum(abs(analytic[i] - drake[j]) for i, j in enumerate(perm)))
        return np.array([drake[j] for j in best])
    left = list(range(len(drake)))
    out = []
    for a in analytic:
        j = min(left, key=lambda k: abs(a - drake[k]))
        left.remove(j)
        out.append(drake[j])
    return np.array(out)


def drake_eigenvalues(lin, analytic):
    """Linearizes ``lin`` (a LinearizationDiagram) and maps its modes.

    Returns:
        {"slow": [...] matched to ``analytic``, "fast": [...] (the compliant
        weld), "fixture": [...] (open chain: the locked object),
        "relative_error": per matched pair |l_D - l_A| / |l_A|,
        "max_relative_error", "separation": min |fast| / max |slow|,
        "max_real_part" of the slow modes, "linearize_s"} with eigenvalues
        as log(z)/h (complex numbers).
    """
    start = time.perf_counter()
    linear = Linearize(lin.diagram, lin.context, InputPortSelection.kNoInput,
                       OutputPortSelection.kNoOutput, equilibrium_check_tolerance=math.inf)
    elapsed = time.perf_counter() - start
    A = linear.A()
    A_fd = finite_difference_update_jacobian(lin)
    h = lin.time_step
    keep = lin.state_indices()
    rest = np.setdiff1d(np.arange(A.shape[0]), keep)

    def cont(z):
        z = np.asarray(z, dtype=complex)
        with np.errstate(divide="ignore"):
            return np.log(z) / h

    lam = cont(np.linalg.eigvals(A[np.ix_(keep, keep)]))
    order = np.argsort(np.abs(lam))
    m = len(analytic)
    slow, fast = lam[order[:m]], lam[order[m:]]
    slow = _match(analytic, slow)
    analytic = np.asarray(analytic)
    absolute = np.abs(slow - analytic)
    scale = np.maximum(np.abs(analytic), MARGINAL_FLOOR)
    rel = absolute / scale
    fixture = cont(np.linalg.eigvals(A[np.ix_(rest, rest)])) if len(rest) else np.array([])
    coupling = float(np.abs(A[np.ix_(keep, rest)]).max()) if len(rest) else 0.0
    finite_fast = np.abs(fast[np.isfinite(fast)])
    return {
        "slow": slow,
        "fast": fast,
        "fixture": fixture,
        "relative_error": rel,
        "max_relative_error": float(rel.max()),
        "max_absolute_error": float(absolute.max()),
        "separation": float(finite_fast.min() / np.abs(slow).max()) if len(finite_fast) else math.inf,
        "max_real_part": float(slow.real.max()),
        "fast_max_real_part": float(fast.real[np.isfinite(fast.real)].max()) if len(fast) else -math.inf,
        "fixture_coupling": coupling,
        "linearize_s": elapsed,
        # max |A - A_fd| / max |A_fd|: Linearize against central differences
        # of the same discrete update (a check of the AutoDiffXd gradient).
        "linearize_vs_finite_difference": float(np.abs(A - A_fd).max() / np.abs(A_fd).max()),
    }


def finite_difference_update_jacobian(lin, eps=1e-7):
    """d x[n+1] / d x[n] of the diagram's discrete update by central
    differences (double), at ``lin.context``."""
    x0 = lin.context.get_discrete_state_vector().CopyToVector()
    context = lin.context.Clone()
    columns = []
    for k in range(len(x0)):
        f = []
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[k] += sign * eps
            context.SetDiscreteState(x)
            f.append(lin.diagram.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).CopyToVector())
        columns.append((f[0] - f[1]) / (2 * eps))
    return np.column_stack(columns)


# --- the analysis ----------------------------------------------------------------


class Analyzer:
    """The analysis of one scenario at many configurations.

    Keeps one model plant and context (``MakeChainModel``) for the analytic
    part; the Drake part builds ``MakeLinearizationDiagram`` per pose.
    """

    def __init__(self, scenario):
        if scenario.controller.type != "choi":
            raise ScenarioError("controller.type", scenario.controller.type,
                                "the stability analysis is of the 'choi' controller")
        self.scenario = scenario
        self.chain = MakeChainModel(scenario)
        self.context = self.chain.plant.CreateDefaultContext()
        self.gains = ChoiGains.from_config(scenario.controller.choi)

    @property
    def layout(self):
        return self.chain.layout

    def terms_at(self, pose, closed):
        """ChainTerms at rest at the object pose (ScenarioError if unreachable)."""
        x = choi_configuration(self.scenario, self.layout, pose)
        cc.set_choi_state(self.chain.plant, self.context, self.layout, x, np.zeros(9))
        return cc.chain_terms(self.chain.plant, self.context, self.layout, closed=closed)

    def analytic(self, pose, closed):
        """(a), (b), (d), (e) at one pose; a dict (numpy values)."""
        terms = self.terms_at(pose, closed)
        K1, K2 = gain_matrices(terms, self.gains)
        residuals = decoupling_residuals(terms, K1, K2)
        Kr, Dr, leak = reduced_closed_loop(terms, K1, K2, self.layout)
        eig = second_order_eigenvalues(Kr, Dr)
        eig = eig[np.lexsort((eig.imag, eig.real))]
        verdict, max_real = verdict_of(eig)
        A1, A2 = closed_loop_matrices(terms, K1, K2)
        return {
            "chain": "closed" if closed else "open",
            "decoupling": self.gains.decoupling,
            "pose": [float(v) for v in pose],
            "reachable": True,
            "configuration": terms.x.tolist(),
            "residuals": residuals,
            "manifold_leak": leak,
            "K_r": Kr,
            "D_r": Dr,
            "eigenvalues_analytic": eig,
            "lyapunov": lyapunov_condition(Kr, Dr),
            "lyapunov_3n": lyapunov_condition(A2, A1),
            "verdict": verdict,
            "max_real_part": max_real,
        }

    def analyze_pose(self, pose, closed, *, drake=True):
        """Everything at one pose; unreachable poses give reachable = False."""
        try:
            result = self.analytic(pose, closed)
        except ScenarioError as e:
            return {"chain": "closed" if closed else "open", "pose": [float(v) for v in pose],
                    "reachable": False, "why": str(e)}
        if drake:
            lin = MakeLinearizationDiagram(self.scenario, pose, closed=closed)
            d = drake_eigenvalues(lin, result["eigenvalues_analytic"])
            result["eigenvalues_drake"] = d
            result["verdict_drake"] = verdict_of(d["slow"])[0]
        return result


def trajectory_poses(scenario, samples=DEFAULT_SAMPLES):
    """Object poses along the desired path: one revolution of the circle,
    the carry of the mode switch, or the start alone (hold)."""
    r0 = np.asarray(scenario.object.initial_pose, dtype=float)
    if scenario.controller.choi.mode == "switch":
        goal = np.asarray(scenario.controller.choi.schedule.goal_pose, dtype=float)
        return [r0 + s * (goal - r0) for s in np.linspace(0.0, 1.0, samples)]
    t = scenario.trajectory
    if t.type == "circle" and t.radius > 0:
        return [r0 + t.radius * np.array([math.cos(phi) - 1.0, math.sin(phi), 0.0])
                for phi in np.linspace(0.0, 2 * math.pi, samples, endpoint=False)]
    return [r0]


def grid_poses(scenario, shape=DEFAULT_GRID, extent=DEFAULT_EXTENT):
    """(xs, zs, poses) of an nx x nz grid of object positions about the start
    (theta at the start's), poses in row-major order over (z, x)."""
    r0 = np.asarray(scenario.object.initial_pose, dtype=float)
    xs = r0[0] + np.linspace(-extent[0], extent[0], shape[0])
    zs = r0[1] + np.linspace(-extent[1], extent[1], shape[1])
    poses = [np.array([x, z, r0[2]]) for z in zs for x in xs]
    return xs, zs, poses


def analyze(scenario, *, at="pose", pose=None, samples=DEFAULT_SAMPLES, grid=DEFAULT_GRID,
            extent=DEFAULT_EXTENT, drake=None, chains=None):
    """The stability report of ``scenario`` (a JSON-ready dict).

    Args:
        at: "pose" (``pose``, default the start), "trajectory" (``samples``
            poses along the desired path) or "grid" (``grid`` = (nx, nz)
            positions within +-``extent`` m of the start).
        drake: also linearize the Drake diagram at every pose (default: yes
            for "pose" and "trajectory", no for "grid").
        chains: the chains to analyse (default: those of the mode).
    """
    if at not in ("pose", "trajectory", "grid"):
        raise ScenarioError("at", at, "must be 'pose', 'trajectory' or 'grid'")
    analyzer = Analyzer(scenario)
    chains = chains or chains_of(scenario)
    drake = (at != "grid") if drake is None else drake
    start = time.perf_counter()
    grid_axes = None
    if at == "pose":
        poses = [np.asarray(scenario.object.initial_pose if pose is None else pose, dtype=float)]
        if len(poses[0]) != 3:
            raise ScenarioError("pose", list(poses[0]), "must be (x, z, theta)")
    elif at == "trajectory":
        poses = trajectory_poses(scenario, samples)
    else:
        xs, zs, poses = grid_poses(scenario, grid, extent)
        grid_axes = (xs, zs)
    if at == "pose":
        # A single pose must be reachable: that is bad input, not a finding.
        choi_configuration(scenario, analyzer.layout, poses[0])
    results = [analyzer.analyze_pose(p, chain == "closed", drake=drake) for chain in chains for p in poses]
    elapsed = time.perf_counter() - start
    report = {
        "scenario": scenario.name,
        "at": at,
        "controller": {
            "decoupling": scenario.controller.choi.decoupling,
            "mode": scenario.controller.choi.mode,
            "arm_damping": list(scenario.controller.choi.arm_damping),
            "arm_stiffness": list(scenario.controller.choi.arm_stiffness),
            "object_damping": list(scenario.controller.choi.object_damping),
            "object_stiffness": list(scenario.controller.choi.object_stiffness),
        },
        "time_step": scenario.plant.time_step,
        "chains": chains,
        "elapsed_s": elapsed,
        "results": results,
        "summary": summarize(results),
    }
    if grid_axes is not None:
        report["grid"] = grid_maps(results, chains, *grid_axes)
    return report


def summarize(results):
    """Counts and extremes over the reachable results, per chain."""
    out = {}
    for chain in sorted({r["chain"] for r in results}):
        rs = [r for r in results if r["chain"] == chain and r["reachable"]]
        entry = {"poses": len([r for r in results if r["chain"] == chain]), "reachable": len(rs)}
        if rs:
            mr = [r["max_real_part"] for r in rs]
            entry.update({
                "verdicts": {v: sum(r["verdict"] == v for r in rs) for v in sorted({r["verdict"] for r in rs})},
                "certified": sum(r["lyapunov"]["certified"] for r in rs),
                "certified_3n": sum(r["lyapunov_3n"]["certified"] for r in rs),
                "max_real_part_range": [min(mr), max(mr)],
                "max_relative_residual": max(
                    max(v for k, v in r["residuals"].items() if k != "scale" and _imposed(k, r))
                    / r["residuals"]["scale"] for r in rs
                ),
            })
            with_drake = [r for r in rs if "eigenvalues_drake" in r]
            if with_drake:
                entry["max_drake_relative_error"] = max(r["eigenvalues_drake"]["max_relative_error"]
                                                        for r in with_drake)
                entry["min_separation"] = min(r["eigenvalues_drake"]["separation"] for r in with_drake)
                entry["verdicts_agree"] = all(r["verdict"] == r["verdict_drake"] for r in with_drake)
        out[chain] = entry
    return out


_IMPOSED = {
    "arm_arm": ("K1_12", "K1_21", "K2_12", "K2_21"),
    "arm_object": ("K1_13", "K1_31", "K2_13", "K2_31"),
}


def _imposed(key, result, decoupling=None):
    """Whether residual ``key`` is one the gains make vanish (C 10 or C 12)."""
    if result["chain"] == "open":
        return True
    decoupling = decoupling or result.get("decoupling", "arm_arm")
    return key in _IMPOSED[decoupling]


def grid_maps(results, chains, xs, zs):
    """Per chain, max_real_part and certified as nz x nx maps (None where
    unreachable)."""
    out = {"x": xs.tolist(), "z": zs.tolist()}
    for chain in chains:
        rs = [r for r in results if r["chain"] == chain]
        shape = (len(zs), len(xs))
        mr = [r["max_real_part"] if r["reachable"] else None for r in rs]
        ce = [r["lyapunov"]["certified"] if r["reachable"] else None for r in rs]
        out[chain] = {
            "max_real_part": np.array(mr, dtype=object).reshape(shape).tolist(),
            "certified": np.array(ce, dtype=object).reshape(shape).tolist(),
        }
    return out


# --- output -------------------------------------------------------------------


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (complex, np.complexfloating)):
        return [_jsonable(float(value.real)), _jsonable(float(value.imag))]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def table(report):
    """The printed table: one line per configuration (grids: the summary)."""
    lines = []
    if report["at"] == "grid":
        for chain, s in report["summary"].items():
            lines.append(f"{chain}: {s['reachable']}/{s['poses']} poses reachable; verdicts {s.get('verdicts')}; "
                         f"certified {s.get('certified')}; max real part in "
                         f"{_fmt_range(s.get('max_real_part_range'))}")
        lines.append(f"({report['elapsed_s']:.2f} s)")
        return "\n".join(lines)
    head = (f"{'chain':6} {'x':>7} {'z':>7} {'theta':>6}  {'max Re (C)':>10} {'max Re (D)':>10} "
            f"{'rel.err':>8} {'resid':>8} {'lam_2':>8} {'Lam_2':>8} {'cert':>5}  verdict")
    lines.append(head)
    for r in report["results"]:
        x, z, th = r["pose"]
        if not r["reachable"]:
            lines.append(f"{r['chain']:6} {x:7.4f} {z:7.4f} {th:6.3f}  unreachable")
            continue
        d = r.get("eigenvalues_drake")
        res = max(v for k, v in r["residuals"].items() if k != "scale" and _imposed(k, r, report["controller"]["decoupling"]))
        res /= r["residuals"]["scale"]
        ly = r["lyapunov"]
        lines.append(
            f"{r['chain']:6} {x:7.4f} {z:7.4f} {th:6.3f}  {r['max_real_part']:10.4f} "
            f"{(d['max_real_part'] if d else float('nan')):10.4f} "
            f"{(d['max_relative_error'] if d else float('nan')):8.1e} {res:8.1e} "
            f"{ly['lambda_2']:8.3g} {ly['Lambda_2']:8.3g} {str(ly['certified'])[0]:>5}  {r['verdict']}"
        )
    lines.append(f"({report['elapsed_s']:.2f} s)")
    return "\n".join(lines)


def _fmt_range(r):
    return "-" if not r else f"[{r[0]:.4g}, {r[1]:.4g}]"


def figure_writer(report):
    """A writer of ``stability.png`` for the report."""

    def write(path):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        chains = report["chains"]
        if report["at"] == "grid":
            g = report["grid"]
            fig, axes = plt.subplots(len(chains), 2, figsize=(10, 4.2 * len(chains)), squeeze=False)
            xs, zs = 1e3 * np.array(g["x"]), 1e3 * np.array(g["z"])
            for row, chain in zip(axes, chains):
                mr = np.array([[np.nan if v is None else v for v in line] for line in g[chain]["max_real_part"]])
                ce = np.array([[np.nan if v is None else float(v) for v in line] for line in g[chain]["certified"]])
                im = row[0].pcolormesh(xs, zs, mr, shading="nearest", cmap="viridis")
                fig.colorbar(im, ax=row[0], label="max Re(lambda) (1/s)")
                row[0].set_title(f"{chain} chain: max real part (analytic)")
                im = row[1].pcolormesh(xs, zs, ce, shading="nearest", cmap="RdYlGn", vmin=0, vmax=1)
                fig.colorbar(im, ax=row[1], ticks=[0, 1], label="certified (C 13-23)")
                row[1].set_title(f"{chain} chain: Lyapunov condition certified")
                for ax in row:
                    ax.set_xlabel("object x (mm)")
                    ax.set_ylabel("object z (mm)")
                    ax.set_aspect("equal")
        else:
            rs = [r for r in report["results"] if r["reachable"]]
            fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
            for chain, marker in zip(chains, ("o", "s")):
                for k, r in enumerate(x for x in rs if x["chain"] == chain):
                    a = np.asarray(r["eigenvalues_analytic"])
                    axes[0].plot(a.real, a.imag, marker, mfc="none", color="C0",
                                 label=f"{chain}: analytic" if k == 0 else None)
                    if "eigenvalues_drake" in r:
                        d = np.asarray(r["eigenvalues_drake"]["slow"])
                        axes[0].plot(d.real, d.imag, "x", color="C3",
                                     label=f"{chain}: Drake log(z)/h" if k == 0 else None)
                mr = [r["max_real_part"] for r in rs if r["chain"] == chain]
                axes[1].plot(mr, marker + "-", label=f"{chain}: max Re, analytic")
                ce = [r["lyapunov"]["certified"] for r in rs if r["chain"] == chain]
                for i, c in enumerate(ce):
                    if c:
                        axes[1].plot(i, mr[i], "*", color="g", ms=10)
            axes[0].axvline(0, color="k", lw=0.5)
            axes[0].set_xlabel("Re (1/s)")
            axes[0].set_ylabel("Im (rad/s)")
            axes[0].set_title("slow modes")
            axes[0].legend(fontsize=8)
            axes[1].axhline(0, color="k", lw=0.5)
            axes[1].set_xlabel("configuration")
            axes[1].set_ylabel("max Re(lambda) (1/s)")
            axes[1].set_title("max real part (green stars: certified)")
            axes[1].legend(fontsize=8)
        fig.suptitle(f"{report['scenario']}: Choi ({report['controller']['decoupling']}), {report['at']}")
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    return write


def write_report(report, out_dir):
    """Writes stability.json and stability.png into ``out_dir`` atomically
    (``diagrams.simulate.write_results``)."""
    from coopmanip.diagrams.results import write_results

    return write_results(out_dir, {}, _jsonable(report), summary_name="stability.json",
                         figures={"stability.png": figure_writer(report)})


# --- item 5: simulation against the verdict ------------------------------------------


def object_error(log, length=0.03):
    """||(dx, dz, length * dtheta)|| (m) of the object from its desired pose."""
    from coopmanip.diagrams.choi import REFERENCE_NAME

    r_o = log["object.state_estimated"][:, :3]
    d = log[f"{REFERENCE_NAME}.desired_state"][:, 6:9]
    e = r_o - d
    e[:, 2] *= length
    return np.linalg.norm(e, axis=1)


def simulate_perturbed(scenario, perturbation, *, duration=1.0):
    """Closed-chain run holding the start pose, started with the object at
    start + ``perturbation`` (arms by inverse kinematics, at rest).

    Returns:
        {"time", "error" (``object_error``), "initial", "final", "peak",
        "ratio" (final / initial)}.
    """
    from coopmanip.diagrams.choi import run_choi

    s = copy.deepcopy(scenario)
    s.controller.choi.mode = "closed"
    s.trajectory.type = "hold"
    s.duration = duration
    s.visualization.record = False
    s.log_period = 0.005
    start = np.asarray(s.object.initial_pose, dtype=float) + np.asarray(perturbation, dtype=float)
    log, summary, _ = run_choi(s, initial_pose=start)
    e = object_error(log)
    return {"time": log["time"], "error": e, "initial": float(e[0]), "final": float(e[-1]),
            "peak": float(e.max()), "ratio": float(e[-1] / e[0]),
            "max_grasp_violation_m": summary["max_grasp_violation_m"]}


# --- command line ----------------------------------------------------------------


def _cmd_stability(args):
    from coopmanip.diagrams.arguments import scenario_from_args as _scenario_from

    if args.scenario is None and args.scenario_file is None:
        args.scenario = "choi_closed"
    scenario = _scenario_from(args)
    at = "grid" if args.grid else "trajectory" if args.trajectory else "pose"
    drake = None
    if args.no_drake:
        drake = False
    elif args.drake:
        drake = True
    report = analyze(
        scenario, at=at, pose=args.pose, samples=args.trajectory or DEFAULT_SAMPLES,
        grid=tuple(args.grid) if args.grid else DEFAULT_GRID,
        extent=tuple(args.extent) if args.extent else DEFAULT_EXTENT, drake=drake,
    )
    out = args.out or Path("out") / f"{scenario.name}_stability"
    print(table(report))
    write_report(report, out)
    print(f"wrote {out}/stability.json and stability.png")
    return 0


def register(subparsers):
    """Adds ``coop stability``."""
    from coopmanip.diagrams.arguments import add_scenario_options as _add_scenario_options

    p = subparsers.add_parser(
        "stability", help="stability of Choi's scheme: decoupling, eigenvalues, Lyapunov condition",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_scenario_options(p)  # (without --scenario or --scenario-file: choi_closed)
    where = p.add_mutually_exclusive_group()
    where.add_argument("--pose", type=float, nargs=3, metavar=("X", "Z", "THETA"),
                       help="one object pose (default: the scenario's start)")
    where.add_argument("--trajectory", type=int, nargs="?", const=DEFAULT_SAMPLES, metavar="N",
                       help=f"N poses along the desired path (default {DEFAULT_SAMPLES})")
    where.add_argument("--grid", type=int, nargs=2, metavar=("NX", "NZ"),
                       help="a grid of object positions about the start")
    p.add_argument("--extent", type=float, nargs=2, metavar=("DX", "DZ"),
                   help=f"grid half-widths in m (default {DEFAULT_EXTENT[0]} {DEFAULT_EXTENT[1]})")
    drake = p.add_mutually_exclusive_group()
    drake.add_argument("--drake", action="store_true", help="linearize the Drake diagram on grids too")
    drake.add_argument("--no-drake", action="store_true", help="analytic only")
    p.set_defaults(run=_cmd_stability)
    return p
