"""Stability of Choi's scheme at configurations (C 9-23, docs/choi.md): the analysis.

At each configuration (an object pose, the arms by inverse kinematics, at
rest) and for each chain the scenario's mode uses (closed, open, or both for
"switch"):

(a) decoupling residuals: the Frobenius norms of the blocks C 10 (and C 12)
    ask to vanish, of P K_1 + R and P K_2 at the configuration
    (``systems.choi_controller.decoupling_residuals``);
(b) ``eigenvalues_analytic``: the closed loop linearized about the rest
    configuration, restricted to the constraint manifold,
    z'' + D_r z' + K_r z = 0 (``systems.choi_stability``);
(c) ``eigenvalues_drake``: the discrete loop of Drake's SAP plant with the
    weld constraints and the controller, settled at the configuration and
    linearized (``diagrams.linearization``); each discrete eigenvalue z
    mapped to log(z)/h, the slow ones (as many as (b) has) matched one to
    one to (b), the others the compliant weld's fast modes, listed apart
    (open chain: the arms' states only; the locked object's are
    ``fixture``);
(d) ``lyapunov``: C 13-23 as corrected by docs/choi.md on the reduced loop of
    (b); ``lyapunov_3n`` the same test on the paper's 3n x 3n matrices of
    C 9, unrestricted;
(e) ``verdict`` from (b), and ``verdict_drake`` the same test on the slow
    Drake modes;
(f) ``mode_labels``: each analytic eigenvalue labelled "object" or
    "self_motion" (a redundant arm's, by participation factors,
    systems/choi/redundant_chain.py; all "object" for n = m).

The residuals of (a) are given absolute and relative to the scale
||P K_1 + R|| + ||P K_2||: the relative one says how well the decoupling
holds against the loop it acts in, the absolute one is what remains when
that scale vanishes (zero object gains: every block cancels, the scale is
rounding, and a relative residual of 1e-2 of it is still 1e-14 absolute).

The analytic part, (a), (b), (d), (e), is evaluated for all poses of a
request at once (``Analyzer.analytic_batch``: one stack of configurations
through the same functions the controller uses); the Drake part reuses one
linearization diagram for every pose.

``analyze`` does it at one pose, along the scenario's desired object path
or over a grid of object poses, and returns the report (diagrams/analysis/stability_report.py
prints and writes it).
"""

import math
import time

import numpy as np

from coopmanip.diagrams.analysis.linearization import (
    MakeLinearizationDiagram,
    drake_eigenvalues,
    linearize_at,
)
from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.controllers.choi.schedule import choi_configuration, choi_configurations_batched
from coopmanip.diagrams.controllers.choi.wiring import MakeChainModel, choi_gains
from coopmanip.diagrams.controllers.registry import controller_for
from coopmanip.diagrams.station.desired_motion import make_reference
from coopmanip.diagrams.station.station import AddPlantWithArmsAndObject
from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi import stability as cs
from coopmanip.systems.choi.decoupling import closed_loop_matrices, decoupling_residuals, gain_matrices
from coopmanip.systems.choi.redundant_chain import stack_modes
from coopmanip.systems.common.desired_trajectory import minimum_jerk

# Default grid: 10 x 10 object positions, +- 40 mm about the start, theta fixed.
DEFAULT_GRID = (10, 10)
DEFAULT_EXTENT = (0.04, 0.04)
DEFAULT_SAMPLES = 24
AT = ("pose", "trajectory", "grid")


def chains_of(scenario):
    """The chains a scenario's mode uses: ["closed"], ["open"] or both."""
    return {"closed": ["closed"], "open": ["open"], "switch": ["open", "closed"]}[scenario.controller.choi.mode]


class Analyzer:
    """The analysis of one scenario at many configurations.

    Keeps one model plant and context (``MakeChainModel``) for the analytic
    part and one ``LinearizationDiagram`` (made on first use) for Drake's,
    both from ``add_plant(builder, scenario)`` (the station's scene builder).
    """

    def __init__(self, scenario, *, add_plant=AddPlantWithArmsAndObject):
        if scenario.controller.type != "choi":
            raise ScenarioError("controller.type", scenario.controller.type,
                                "the stability analysis is of the 'choi' controller")
        controller_for(scenario)
        self.scenario = scenario
        self._add_plant = add_plant
        self.chain = MakeChainModel(scenario, add_plant=add_plant)
        self.context = self.chain.plant.CreateDefaultContext()
        self.gains = choi_gains(scenario, self.chain.layout)
        self._linearization = None

    @property
    def layout(self):
        return self.chain.layout

    @property
    def linearization(self):
        """The LinearizationDiagram of the scenario (built once)."""
        if self._linearization is None:
            self._linearization = MakeLinearizationDiagram(self.scenario, chain_model=self.chain,
                                                           add_plant=self._add_plant)
        return self._linearization

    def analytic_batch(self, poses, closed):
        """(a), (b), (d), (e) at every pose; a list of dicts (numpy values),
        ``reachable`` False (with ``why``) where the arms cannot take it."""
        chain = "closed" if closed else "open"
        poses = np.asarray(poses, dtype=float).reshape(-1, self.layout.task_space.pose_size)
        X, errors = choi_configurations_batched(self.scenario, self.layout, poses)
        ok = np.flatnonzero([e is None for e in errors])
        results = [{"chain": chain, "pose": p.tolist(), "reachable": False, "why": str(e)}
                   for p, e in zip(poses, errors)]
        if not len(ok):
            return results
        x = X[ok] if closed else X[ok][:, : self.layout.num_arm_joints]
        M = cc.mass_matrices(self.chain.plant, self.context, self.layout, x, closed=closed)
        terms = cc.chain_terms_from(self.layout, x, np.zeros_like(x), M, closed=closed)
        K1, K2 = gain_matrices(terms, self.gains)
        residuals = decoupling_residuals(terms, K1, K2)
        absolute = cs.max_imposed_residual(residuals, closed=closed, decoupling=self.gains.decoupling)
        relative = absolute / residuals["scale"]
        Kr, Dr, leak = cs.reduced_closed_loop(terms, K1, K2, self.layout)
        self_motion = np.concatenate(ck.self_motion_columns(self.layout)) if closed else []
        eig, labels = stack_modes(Kr, Dr, self_motion)
        verdicts, max_real = cs.verdicts_of(eig)
        A1, A2 = closed_loop_matrices(terms, K1, K2)
        lyapunov = cs.lyapunov_condition(Kr, Dr)
        lyapunov_3n = cs.lyapunov_condition(A2, A1)

        def entry(values, b):
            return {k: (bool(v[b]) if k == "certified" else float(v[b])) for k, v in values.items()}

        for b, k in enumerate(ok):
            results[k] = {
                "chain": chain,
                "decoupling": self.gains.decoupling,
                "pose": poses[k].tolist(),
                "reachable": True,
                "configuration": X[k].tolist(),
                "residuals": {key: float(v[b]) for key, v in residuals.items()},
                "max_relative_residual": float(relative[b]),
                "max_absolute_residual": float(absolute[b]),
                "manifold_leak": float(leak[b]),
                "K_r": Kr[b],
                "D_r": Dr[b],
                "eigenvalues_analytic": eig[b],
                "mode_labels": labels[b].tolist() if closed else ["arm"] * len(eig[b]),
                "lyapunov": entry(lyapunov, b),
                "lyapunov_3n": entry(lyapunov_3n, b),
                "verdict": str(verdicts[b]),
                "max_real_part": float(max_real[b]),
            }
        return results

    def analytic(self, pose, closed):
        """(a), (b), (d), (e) at one pose (ScenarioError if unreachable)."""
        (result,) = self.analytic_batch([pose], closed)
        if not result["reachable"]:
            choi_configuration(self.scenario, self.layout, pose)  # raises the ScenarioError
        return result

    def add_drake(self, result, *, finite_difference=False):
        """Adds (c) to an analytic result (reachable): ``eigenvalues_drake``
        and ``verdict_drake``."""
        closed = result["chain"] == "closed"
        lin = self.linearization
        x = np.asarray(result["configuration"])
        linearization = linearize_at(lin, x, closed=closed, finite_difference=finite_difference)
        d = drake_eigenvalues(lin, linearization, result["eigenvalues_analytic"], closed=closed)
        result["eigenvalues_drake"] = d
        result["verdict_drake"] = cs.verdict_of(d["slow"])[0]
        return result

    def analyze_poses(self, poses, closed, *, drake=True, finite_difference=False):
        """Everything at every pose; unreachable poses give reachable = False."""
        results = self.analytic_batch(poses, closed)
        if drake:
            for r in results:
                if r["reachable"]:
                    self.add_drake(r, finite_difference=finite_difference)
        return results

    def analyze_pose(self, pose, closed, *, drake=True, finite_difference=False):
        """Everything at one pose; an unreachable pose gives reachable = False."""
        return self.analyze_poses([pose], closed, drake=drake, finite_difference=finite_difference)[0]


def _phase_time(fraction):
    """tau in [0, 1] where the minimum-jerk profile s(tau) reaches ``fraction``
    (bisection to the last bit: s is increasing)."""
    lo, hi = 0.0, 1.0
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if minimum_jerk(mid)[0] < fraction else (lo, mid)
    return hi if fraction > 0 else 0.0


def trajectory_poses(scenario, samples=DEFAULT_SAMPLES):
    """Object poses along the desired path: one revolution of the circle at
    evenly spaced phases (the scenario's reference, diagrams/station/desired_motion.py,
    at the times its minimum-jerk phase reaches them), the carry of the mode
    switch (the task space's ``interpolate_pose``), or the start alone (hold)."""
    r0 = np.asarray(scenario.object.initial_pose, dtype=float)
    c = scenario.controller.choi
    if c.mode == "switch":
        task_space = task_space_of(scenario)
        return [task_space.interpolate_pose(r0, c.schedule.goal_pose, s) for s in np.linspace(0.0, 1.0, samples)]
    t = scenario.trajectory
    if t.type == "circle" and t.radius > 0:
        reference = make_reference(scenario)
        return [reference(t.period * _phase_time(k / samples))[0] for k in range(samples)]
    return [r0]


def grid_poses(scenario, shape=DEFAULT_GRID, extent=DEFAULT_EXTENT):
    """(xs, zs, poses) of an nx x nz grid of object positions about the start
    (the orientation, and the other position entries, at the start's), poses
    in row-major order over (z, x)."""
    r0 = np.asarray(scenario.object.initial_pose, dtype=float)
    names = task_space_of(scenario).pose_names
    x_index, z_index = names.index("x"), names.index("z")
    xs = r0[x_index] + np.linspace(-extent[0], extent[0], shape[0])
    zs = r0[z_index] + np.linspace(-extent[1], extent[1], shape[1])
    poses = []
    for z in zs:
        for x in xs:
            pose = r0.copy()
            pose[x_index], pose[z_index] = x, z
            poses.append(pose)
    return xs, zs, poses


def analyze(scenario, *, at="pose", pose=None, samples=DEFAULT_SAMPLES, grid=DEFAULT_GRID,
            extent=DEFAULT_EXTENT, drake=None, chains=None, finite_difference=False):
    """The stability report of ``scenario`` (a dict; ``diagrams.stability``
    makes it JSON).

    Args:
        at: "pose" (``pose``, default the start), "trajectory" (``samples``
            poses along the desired path) or "grid" (``grid`` = (nx, nz)
            positions within +-``extent`` m of the start).
        drake: also linearize the Drake diagram at every pose (default: yes
            for "pose" and "trajectory", no for "grid").
        chains: the chains to analyse (default: those of the mode).
        finite_difference: check every Drake Jacobian against central
            differences of the same update (36 more updates a pose).

    Raises:
        ScenarioError: not a Choi scenario, a bad ``at`` or ``pose``, or a
            single pose the arms cannot take.
    """
    if at not in AT:
        raise ScenarioError("at", at, f"must be one of {AT}")
    analyzer = Analyzer(scenario)
    chains = chains or chains_of(scenario)
    drake = (at != "grid") if drake is None else drake
    start = time.perf_counter()
    grid_axes = None
    if at == "pose":
        poses = [np.asarray(scenario.object.initial_pose if pose is None else pose, dtype=float)]
        names = analyzer.layout.task_space.pose_names
        if poses[0].shape != (len(names),):
            raise ScenarioError("pose", poses[0].tolist(), f"must be ({', '.join(names)})")
        # A single pose must be reachable: that is bad input, not a finding.
        choi_configuration(scenario, analyzer.layout, poses[0])
    elif at == "trajectory":
        poses = trajectory_poses(scenario, samples)
    else:
        xs, zs, poses = grid_poses(scenario, grid, extent)
        grid_axes = (xs, zs)
    results = []
    for chain in chains:
        results += analyzer.analyze_poses(poses, chain == "closed", drake=drake,
                                          finite_difference=finite_difference)
    elapsed = time.perf_counter() - start
    c = scenario.controller.choi
    report = {
        "scenario": scenario.name,
        "at": at,
        "pose_names": list(analyzer.layout.task_space.pose_names),
        "controller": {
            "decoupling": c.decoupling,
            "mode": c.mode,
            "arm_damping": list(c.arm_damping),
            "arm_stiffness": list(c.arm_stiffness),
            "object_damping": list(c.object_damping),
            "object_stiffness": list(c.object_stiffness),
            "self_motion_damping": list(c.self_motion_damping),
            "self_motion_stiffness": list(c.self_motion_stiffness),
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
                "max_relative_residual": max(r["max_relative_residual"] for r in rs),
                "max_absolute_residual": max(r["max_absolute_residual"] for r in rs),
            })
            with_drake = [r for r in rs if "eigenvalues_drake" in r]
            if with_drake:
                entry["max_drake_relative_error"] = max(r["eigenvalues_drake"]["max_relative_error"]
                                                        for r in with_drake)
                entry["min_separation"] = min(r["eigenvalues_drake"]["separation"] for r in with_drake)
                entry["verdicts_agree"] = all(r["verdict"] == r["verdict_drake"] for r in with_drake)
        out[chain] = entry
    return out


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


def stability_throughput(scenario, *, grid=DEFAULT_GRID, linearizations=3, repeats=5):
    """Throughput of the analysis on the closed chain of ``scenario``.

    - Analytic check (``Analyzer.analytic_batch``: gains, decoupling
      residuals, reduced eigenvalues, Lyapunov condition) over the grid of
      ``coop stability --grid``: configurations per second (unreachable
      poses, refused at once, count as configurations).
    - Drake check at ``linearizations`` poses along the desired path, on the
      one linearization diagram (built before the timing: ``build_ms``):
      settling, Jacobian and eigenvalues, milliseconds per configuration
      (median), and settling with the Jacobian alone (``linearize_call_ms``).
    """
    analyzer = Analyzer(scenario)
    _, _, poses = grid_poses(scenario, shape=grid)
    analyzer.analytic_batch(poses[:1], True)  # first-call costs outside the timing
    # The fastest of ``repeats`` passes, wall and CPU time of this process
    # (the grid takes milliseconds: one pass is at the mercy of the load).
    analytic_s = analytic_cpu_s = math.inf
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        results = analyzer.analytic_batch(poses, True)
        analytic_s = min(analytic_s, time.perf_counter() - wall)
        analytic_cpu_s = min(analytic_cpu_s, time.process_time() - cpu)

    start = time.perf_counter()
    analyzer.linearization  # noqa: B018 - the property builds the diagram, outside the per-pose timing
    build_s = time.perf_counter() - start
    path = analyzer.analytic_batch(trajectory_poses(scenario, samples=linearizations), True)
    walls, linearize = [], []
    for r in path:
        start = time.perf_counter()
        analyzer.add_drake(r)
        walls.append(time.perf_counter() - start)
        linearize.append(r["eigenvalues_drake"]["linearize_s"])
    return {
        "analytic_configurations": len(poses),
        "analytic_reachable": sum(r["reachable"] for r in results),
        "analytic_s": analytic_s,
        "analytic_configurations_per_s": len(poses) / analytic_s,
        "analytic_cpu_s": analytic_cpu_s,
        "analytic_configurations_per_cpu_s": len(poses) / max(analytic_cpu_s, 1e-9),
        "analytic_repeats": repeats,
        "build_ms": 1e3 * build_s,
        "linearize_configurations": len(path),
        "linearize_ms_per_configuration": 1e3 * float(np.median(walls)),
        "linearize_call_ms": 1e3 * float(np.median(linearize)),
    }
