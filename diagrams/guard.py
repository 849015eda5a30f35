"""Guards: a desired path checked before the run, a diverging run stopped.

Before anything is simulated, ``check_desired_path`` samples the desired
object motion and solves every arm's inverse kinematics along it, refusing
(``ScenarioError``, naming the arm and the time) a path that takes an arm out
of reach or too close to a singular configuration.

During the run, ``DivergenceGuard`` is the ``Simulator`` monitor: every
``guard.check_period`` of simulated time it looks for a NaN or an infinity in
every state of the diagram (the plant's, per model instance, and every
controller's) and for a closed grasp (its weld constraint active) drifting
past ``guard.max_grasp_violation``, and stops the run there. The run then raises ``DivergenceError``, carrying the
time, the signal and the log up to that moment; a Ctrl-C (SIGINT) raises
``RunInterrupted`` with the same. ``write_incomplete_results`` writes such a
run's log and summary with ``"complete": false`` and an ``INCOMPLETE`` file.
"""

import math

import numpy as np
from pydrake.systems.framework import Diagram, EventStatus

from coopmanip.diagrams.scenario import ScenarioError
from coopmanip.diagrams.station import MIN_JACOBIAN_SINGULAR_VALUE, OBJECT_NAME
from coopmanip.systems.grasp import rotate_planar
from coopmanip.systems.planar_arm import KinematicsError

# Spacing (s) of the samples of the desired path checked before a run.
PATH_CHECK_STEP_S = 0.01
# Name of the marker file of a run that did not finish.
INCOMPLETE_MARKER = "INCOMPLETE"


# --- before the run: the desired path ----------------------------------------


def check_desired_path(scenario, model, *, step=PATH_CHECK_STEP_S):
    """Refuses a desired object path an arm cannot follow.

    At every ``step`` of the desired motion (``diagrams.kawasaki.make_reference``)
    over the run, each arm's wrist pose follows from the object pose and the
    grasp; its inverse kinematics (on the arm's elbow branch) must exist and
    its Jacobian's smallest singular value must stay above
    ``MIN_JACOBIAN_SINGULAR_VALUE``, as at the start pose.

    Only controllers that follow ``trajectory`` are checked (``kawasaki``).

    Raises:
        ScenarioError: naming the arm, the time and the pose.
    """
    if scenario.controller.type != "kawasaki":
        return
    from coopmanip.diagrams.kawasaki import make_reference

    reference = make_reference(scenario)
    t_end = scenario.duration
    if scenario.trajectory.type == "circle":
        t_end = min(t_end, scenario.trajectory.period * scenario.trajectory.revolutions)
    times = np.append(np.arange(0.0, t_end, step), t_end)
    for t in times:
        r_d = reference(float(t))[0]
        for i, arm in enumerate(scenario.arms):
            kin = model.arm_kinematics[arm.name]
            p = r_d[:2] + rotate_planar(r_d[2], arm.grasp.position)
            pose = np.array([p[0], p[1], r_d[2] + arm.grasp.angle])
            field = f"arms[{i}] ({arm.name})"
            where = f"the desired path at t = {t:.3f} s (object at {np.round(r_d, 4).tolist()})"
            try:
                q = kin.inverse(pose, elbow=arm.elbow)
            except KinematicsError as e:
                raise ScenarioError(field, pose.round(4).tolist(), f"cannot follow {where}: {e}") from None
            sigma_min = np.linalg.svd(kin.jacobian(q), compute_uv=False)[-1]
            if sigma_min < MIN_JACOBIAN_SINGULAR_VALUE:
                raise ScenarioError(
                    field, pose.round(4).tolist(),
                    f"comes too close to a singular configuration on {where}: smallest singular value "
                    f"of the Jacobian {sigma_min:.4f} < {MIN_JACOBIAN_SINGULAR_VALUE}",
                )


# --- during the run: divergence ----------------------------------------------


class RunStopped(BaseException):
    """A run that ended before its duration, with what it had logged.

    Raised as one of its two kinds: ``DivergenceError`` (a RuntimeError) or
    ``RunInterrupted`` (a KeyboardInterrupt, which ``except Exception`` does
    not swallow).
    """

    def __init__(self, message, *, time, signal, log=None, summary=None, built=None):
        super().__init__(message)
        self.time = time
        self.signal = signal
        self.log = log
        self.summary = summary
        self.built = built
        # Where its incomplete results were written, if they were.
        self.out_dir = None


class DivergenceError(RunStopped, RuntimeError):
    """The divergence guard (or a failure inside the simulation) stopped a run."""


class RunInterrupted(RunStopped, KeyboardInterrupt):
    """A run stopped by SIGINT (Ctrl-C); still a KeyboardInterrupt."""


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


def stopped_run(error, *, scenario, built, simulator, guard, wall_time):
    """The RunStopped to raise for ``error`` (the guard's stop, any failure
    inside the simulation, or a KeyboardInterrupt), with the log so far and a
    partial summary."""
    from coopmanip.diagrams.simulate import collect_log

    root = simulator.get_context()
    t = root.get_time()
    if isinstance(error, KeyboardInterrupt):
        kind, signal, reason = RunInterrupted, None, "interrupted (SIGINT)"
    else:
        kind = DivergenceError
        found = guard.tripped if guard is not None else None
        if found is not None:
            t, signal, reason = found
        else:
            found = guard.check(root) if guard is not None else None
            first_line = (str(error).strip().splitlines() or [""])[0]
            if not isinstance(error, RuntimeError):
                first_line = f"{type(error).__name__}: {first_line}"
            if found is not None:
                signal, reason = found[0], f"{found[1]} ({first_line})"
            else:
                signal, reason = "simulator", first_line
    try:
        log = collect_log(built, root)
    except Exception:  # noqa: BLE001 - the run is already lost; keep what can be kept
        log = {}
    if signal is None:
        message = f"run stopped at t = {t:.4f} s: {reason}"
    elif signal == "simulator":
        message = f"run stopped at t = {t:.4f} s: the simulator failed: {reason}"
    else:
        message = f"run stopped at t = {t:.4f} s: {signal} {reason}"
    summary = partial_summary(scenario, built, log, wall_time, time=t, signal=signal, reason=reason)
    return kind(message, time=t, signal=signal, log=log, summary=summary, built=built)


def partial_summary(scenario, built, log, wall_time, *, time, signal, reason):
    """The summary of a stopped run: what could be computed from its log,
    ``"complete": false`` and the reason; NaN and infinities as null."""
    from coopmanip.diagrams.simulate import summarize

    summary = {"scenario": scenario.name, "duration_s": scenario.duration}
    if log.get("time") is not None and len(log["time"]) > 1:
        for compute in (lambda: summarize(scenario, built, log, wall_time), lambda: _kawasaki(scenario, log, built)):
            try:
                summary.update(compute())
            except Exception as e:  # noqa: BLE001 - a diverged log may defeat any metric
                summary.setdefault("metrics_errors", []).append(f"{type(e).__name__}: {e}")
    if wall_time > 0 and "real_time_factor" in summary:
        summary["real_time_factor"] = float(time) / wall_time
    summary.update(
        complete=False,
        stopped_at_s=float(time),
        stop_signal=signal,
        stop_reason=reason,
        logged_until_s=float(log["time"][-1]) if log.get("time") is not None and len(log["time"]) else None,
    )
    return _finite_or_null(summary)


def _kawasaki(scenario, log, built):
    if scenario.controller.type != "kawasaki":
        return {}
    from coopmanip.diagrams.kawasaki_report import kawasaki_metrics

    return kawasaki_metrics(log, scenario, built)


def _finite_or_null(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_or_null(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_null(v) for v in value]
    return value


def write_incomplete_results(out_dir, stopped):
    """Writes a stopped run's log and summary (``"complete": false``) and an
    ``INCOMPLETE`` marker, atomically as every result."""
    from coopmanip.diagrams.simulate import write_results

    log = {k: np.asarray(v) for k, v in (stopped.log or {}).items()}
    marker = f"{stopped}\nThis run did not finish: log.npz and summary.json stop at that time.\n"
    stopped.out_dir = write_results(out_dir, log, stopped.summary, files={INCOMPLETE_MARKER: marker})
    return stopped.out_dir
