"""The spatial pipeline on the bench (two UR5 arms carrying the 2 kg box,
docs/scenarios.md): the plant alone, Kawasaki et al. adaptive, Choi on the
closed chain, and Drake's InverseDynamicsController on the same station, at
the scenario's 1 ms; the same three for two Franka Pandas (7 joints, the
redundant laws: panda_kawasaki, panda_choi_closed); the cost of one call of each arm's regressor (the
6-DOF arm's is where the spatial tick's time goes); and the wall time of the
whole ``spatial_kawasaki`` run as ``coop simulate`` runs it (targets: the
Kawasaki tick at most 3 times the plant alone's, the 12 s run within 2
minutes)."""

import time

import numpy as np

from coopmanip.diagrams.analysis.bench.cases import (
    Case,
    build_cooperative,
    build_held_plant,
    build_inverse_dynamics_reference,
)
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import simulate
from coopmanip.diagrams.station.arms import arms_of

KAWASAKI_SCENARIO = "spatial_kawasaki"
CHOI_SCENARIO = "spatial_choi_closed"
HOLD_SCENARIO = "spatial_hold"
# spatial_hold's two arms as friction grasps (docs/friction_grasp.md), the
# squeeze fixed at the rule's 24.525 N for the static hold.
FRICTION_GRASP = (
    "{plant: {contact_model: hydroelastic}, controller: {squeeze: {mode: fixed, value: 24.525}}, "
    "arms: [{name: arm_a, model: 'package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf', "
    "base: [0.0, -0.55, 0.0, 0.0, 0.0, 1.5707963267948966], grasp: {position: [0.0, -0.15, 0.0], "
    "orientation: [1.5707963267948966, 0.0, 3.141592653589793], kind: friction}, "
    "ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]}, "
    "{name: arm_b, model: 'package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf', "
    "base: [0.0, 0.55, 0.0, 0.0, 0.0, -1.5707963267948966], grasp: {position: [0.0, 0.15, 0.0], "
    "orientation: [1.5707963267948966, 0.0, 0.0], kind: friction}, "
    "ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]}]}"
)
# The redundant pair (7-DOF Franka Pandas, docs/redundant_arms.md).
PANDA_KAWASAKI_SCENARIO = "panda_kawasaki"
PANDA_CHOI_SCENARIO = "panda_choi_closed"
# Unheld, the Pandas sag under the box onto a joint limit within 0.3 s; the
# plant's limit constraint holds them there, which is what the plant alone
# costs: the guard's joint-limit stop would end the timed run instead.
_NO_JOINT_LIMIT_STOP = "{guard: {joint_limits: false}}"
_QUIET = "{visualization: {record: false}}"


def spatial_scenario(name=KAWASAKI_SCENARIO, controller=None, extra=()):
    """A shipped spatial scenario, unrecorded, with ``controller`` (a YAML
    mapping for ``controller:``) if given and the overlays ``extra``."""
    texts = [_QUIET] + ([f"{{controller: {controller}}}"] if controller else []) + list(extra)
    return load_scenario(name=name, text=texts)


def grasp_cases():
    """The plant's cost per tick with each grasp: spatial_hold's station
    alone, its torques frozen at the hold controller's start command
    (``build_held_plant``), welded and held by friction pads; the weld is
    their ratio's base."""
    weld = load_scenario(name=HOLD_SCENARIO, text=_QUIET)
    friction = load_scenario(name=HOLD_SCENARIO, text=[_QUIET, FRICTION_GRASP])
    return [
        Case("plant_weld", "(g1) two UR5s holding the box, welded, torques frozen", weld, build_held_plant),
        Case("plant_friction", "(g2) the same held by two 80 mm hydroelastic pads", friction, build_held_plant),
    ]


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


def panda_cases():
    """The Panda pair's rows (two 7-joint arms and the box, 1 ms), like the
    UR5 pair's: the plant alone, Kawasaki et al. on the redundant law, Choi
    on the closed chain."""
    return [
        Case("panda_plant", "(1) two Pandas and the box alone, zero torque",
             spatial_scenario(PANDA_KAWASAKI_SCENARIO, controller="{type: none}", extra=[_NO_JOINT_LIMIT_STOP]),
             build_cooperative),
        Case("panda_kawasaki", "(2) Kawasaki et al., redundant law, Pandas",
             spatial_scenario(PANDA_KAWASAKI_SCENARIO), build_cooperative),
        Case("panda_choi", "(3) Choi, closed chain, Pandas", spatial_scenario(PANDA_CHOI_SCENARIO),
             build_cooperative),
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
