"""The divergence guard: a diverging run stopped where it diverges.

``DivergenceGuard`` is the run's ``Simulator`` monitor: every
``guard.check_period`` of simulated time it looks for a NaN or an infinity in
every state of the diagram (the plant's, per model instance, and every
controller's) and for a closed grasp (its weld constraint active) drifting
past ``guard.max_grasp_violation``, and stops the run there; the run
(``diagrams/simulate.py``) then raises ``DivergenceError`` carrying the time,
the signal and the log up to that moment.
"""

import math

import numpy as np
from pydrake.systems.framework import Diagram, EventStatus

from coopmanip.diagrams.station import OBJECT_NAME
from coopmanip.systems.grasp import rotate_planar


def _leaf_systems(system, prefix=""):
    """[(name, leaf system)] of a diagram, recursively; names joined by '/'."""
    result = []
    for sub in system.GetSystems():
        name = f"{prefix}{sub.get_name()}"
        if isinstance(sub, Diagram):
            result += _leaf_systems(sub, f"{name}/")
        else:
            result.append((name, sub))
    return result


def _describe(values):
    values = np.asarray(values)
    bad = np.flatnonzero(~np.isfinite(values))
    kinds = sorted({"NaN" if math.isnan(values[j]) else "Inf" for j in bad})
    return f"is {' and '.join(kinds)} (entries {bad.tolist()} of {len(values)})"


class DivergenceGuard:
    """The run's ``Simulator`` monitor (``guard`` in the scenario).

    ``monitor(root_context)`` returns ``EventStatus.Failed`` (the simulator
    then stops) the first time ``check`` finds something; ``tripped`` holds
    (time, signal, reason) then.
    """

    def __init__(self, scenario, built):
        g = scenario.guard
        self._period = g.check_period
        self._limit = g.max_grasp_violation
        self._diagram = built.diagram
        self._next = 0.0
        self.tripped = None
        model = built.model
        self._plant = model.plant
        self._instances = [(f"{a.name}.state", model.arm_instances[a.name]) for a in scenario.arms]
        self._instances.append((f"{OBJECT_NAME}.state", model.object_instance))
        self._arms = [(a.name, model.arm_kinematics[a.name], model.arm_instances[a.name],
                       tuple(a.grasp.position), model.weld_constraints[a.name]) for a in scenario.arms]
        self._object = model.object_instance
        self._systems = [(name, s) for name, s in _leaf_systems(built.diagram) if s is not self._plant]

    def check(self, root_context):
        """(signal, reason) of the first problem in ``root_context``, or None."""
        plant_context = self._plant.GetMyContextFromRoot(root_context)
        for name, instance in self._instances:
            x = self._plant.GetPositionsAndVelocities(plant_context, instance)
            if not np.all(np.isfinite(x)):
                return name, _describe(x)
        for name, system in self._systems:
            context = system.GetMyContextFromRoot(root_context)
            for i in range(context.num_discrete_state_groups()):
                x = context.get_discrete_state(i).get_value()
                if not np.all(np.isfinite(x)):
                    return f"{name}.discrete_state[{i}]", _describe(x)
            if context.num_continuous_states():
                x = context.get_continuous_state_vector().CopyToVector()
                if not np.all(np.isfinite(x)):
                    return f"{name}.continuous_state", _describe(x)
        r_o = self._plant.GetPositions(plant_context, self._object)
        for name, kin, instance, grasp, weld in self._arms:
            if not self._plant.GetConstraintActiveStatus(plant_context, weld):
                continue  # an open hand (Choi's "open" and "switch" modes)
            r_i = kin.forward(self._plant.GetPositions(plant_context, instance))
            distance = float(np.linalg.norm(r_i[:2] - (r_o[:2] + rotate_planar(r_o[2], grasp))))
            if distance > self._limit:
                return f"{name}.grasp", (f"grasp violation {distance * 1e3:.3f} mm exceeds "
                                         f"guard.max_grasp_violation = {self._limit * 1e3:g} mm")
        return None

    def monitor(self, root_context):
        t = root_context.get_time()
        if t < self._next:
            return None
        self._next = t + self._period
        found = self.check(root_context)
        if found is None:
            return None
        self.tripped = (t, *found)
        return EventStatus.Failed(self._diagram, f"{found[0]} {found[1]}")
