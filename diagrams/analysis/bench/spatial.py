"""The spatial pipeline on the bench (two UR5 arms carrying the 2 kg box,
docs/scenarios.md): the plant alone, Kawasaki et al. adaptive, Choi on the
closed chain, and Drake's InverseDynamicsController on the same station, at
the scenario's 1 ms; the cost of one call of each arm's regressor (the
6-DOF arm's is where the spatial tick's time goes); and the wall time of the
whole ``spatial_kawasaki`` run as ``coop simulate`` runs it (targets: the
Kawasaki tick at most 3 times the plant alone's, the 12 s run within 2
minutes)."""

import time

import numpy as np

from coopmanip.diagrams.analysis.bench.cases import Case, build_cooperative, build_inverse_dynamics_reference
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import simulate
from coopmanip.diagrams.station.arms import arms_of

KAWASAKI_SCENARIO = "spatial_kawasaki"
CHOI_SCENARIO = "spatial_choi_closed"
_QUIET = "{visualization: {record: false}}"


def spatial_scenario(name=KAWASAKI_SCENARIO, controller=None):
    """A shipped spatial scenario, unrecorded, with ``controller`` (a YAML
    mapping for ``controller:``) if given."""
    texts = [_QUIET] + ([f"{{controller: {controller}}}"] if controller else [])
    return load_scenario(name=name, text=texts)


def spatial_cases():
    """The spatial rows of the main table; the plant alone is their ratio's base."""
    return [
        Case("spatial_plant", "(1s) two UR5s and the box alone, zero torque",
             spatial_scenario(controller="{type: none}"), build_cooperative),
        Case("spatial_kawasaki", "(2s) Kawasaki et al., adaptive, 3-D", spatial_scenario(), build_cooperative),
        Case("spatial_choi", "(3s) Choi, closed chain, 3-D", spatial_scenario(CHOI_SCENARIO), build_cooperative),
        Case("spatial_idc", "(4s) Drake InverseDynamicsController, UR5s",
             spatial_scenario(controller="{type: none}"), build_inverse_dynamics_reference),
    ]


def regressor_cost(scenario, *, calls=2000, seed=0):
    """{arm model: µs per call of its joint_regressor(q, v, v_r, a_r)} at
    random states (the fastest of 3 batches)."""
    rng = np.random.default_rng(seed)
    out = {}
    for arm in scenario.arms:
        if arm.model in out:
            continue
        regressor = arms_of(scenario)[arm.name].regressor
        n = regressor.num_velocities
        states = [rng.normal(size=(4, n)) for _ in range(calls)]
        best = np.inf
        for _ in range(3):
            start = time.perf_counter()
            for q, v, v_r, a_r in states:
                regressor.joint_regressor(q, v, v_r, a_r)
            best = min(best, (time.perf_counter() - start) / calls)
        out[arm.model] = {"us_per_call": 1e6 * best, "joints": n, "parameters": regressor.num_parameters}
    return out


def whole_run(duration=None):
    """Wall time (s) and real-time factor of ``spatial_kawasaki`` through
    ``simulate()`` (build, run, metrics; nothing written)."""
    scenario = spatial_scenario()
    if duration is not None:
        scenario.duration = duration
    start = time.perf_counter()
    summary = simulate(scenario, progress=None)
    wall = time.perf_counter() - start
    return {"simulated_s": scenario.duration, "wall_s": wall, "real_time_factor": scenario.duration / wall,
            "run_real_time_factor": summary["real_time_factor"], "complete": summary["complete"]}
