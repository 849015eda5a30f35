"""Checks of a loaded scenario's values: ``validate`` names the first field
(by its dotted path) whose value cannot run, and the value.

These are the shared sections: everything outside ``controller``, and
``controller.type``, ``control_period`` and ``internal_force``. A
controller's own section (``controller.kawasaki``, ...) is checked by its
registry entry, and only when that controller runs
(``diagrams/controllers/registry.py`` ``validate_controller``; the two
together: ``diagrams/run/scenarios.py`` ``validate``). The allowed values of
a field are written once, where they are defined: the fault kinds beside
their schema (passed in here), the fallback and check names in the systems
that implement them.
"""

import math

from coopmanip.diagrams.config.checks import EVERY_ARM
from coopmanip.diagrams.config.checks import finite_nonnegative as _finite_nonnegative
from coopmanip.diagrams.config.checks import finite_positive as _finite_positive
from coopmanip.diagrams.config.checks import per_arm_map as _per_arm_map
from coopmanip.diagrams.config.checks import require as _require
from coopmanip.diagrams.config.checks import vector as _vector
from coopmanip.diagrams.config.controller import SQUEEZE_MODES
from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.grasp import validate_grasps
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.systems.arms import model_files
from coopmanip.systems.common.errors import ModelNotFoundError
from coopmanip.systems.common.task_space import TASK_SPACES as TASK_SPACE_OBJECTS
from coopmanip.systems.hardware.fault_handling import FALLBACKS
from coopmanip.systems.hardware.sensor_monitor import CHECK_NAMES
from coopmanip.systems.kawasaki.squeeze import LIMITS as SQUEEZE_LIMITS

TRAJECTORY_TYPES = ("circle", "hold")
# The values of ``task_space``: the names of systems/common/task_space.py's instances.
TASK_SPACES = tuple(TASK_SPACE_OBJECTS)


def _validate_arms(s):
    """The ``arms`` entries: names, the model file found (its parse, its tool
    frame and the IK seed's length are checked when the station reads it,
    diagrams/station/arms.py), the lengths of the pose fields by the task
    space."""
    _require(len(s.arms) >= 2, "arms", [a.name for a in s.arms], "cooperative manipulation needs k >= 2 arms")
    names = s.arm_names()
    space = task_space_of(s)
    orientation_size = space.grasp_orientation_size
    what = f"in the {s.task_space} task space"
    for i, arm in enumerate(s.arms):
        prefix = f"arms[{i}]"
        _require(bool(arm.name) and arm.name.isidentifier(), f"{prefix}.name", arm.name,
                 "must be a non-empty identifier")
        _require(arm.name not in ("object", EVERY_ARM), f"{prefix}.name", arm.name,
                 "'object' and 'all' are reserved names")
        _require(arm.name not in names[:i], f"{prefix}.name", arm.name, "arm names must be unique")
        _require(isinstance(arm.model, str) and bool(arm.model), f"{prefix}.model", arm.model,
                 "must name a model file (a package:// URL or a path)")
        try:
            model_files.resolve(arm.model)
        except ModelNotFoundError as e:
            raise ScenarioError(f"{prefix}.model", arm.model, str(e)) from None
        _require(isinstance(arm.tool_frame, str) and bool(arm.tool_frame), f"{prefix}.tool_frame", arm.tool_frame,
                 "must name a frame of the model")
        if arm.tool_offset:
            _vector(f"{prefix}.tool_offset", arm.tool_offset, 6, why="(x, y, z, roll, pitch, yaw) or none")
        _vector(f"{prefix}.base", arm.base, space.base_size, why=what)
        _vector(f"{prefix}.grasp.position", arm.grasp.position, space.grasp_point_size, why=what)
        _require(math.isfinite(arm.grasp.angle), f"{prefix}.grasp.angle", arm.grasp.angle, "must be finite")
        _vector(f"{prefix}.grasp.orientation", arm.grasp.orientation, orientation_size, why=what)
        _require(orientation_size == 0 or arm.grasp.angle == 0, f"{prefix}.grasp.angle", arm.grasp.angle,
                 f"must be 0 {what} (the grasp's orientation is grasp.orientation)")
        _require(arm.elbow in ("up", "down"), f"{prefix}.elbow", arm.elbow, "must be 'up' or 'down'")
        _require(all(isinstance(v, (int, float)) and math.isfinite(v) for v in arm.ik_guess), f"{prefix}.ik_guess",
                 arm.ik_guess, "entries must be finite numbers (one per joint of the model)")


def _validate_object(o, task_space):
    _finite_positive("object.mass", o.mass)
    _require(math.isfinite(o.inertia) and o.inertia >= 0, "object.inertia", o.inertia,
             "must be >= 0 (0: a solid box of object.size)")
    _vector("object.size", o.size, 3, positive=True, why="(x, y, z)")
    _vector("object.initial_pose", o.initial_pose, TASK_SPACE_OBJECTS[task_space].pose_size,
            why=f"in the {task_space} task space")
    # A rigid body's principal moments obey the triangle inequality: the
    # one about y is at most the sum of the box's other two.
    x, y, z = o.size
    bound = o.mass * (y**2 + z**2) / 12.0 + o.mass * (x**2 + y**2) / 12.0
    _require(o.inertia <= bound, "object.inertia", o.inertia,
             f"a {o.mass:g} kg body of object.size {list(o.size)} has at most {bound:.3g} kg m^2 "
             "about y (triangle inequality of its principal moments)")


def _validate_trajectory(t):
    _require(t.type in TRAJECTORY_TYPES, "trajectory.type", t.type, f"must be one of {TRAJECTORY_TYPES}")
    _require(math.isfinite(t.radius) and t.radius >= 0, "trajectory.radius", t.radius, "must be >= 0")
    _finite_positive("trajectory.period", t.period)
    _require(isinstance(t.revolutions, int) and t.revolutions >= 0, "trajectory.revolutions",
             t.revolutions, "must be a whole number >= 0")
    _require(len(t.turn_amplitude) <= 1 and all(math.isfinite(a) and abs(a) <= 1.0 for a in t.turn_amplitude),
             "trajectory.turn_amplitude", t.turn_amplitude, "must be empty or one number within [-1, 1] rad")


def _validate_controller(s):
    """The shared part of ``controller``; its section is its entry's to check."""
    c = s.controller
    _require(isinstance(c.type, str) and c.type, "controller.type", c.type, "must be a controller name")
    _finite_positive("controller.control_period", c.control_period)
    _require(s.plant.time_step * (1 - 1e-9) <= c.control_period <= 0.1, "controller.control_period",
             c.control_period, f"must be in [plant.time_step = {s.plant.time_step:g}, 0.1] s")
    _per_arm_map("controller.internal_force", c.internal_force, s.arm_names(), task_space_of(s).m,
                 why=f"in the {s.task_space} task space")


def _validate_reliability(s):
    names = s.arm_names()
    m = task_space_of(s).m
    what = f"in the {s.task_space} task space"
    h = s.controller.control_period
    e = s.sensors
    _require(isinstance(e.random_seed, int) and 0 <= e.random_seed < 2**32, "sensors.random_seed",
             e.random_seed, "must be a whole number in [0, 2^32)")
    _per_arm_map("sensors.wrench_noise_std", e.wrench_noise_std, names, m, nonnegative=True, why=what)
    _per_arm_map("sensors.wrench_bias", e.wrench_bias, names, m, why=what)
    _require(math.isfinite(e.encoder_resolution) and 0 <= e.encoder_resolution <= 0.1,
             "sensors.encoder_resolution", e.encoder_resolution, "must be in [0, 0.1] rad (0: ideal)")
    if e.object_pose_noise_std:
        _vector("sensors.object_pose_noise_std", e.object_pose_noise_std, task_space_of(s).pose_size,
                nonnegative=True, why=f"(one per pose entry {what})")
    d = e.object_pose_delay
    _require(math.isfinite(d) and 0 <= d <= 1.0, "sensors.object_pose_delay", d, "must be in [0, 1] s")
    _require(abs(d / h - round(d / h)) < 1e-6, "sensors.object_pose_delay", d,
             f"must be a whole number of control periods ({h:g} s)")
    # One per joint of each arm: their lengths are the station's to check
    # (diagrams/station/hardware.py), against the arm's model.
    _per_arm_map("actuators.torque_limit", s.actuators.torque_limit, names, None, nonnegative=True,
                 why="(one per joint)")
    f = s.plant_friction
    _per_arm_map("plant_friction.coulomb", f.coulomb, names, None, nonnegative=True, why="(one per joint)")
    _finite_positive("plant_friction.velocity_scale", f.velocity_scale)
    g = s.guard
    _finite_positive("guard.max_grasp_violation", g.max_grasp_violation)
    _finite_positive("guard.check_period", g.check_period)
    for name in ("max_position_error", "max_angle_error", "max_torque_over_limit", "max_torque",
                 "min_mass_estimate_ratio", "max_mass_estimate_ratio", "tracking_check_start", "max_pad_slip",
                 "max_pad_twist"):
        _finite_nonnegative(f"guard.{name}", getattr(g, name))
    _require(g.max_torque_over_limit == 0 or g.max_torque_over_limit >= 1, "guard.max_torque_over_limit",
             g.max_torque_over_limit, "must be 0 (off) or >= 1 (the actuator itself clips at 1)")


def _validate_faults(s, fault_kinds):
    """The ``faults`` section: what each injected fault names exists and its
    window and size make sense. The size's length against the signal's is
    checked when the fault is wired (diagrams/station/faults.py), where the port
    size is known."""
    names = s.arm_names()
    h = s.controller.control_period
    for i, f in enumerate(s.faults.inject):
        field = f"faults.inject[{i}]"
        _require(f.signal in fault_kinds, f"{field}.signal", f.signal, f"must be one of {tuple(fault_kinds)}")
        _require(f.kind in fault_kinds[f.signal], f"{field}.kind", f.kind,
                 f"a {f.signal} fault is one of {fault_kinds[f.signal]}")
        if f.signal == "object_pose":
            _require(f.arm == "", f"{field}.arm", f.arm, "an object_pose fault names no arm")
        else:
            _require(f.arm in names, f"{field}.arm", f.arm, f"must name an arm ({', '.join(names)})")
        _require(isinstance(f.joint, int) and f.joint >= 0, f"{field}.joint", f.joint,
                 "must be a whole number >= 0 (1 = the first joint, 0 = every joint)")
        _finite_nonnegative(f"{field}.start", f.start)
        _finite_nonnegative(f"{field}.duration", f.duration)
        _require(all(isinstance(v, (int, float)) and math.isfinite(v) for v in f.size), f"{field}.size", f.size,
                 "entries must be finite numbers")
        _require(isinstance(f.count, int) and f.count >= 1, f"{field}.count", f.count, "must be a whole number >= 1")
        needs_size = {"spike", "drift", "glitch", "weak", "jitter"}
        if f.kind in needs_size:
            _require(len(f.size) >= 1, f"{field}.size", f.size, f"a {f.kind} fault needs its size")
        if f.kind == "weak":
            _require(len(f.size) == 1 and 0 <= f.size[0] <= 1, f"{field}.size", f.size,
                     "a weak actuator's size is one torque factor in [0, 1]")
        if f.kind == "jitter":
            _require(len(f.size) == 1 and 0 <= f.size[0] <= 1.0, f"{field}.size", f.size,
                     "a jitter's size is one largest delay in [0, 1] s")
        if f.kind == "spike":
            _require(f.count <= max(1, round(f.duration / h)), f"{field}.count", f.count,
                     f"more spikes than control ticks in the {f.duration:g} s window")
    d = s.faults.detection
    _require(d.fallback in FALLBACKS, "faults.detection.fallback", d.fallback, f"must be one of {FALLBACKS}")
    for name in ("max_wrench", "max_jump"):
        value = getattr(d, name)
        _require(isinstance(value, list) and all(
            isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in value),
            f"faults.detection.{name}", value,
            "must be a list of finite numbers > 0 (one, one per wrench entry, or none: the scene's sensor's)")
    _require(all(c in CHECK_NAMES.values() for c in d.fallback_checks), "faults.detection.fallback_checks",
             d.fallback_checks, f"entries must be among {list(CHECK_NAMES.values())}")
    _finite_positive("faults.detection.frozen_time", d.frozen_time)
    _finite_nonnegative("faults.detection.frozen_tolerance", d.frozen_tolerance)
    _finite_nonnegative("faults.detection.hold_off", d.hold_off)
    for name in ("pose_max_distance", "pose_max_angle", "pose_hold_off", "return_time"):
        _finite_nonnegative(f"faults.detection.{name}", getattr(d, name))
    _finite_positive("faults.detection.bias_observer_gain", d.bias_observer_gain)
    _require(d.bias_observer_gain * s.controller.control_period < 1.0, "faults.detection.bias_observer_gain",
             d.bias_observer_gain, "times controller.control_period must be below 1 (the discrete observer)")
    _finite_positive("faults.detection.bias_sigmas", d.bias_sigmas)
    _require(len(d.bias_tare) == 2 and 0 <= d.bias_tare[0] < d.bias_tare[1] and (
        not d.bias_check or d.bias_tare[1] < s.duration),
             "faults.detection.bias_tare", d.bias_tare, "must be [start, end) within the run, 0 <= start < end")


def validate(scenario, *, fault_kinds=None):
    """Raises ScenarioError naming the first field of the shared sections
    whose value cannot run (not the controller's own section).

    Args:
        fault_kinds: {signal: kinds} of ``faults.inject`` (None: no faults
            allowed).
    """
    s = scenario
    _finite_positive("duration", s.duration)
    _finite_positive("plant.time_step", s.plant.time_step)
    # Bounds that keep a run finite and the welds meaningful (a step of 1e-9 s
    # would take days; SAP's welds at more than 10 ms are no grasp).
    _require(1e-5 <= s.plant.time_step <= 0.01, "plant.time_step", s.plant.time_step,
             "must be in [1e-5, 0.01] s")
    _require(
        s.plant.discrete_contact_approximation == "sap",
        "plant.discrete_contact_approximation", s.plant.discrete_contact_approximation,
        "the weld constraints and the friction pads of the grasps need 'sap'",
    )
    _require(s.task_space in TASK_SPACES, "task_space", s.task_space, f"must be one of {TASK_SPACES}")
    _validate_arms(s)
    validate_grasps(s, squeeze_modes=SQUEEZE_MODES, squeeze_limits=SQUEEZE_LIMITS)
    _validate_object(s.object, s.task_space)
    _validate_trajectory(s.trajectory)
    _validate_controller(s)
    _validate_reliability(s)
    _validate_faults(s, fault_kinds or {})
    _finite_positive("visualization.publish_period", s.visualization.publish_period)
    _require(s.visualization.publish_period >= 1e-3, "visualization.publish_period",
             s.visualization.publish_period, "must be >= 1e-3 s (1000 frames a second)")
    _require(math.isfinite(s.log_period) and s.log_period >= 0, "log_period", s.log_period, "must be >= 0")
    _require(s.log_period == 0 or s.log_period >= s.plant.time_step * (1 - 1e-9), "log_period",
             s.log_period, f"must be 0 (every control period) or >= plant.time_step = {s.plant.time_step:g} s")
