"""The divergence guard: a diverging run stopped where it diverges.

``DivergenceGuard`` is the run's ``Simulator`` monitor: every
``guard.check_period`` of simulated time it looks, in this order, for

- a NaN or an infinity in every state of the diagram (the plant's, per model
  instance, and every controller's);
- with ``guard.joint_limits``, an arm's joint past a position limit of its
  model (its arm kind's ``position_limits``; the message names the arm, the
  joint, its value and the limit, the run's stop message the time);
- a commanded joint torque (what the controller sends, before the
  actuator's saturation) that is not finite, beyond
  ``guard.max_torque_over_limit`` times its actuator limit, or, on a joint
  without a limit, beyond ``guard.max_torque``;
- an object mass estimate (the Kawasaki reference model's sigma_o^) below
  ``-guard.min_mass_estimate_ratio`` or above ``guard.max_mass_estimate_ratio``
  times the true mass;
- a closed grasp (its weld constraint active) drifting past
  ``guard.max_grasp_violation``;
- a friction grasp's pad slipping on its face, since the grasp closed,
  beyond ``guard.max_pad_slip`` (m) or twisting beyond
  ``guard.max_pad_twist`` (rad): the station's ``{arm}.pad_slip``;
- for a controller with a desired object path (a ``trajectory`` system), the
  true object pose more than ``guard.max_position_error`` (m) or
  ``guard.max_angle_error`` (rad) from it, from
  ``guard.tracking_check_start`` on;

and stops the run there; the run (``diagrams/run/simulate.py``) then raises
``DivergenceError`` carrying the time, the signal, the reason in one line
and the log up to that moment. A limit of 0 is off. The defaults stop none
of the shipped scenarios (tests/test_faults.py runs each briefly).
"""

import math

import numpy as np
from pydrake.systems.framework import Diagram, EventStatus

from coopmanip.diagrams.station.station import OBJECT_NAME, grasp_errors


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
                       model.grasp_frames[a.name], model.weld_constraints[a.name]) for a in scenario.arms
                      if a.name in model.weld_constraints]
        # A friction grasp's slip since it closed (diagrams/station/pads.py).
        self._pads = [(name, built.station.GetOutputPort(f"{name}.pad_slip")) for name in model.pads]
        self._model = model
        self._joint_limits = [(a.name, model.arm_instances[a.name], model.arm_kinds[a.name])
                              for a in scenario.arms] if g.joint_limits else []
        self._systems = [(name, s) for name, s in _leaf_systems(built.diagram) if s is not self._plant]
        self._guard = g
        # What each arm commands: the port its controller drives (the
        # saturation's input when there is one), with its limits.
        interface = built.interface if built.interface is not None and built.interface.active else built.station
        limits = built.interface.torque_limits if built.interface is not None else {}
        self._commands = []
        for a in scenario.arms:
            port = interface.GetInputPort(f"{a.name}.actuation")
            limit = np.asarray(limits.get(a.name, np.zeros(port.size())), dtype=float)
            self._commands.append((f"{a.name}.actuation", port, limit))
        controllers = built.controllers or {}
        trajectory = controllers.get("trajectory")
        self._desired = trajectory.GetOutputPort("desired_state") if trajectory is not None else None
        estimator = controllers.get(f"{OBJECT_NAME}.reference_model")
        self._mass_estimate = estimator.GetOutputPort("parameter_estimate") if estimator is not None else None
        self._mass = float(scenario.object.mass)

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
        found = (self._check_joint_limits(plant_context) or self._check_commands(root_context)
                 or self._check_estimates(root_context))
        if found is not None:
            return found
        r_o = self._model.object_pose(plant_context)
        for name, kin, instance, X_OC, weld in self._arms:
            if not self._plant.GetConstraintActiveStatus(plant_context, weld):
                continue  # an open hand (Choi's "open" and "switch" modes)
            q = self._plant.GetPositions(plant_context, instance)
            distance = float(grasp_errors(self._model.task_space, kin, X_OC, q[None], r_o[None])[0][0])
            if distance > self._limit:
                return f"{name}.grasp", (f"grasp violation {distance * 1e3:.3f} mm exceeds "
                                         f"guard.max_grasp_violation = {self._limit * 1e3:g} mm")
        return self._check_pads(root_context) or self._check_tracking(root_context, r_o)

    def _check_pads(self, root_context):
        g = self._guard
        for name, port in self._pads:
            slip = np.asarray(self._eval(port, root_context), dtype=float)
            distance, twist = math.hypot(slip[0], slip[1]), abs(slip[2])
            if g.max_pad_slip > 0 and not distance <= g.max_pad_slip:
                return f"{name}.pad", (f"slip {distance * 1e3:.3f} mm at t = {root_context.get_time():.3f} s "
                                       f"exceeds guard.max_pad_slip = {g.max_pad_slip * 1e3:g} mm")
            if g.max_pad_twist > 0 and not twist <= g.max_pad_twist:
                return f"{name}.pad", (f"twist {twist * 1e3:.2f} mrad at t = {root_context.get_time():.3f} s "
                                       f"exceeds guard.max_pad_twist = {g.max_pad_twist * 1e3:g} mrad")
        return None

    def _check_joint_limits(self, plant_context):
        for name, instance, kind in self._joint_limits:
            q = self._plant.GetPositions(plant_context, instance)
            lower, upper = kind.position_limits
            for j in np.flatnonzero((q < lower) | (q > upper)):
                side, limit = ("lower", lower[j]) if q[j] < lower[j] else ("upper", upper[j])
                return f"{name}.joint_limit", (f"joint {j + 1} ({kind.joint_names[j]}) at {q[j]:.6f} rad is "
                                               f"{abs(q[j] - limit):.2g} rad past its {side} limit {limit:.6f} rad")
        return None

    @staticmethod
    def _eval(port, root_context):
        return port.Eval(port.get_system().GetMyContextFromRoot(root_context))

    def _check_commands(self, root_context):
        g = self._guard
        for name, port, limit in self._commands:
            tau = np.asarray(self._eval(port, root_context), dtype=float)
            if not np.all(np.isfinite(tau)):
                return name, f"commanded torque {_describe(tau)}"
            for j, (value, lim) in enumerate(zip(np.abs(tau), limit)):
                if lim > 0 and g.max_torque_over_limit > 0 and value > g.max_torque_over_limit * lim:
                    return name, (f"commanded torque {value:.3g} N m on joint {j + 1} is beyond "
                                  f"guard.max_torque_over_limit = {g.max_torque_over_limit:g} times its "
                                  f"limit {lim:g} N m")
                if lim <= 0 and g.max_torque > 0 and value > g.max_torque:
                    return name, (f"commanded torque {value:.3g} N m on joint {j + 1} exceeds "
                                  f"guard.max_torque = {g.max_torque:g} N m")
        return None

    def _check_estimates(self, root_context):
        if self._mass_estimate is None:
            return None
        g = self._guard
        m_hat = float(self._eval(self._mass_estimate, root_context)[0])
        if g.min_mass_estimate_ratio > 0 and m_hat < -g.min_mass_estimate_ratio * self._mass:
            return "object.mass_estimate", (
                f"mass estimate {m_hat * 1e3:.4g} g is below -guard.min_mass_estimate_ratio = "
                f"-{g.min_mass_estimate_ratio:g} times the object's {self._mass * 1e3:g} g")
        if g.max_mass_estimate_ratio > 0 and m_hat > g.max_mass_estimate_ratio * self._mass:
            return "object.mass_estimate", (
                f"mass estimate {m_hat * 1e3:.4g} g exceeds guard.max_mass_estimate_ratio = "
                f"{g.max_mass_estimate_ratio:g} times the object's {self._mass * 1e3:g} g")
        return None

    def _check_tracking(self, root_context, r_o):
        g = self._guard
        if self._desired is None or root_context.get_time() < g.tracking_check_start:
            return None
        task_space = self._model.task_space
        r_d = task_space.poses(np.asarray(self._eval(self._desired, root_context), dtype=float))
        distance, angle = (float(e) for e in task_space.pose_errors(r_d, r_o))
        if g.max_position_error > 0 and distance > g.max_position_error:
            return "object.position", (f"object {distance * 1e3:.3g} mm from its desired position exceeds "
                                       f"guard.max_position_error = {g.max_position_error * 1e3:g} mm")
        if g.max_angle_error > 0 and angle > g.max_angle_error:
            return "object.angle", (f"object {angle:.3g} rad from its desired orientation (the rotation "
                                    f"angle between them) exceeds guard.max_angle_error = {g.max_angle_error:g} rad")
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
