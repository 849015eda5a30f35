"""Choi's closed loop simulated from a perturbed start, against the stability verdict.

``simulate_perturbed`` runs the closed chain holding the start pose, started
with the object off it (the arms by inverse kinematics, at rest): where the
analysis (diagrams/analysis/stability.py) says asymptotically stable the
error decays, where marginal or unstable it does not.
"""

import copy

import numpy as np

from coopmanip.diagrams.controllers.choi.schedule import REFERENCE_NAME, choi_configuration
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.simulate import run_built
from coopmanip.diagrams.station.station import OBJECT_NAME
from coopmanip.systems.choi import closed_chain as cc


def object_error(log, layout, length=0.03):
    """sqrt(d^2 + (length a)^2) (m) of the object from its desired pose, d the
    distance of the positions and a the rotation angle between the
    orientations (the task space's ``pose_errors``)."""
    ts, arms = layout.task_space, layout.num_arm_joints
    r_o = log[f"{OBJECT_NAME}.state_estimated"][:, : ts.pose_size]
    r_d = log[f"{REFERENCE_NAME}.desired_state"][:, arms : arms + ts.pose_size]
    distance, angle = ts.pose_errors(r_d, r_o)
    return np.hypot(distance, length * angle)


def run_from_pose(scenario, initial_pose, **kwargs):
    """``diagrams.run.simulate.run_built`` of a Choi scenario started with the
    object at ``initial_pose`` (arms by inverse kinematics, at rest); the
    desired configuration stays the scenario's. Returns what ``run_built``
    returns, then the CooperativeDiagram that ran."""
    built = MakeCooperativeDiagram(scenario, meshcat=kwargs.pop("meshcat", None))
    prepare = built.prepare_context

    def start_elsewhere(root):
        if prepare is not None:
            prepare(root)
        layout = built.controllers[REFERENCE_NAME].schedule.layout
        x = choi_configuration(scenario, layout, initial_pose)
        plant = built.model.plant
        cc.set_choi_state(plant, plant.GetMyMutableContextFromRoot(root), layout, x, np.zeros(layout.size()))

    built.prepare_context = start_elsewhere
    return (*run_built(scenario, built, **kwargs), built)


def simulate_perturbed(scenario, perturbation, *, duration=1.0):
    """Closed-chain run holding the start pose, started with the object at
    start + ``perturbation`` (arms by inverse kinematics, at rest).

    Returns:
        {"time", "error" (``object_error``), "initial", "final", "peak",
        "ratio" (final / initial), "max_grasp_violation_m"}.
    """
    s = copy.deepcopy(scenario)
    s.controller.choi.mode = "closed"
    s.trajectory.type = "hold"
    s.duration = duration
    s.visualization.record = False
    s.log_period = 0.005
    start = np.asarray(s.object.initial_pose, dtype=float) + np.asarray(perturbation, dtype=float)
    log, summary, _, built = run_from_pose(s, start)
    e = object_error(log, built.controllers[REFERENCE_NAME].schedule.layout)
    return {"time": log["time"], "error": e, "initial": float(e[0]), "final": float(e[-1]),
            "peak": float(e.max()), "ratio": float(e[-1] / e[0]),
            "max_grasp_violation_m": summary["max_grasp_violation_m"]}
