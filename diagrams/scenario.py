"""The scenario: one dataclass tree that says everything a run needs.

Loaded with Drake's ``yaml_load_typed`` from a named scenario or a file, then
overridden by ``--scenario-text`` (the house style of Drake's ``hardware_sim``).
Defaults are the reference scenario of SPEC §3 (the paper's experiment, K §6).
Unknown keys are rejected by the loader; bad values by ``validate``, which names
the field and the value.
"""

import dataclasses as dc
import math
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
DEFAULT_SCENARIO = "kawasaki_experiment"


class ScenarioError(ValueError):
    """A scenario field holds a value the project cannot run with."""

    def __init__(self, field, value, why):
        super().__init__(f"scenario field '{field}' = {value!r}: {why}")
        self.field = field
        self.value = value


@dc.dataclass
class GraspConfig:
    # Grasp point C_i in the object frame, (x, z) in metres: p_oci^O of SPEC §2.
    position: list[float] = dc.field(default_factory=lambda: [-0.022, 0.0])
    # Angle (rad) of the wrist sensor frame relative to the object frame: 0 for
    # a hand whose last link points along +x of the object, pi for one pointing
    # along -x.
    angle: float = 0.0


@dc.dataclass
class ArmConfig:
    # Name of the arm; prefixes every port of the arm ("{name}.actuation").
    name: str = "arm_a"
    # The arm's model file, a package:// URL into models/.
    model: str = "package://coop/arms/arm_a.sdf"
    # Position (x, z) in metres of the arm's base (joint 1) in the world.
    base: list[float] = dc.field(default_factory=lambda: [-0.12, 0.0])
    # Where the arm holds the object.
    grasp: GraspConfig = dc.field(default_factory=GraspConfig)
    # Elbow branch of the initial inverse kinematics: "up" puts the elbow
    # above the base-to-wrist line, "down" below it.
    elbow: str = "up"


def _default_arms():
    return [
        ArmConfig(),
        ArmConfig(
            name="arm_b",
            model="package://coop/arms/arm_b.sdf",
            base=[0.12, 0.0],
            grasp=GraspConfig(position=[0.022, 0.0], angle=math.pi),
        ),
    ]


@dc.dataclass
class ObjectConfig:
    # Model file of the grasped object.
    model: str = "package://coop/objects/block.sdf"
    # Mass (kg) of the object; overrides the model file.
    mass: float = 0.05
    # Rotational inertia (kg m^2) about the in-plane axis through the centre
    # of mass; zero or less means that of a solid box of `size` and `mass`.
    inertia: float = 0.0
    # Box size (x, z, depth along y) in metres, used for the default inertia.
    size: list[float] = dc.field(default_factory=lambda: [0.03, 0.03, 0.02])
    # Initial object pose r_o = (x, z, theta) in metres and radians, at rest.
    initial_pose: list[float] = dc.field(default_factory=lambda: [0.0, 0.12, 0.0])

    def rotational_inertia(self):
        if self.inertia > 0.0:
            return self.inertia
        a, c = self.size[0], self.size[1]
        return self.mass * (a * a + c * c) / 12.0


@dc.dataclass
class TrajectoryConfig:
    # Desired object motion: "circle" (SPEC §3) or "hold" (stay at the start).
    type: str = "circle"
    # Circle radius (m): p^d = p_0 + R (cos(phi) - 1, sin(phi)).
    radius: float = 0.015
    # Time (s) for one revolution; phi follows a minimum-jerk profile 0 -> 2 pi.
    period: float = 3.0
    # Number of revolutions; after the last the reference rests at p_0.
    revolutions: int = 5


@dc.dataclass
class RobustAdaptationConfig:
    # "none" (the paper's laws K 15, K 28), "sigma_modification"
    # (sigma^' = -Gamma (Y^T s + sigma_gain (sigma^ - sigma^(0)))) or
    # "projection" (each estimate clipped into a box after every update);
    # systems/robust_adaptation.py.
    type: str = "none"
    # sigma-modification gains for sigma_o = (m, I), in units of Y^T s per
    # unit of parameter: Gamma_o * object_sigma_gain is the leakage rate
    # (1/s). The mass gain biases m^ low by the factor
    # 1 / (1 + sigma_m K_o / g^2) (0.9 % for 0.3 with K_o = 3); the inertia,
    # which the circle does not excite, needs a larger one.
    object_sigma_gain: list[float] = dc.field(default_factory=lambda: [0.3, 100.0])
    # sigma-modification gain for every arm's sigma_i; Gamma_i times it is
    # the leakage rate (1/s).
    arm_sigma_gain: float = 1.0
    # Projection box of sigma_o = (m, I): lower and upper bounds (kg, kg m^2).
    object_lower: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    object_upper: list[float] = dc.field(default_factory=lambda: [1.0, 1e-4])
    # Projection box of every arm parameter: within +-arm_bound of its
    # initial estimate (the parameters' units differ: kg m^2, kg m, N m s, N m).
    arm_bound: float = 0.1


@dc.dataclass
class KawasakiGains:
    # Variant: "adaptive" (K §3), "adaptive_object" (K §4), "known" (K §5),
    # "sensorless" (K §3 without the force terms of K 23, the paper's ref. 15).
    variant: str = "adaptive"
    # Arm feedback gain K_i (K 26), task-space diagonal (x, z, theta).
    arm_gain: list[float] = dc.field(default_factory=lambda: [500.0, 500.0, 5.0])
    # Reference-velocity gain rho (K 13, K 23).
    rho: float = 100.0
    # Object feedback gain K_o (K 14), diagonal (x, z, theta); not in the paper.
    object_gain: list[float] = dc.field(default_factory=lambda: [3.0, 3.0, 0.03])
    # Object adaptation gain Gamma_o (K 15), diagonal for sigma_o = (m, I).
    object_adaptation_gain: list[float] = dc.field(default_factory=lambda: [0.01, 0.001])
    # Arm adaptation gain Gamma_i (K 28): every diagonal element.
    arm_adaptation_gain: float = 0.001
    # Force gain Omega_i (K 23), diagonal (x, z, theta), in (m/s)/N.
    force_gain: list[float] = dc.field(default_factory=lambda: [1e-3, 1e-3, 0.1])
    # Force-integral gain Psi_i (K 23), diagonal, in (m/s)/(N s).
    force_integral_gain: list[float] = dc.field(default_factory=lambda: [1.0, 1.0, 10.0])
    # Time constant (s) of the first-order filter giving dF/dt for K 23.
    force_filter_time_constant: float = 0.005
    # Initial object estimate sigma_o^(0) = (m, I) in kg and kg m^2. Empty: the
    # paper's zeros for the adaptive variants, the true values for "known".
    # Given, every variant starts from it ("known" then keeps a wrong model).
    object_initial_estimate: list[float] = dc.field(default_factory=list)
    # Robust modification of the adaptation laws K 15 and K 28 (off by
    # default, as in the paper).
    robust: RobustAdaptationConfig = dc.field(default_factory=RobustAdaptationConfig)


@dc.dataclass
class ChoiScheduleConfig:
    # Joint offsets (rad) of the arms at t = 0 from their grasp configuration,
    # 3 per arm in arm order (modes "open" and "switch": the arms start free).
    approach_offset: list[float] = dc.field(
        default_factory=lambda: [0.25, -0.3, 0.2, -0.25, 0.3, -0.2]
    )
    # Time (s) of the minimum-jerk joint motion from the start to the grasp
    # configuration (modes "open" and "switch").
    approach_time: float = 1.0
    # Time (s) at which the grasp closes (mode "switch"): weld constraints on,
    # fixture released, closed-chain gains.
    grasp_time: float = 1.5
    # Object goal pose (x, z, theta) in m and rad (mode "switch").
    goal_pose: list[float] = dc.field(default_factory=lambda: [0.02, 0.135, 0.15])
    # Start time (s) and duration (s) of the minimum-jerk carry to the goal.
    carry_start: float = 2.0
    carry_time: float = 1.5


@dc.dataclass
class ControllerConfig:
    # "none" (zero torque), "hold" (gravity and object-weight compensation,
    # static force distribution), "kawasaki" (K), "choi" (C).
    type: str = "hold"
    # Control period (s) of the discrete controllers (the experiment's 0.5 ms).
    control_period: float = 5e-4
    # Desired internal force f_int^d (K 17), 3 per arm in arm order; empty
    # means zero. Only its part in the null space of W acts.
    internal_force: list[float] = dc.field(default_factory=list)
    # Joint-space damping (N m s/rad) of the hold controller about its start.
    hold_damping: float = 0.5
    # Joint-space stiffness (N m/rad) of the hold controller about its start.
    hold_stiffness: float = 5.0
    # Gains of the Kawasaki et al. controllers.
    kawasaki: KawasakiGains = dc.field(default_factory=KawasakiGains)
    # Choi (C 8-12, systems/choi_controller.py). Diagonal joint damping of
    # each arm, k_11 = k_22 = diag(arm_damping) (N m s/rad), one per joint.
    arm_damping: list[float] = dc.field(default_factory=lambda: [0.3, 0.3, 0.3])
    # Choi: diagonal joint stiffness g_11 = g_22 = diag(arm_stiffness) (N m/rad).
    arm_stiffness: list[float] = dc.field(default_factory=lambda: [2.0, 2.0, 2.0])
    # Choi: object damping D_o (N s/m, N s/m, N m s/rad), a task-space damper
    # on the object pose error; object-column blocks k_i3 = J_i^T (W^+)_i D_o.
    object_damping: list[float] = dc.field(default_factory=lambda: [80.0, 80.0, 1.0])
    # Choi: object stiffness K_o (N/m, N/m, N m/rad); g_i3 = J_i^T (W^+)_i K_o.
    # Negative entries are accepted (the analysis can cross the stability
    # boundary); they make the loop unstable.
    object_stiffness: list[float] = dc.field(default_factory=lambda: [500.0, 500.0, 5.0])
    # Choi: "arm_arm" decouples the arms from each other (C 10-11),
    # "arm_object" decouples arm 1 from the object instead (C 12).
    decoupling: str = "arm_arm"
    # Choi: "closed" (object grasped, closed-chain gains), "open" (free arms,
    # object in its fixture, off-diagonal gains zero), "switch" (free arms to
    # the grasp, grasp, carry; see `schedule`). "open" and "switch" start with
    # the grasp released (weld constraints off, the block in its fixture).
    mode: str = "closed"
    # Choi: timing of the free approach, the grasp and the carry.
    schedule: ChoiScheduleConfig = dc.field(default_factory=ChoiScheduleConfig)


@dc.dataclass
class SensorConfig:
    # What the controllers read, corrupted between the ideal station and them
    # (diagrams/sensors.py); the log keeps both ("measured.{port}" beside the
    # true "{port}"). Every list may be empty (that effect off).
    # Seed of every noise source: the same scenario and seed repeat a run
    # bit for bit.
    random_seed: int = 0
    # Standard deviation of the white noise on each wrist wrench F_i =
    # (f_x, f_z, n) in N, N, N m: 3 entries (every arm) or 3 per arm in arm
    # order. One independent Gaussian sample per control period.
    wrench_noise_std: list[float] = dc.field(default_factory=list)
    # Constant bias added to each wrist wrench, same layout as the noise.
    wrench_bias: list[float] = dc.field(default_factory=list)
    # Joint encoder resolution (rad): the measured q is resolution *
    # round(q / resolution); 0 is ideal. Joint velocities are not quantized.
    encoder_resolution: float = 0.0
    # Standard deviation of the white noise on the measured object pose
    # (x, z, theta) in m, m, rad, one sample per control period.
    object_pose_noise_std: list[float] = dc.field(default_factory=list)
    # Delay (s) of the object-state measurement (pose and velocity): a whole
    # number of control periods; 0 is none.
    object_pose_delay: float = 0.0


@dc.dataclass
class ActuatorConfig:
    # Joint torque limits (N m), |tau_j| <= limit: one entry per joint (every
    # arm alike) or one per joint of every arm in arm order; an entry 0 means
    # no limit on that joint; empty means no limits. The summary reports
    # when and where the commanded torque exceeded them.
    torque_limit: list[float] = dc.field(default_factory=list)


@dc.dataclass
class PlantFrictionConfig:
    # Coulomb friction (N m) of the simulated arms' joints, not in their model
    # files (so unmodelled for every controller): one entry per joint (every
    # arm alike) or one per joint of every arm in arm order; empty is none.
    coulomb: list[float] = dc.field(default_factory=list)
    # Velocity scale v_s (rad/s) of the smoothed sign: tau_j = -F_c
    # tanh(v_j / v_s) (systems/coulomb_friction.py).
    velocity_scale: float = 0.01


@dc.dataclass
class GuardConfig:
    # Stop the run, keeping its log marked incomplete, when any state is NaN
    # or infinite or a grasp drifts past `max_grasp_violation`.
    enabled: bool = True
    # Largest distance (m) between a wrist sensor frame and its grasp point
    # on the block (the weld holds it to micrometres).
    max_grasp_violation: float = 0.005
    # Simulated time (s) between two checks.
    check_period: float = 0.01


@dc.dataclass
class VisualizationConfig:
    # Record a meshcat replay (recording.html) of the run.
    record: bool = True
    # Period (s) of the replay frames.
    publish_period: float = 1.0 / 32.0


@dc.dataclass
class Scenario:
    # Name of the scenario, for the summary.
    name: str = DEFAULT_SCENARIO
    # Simulated time (s).
    duration: float = 15.0
    # The plant: discrete SAP MultibodyPlant (weld constraints need SAP).
    plant: MultibodyPlantConfig = dc.field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=5e-4, discrete_contact_approximation="sap"
        )
    )
    # The arms, in order; at least two.
    arms: list[ArmConfig] = dc.field(default_factory=_default_arms)
    # The grasped object.
    object: ObjectConfig = dc.field(default_factory=ObjectConfig)
    # The desired object motion.
    trajectory: TrajectoryConfig = dc.field(default_factory=TrajectoryConfig)
    # The controller.
    controller: ControllerConfig = dc.field(default_factory=ControllerConfig)
    # Sensor noise, bias, quantization and delay.
    sensors: SensorConfig = dc.field(default_factory=SensorConfig)
    # Actuator torque limits.
    actuators: ActuatorConfig = dc.field(default_factory=ActuatorConfig)
    # Unmodelled joint friction of the simulated arms.
    plant_friction: PlantFrictionConfig = dc.field(default_factory=PlantFrictionConfig)
    # The divergence guard.
    guard: GuardConfig = dc.field(default_factory=GuardConfig)
    # Replay and live view.
    visualization: VisualizationConfig = dc.field(default_factory=VisualizationConfig)
    # Period (s) of the signal log; zero means every control period.
    log_period: float = 0.0

    def arm_names(self):
        return [arm.name for arm in self.arms]


CONTROLLER_TYPES = ("none", "hold", "kawasaki", "choi")
CHOI_DECOUPLINGS = ("arm_arm", "arm_object")
CHOI_MODES = ("closed", "open", "switch")
KAWASAKI_VARIANTS = ("adaptive", "adaptive_object", "known", "sensorless")
TRAJECTORY_TYPES = ("circle", "hold")
ROBUST_ADAPTATION_TYPES = ("none", "sigma_modification", "projection")


def named_scenarios():
    """Returns the names of the shipped scenarios."""
    return sorted(path.stem for path in SCENARIO_DIR.glob("*.yaml"))


def load_scenario(*, name=None, filename=None, text=None):
    """Loads a scenario from a shipped name or a file, then applies ``text``.

    With neither ``name`` nor ``filename``, loads the default named scenario.
    ``text`` is one YAML string or a list of them, applied in order. The
    result is validated.
    """
    if name is not None and filename is not None:
        raise ScenarioError("scenario", (name, filename), "give a name or a file, not both")
    if filename is None:
        name = name or DEFAULT_SCENARIO
        filename = SCENARIO_DIR / f"{name}.yaml"
        if not filename.exists():
            raise ScenarioError(
                "scenario", name, f"no such named scenario (have: {', '.join(named_scenarios())})"
            )
    filename = Path(filename)
    if not filename.exists():
        raise ScenarioError("scenario_file", str(filename), "no such file")
    scenario = _load(filename=str(filename), defaults=Scenario())
    for overlay in [text] if isinstance(text, str) else (text or []):
        if overlay:
            scenario = _load(data=overlay, defaults=scenario)
    validate(scenario)
    return scenario


def _load(*, defaults, **source):
    try:
        return yaml_load_typed(defaults=defaults, **source)
    except RuntimeError as e:
        # Drake's loader names the unknown key or the ill-typed field.
        raise ScenarioError("yaml", source.get("filename", source.get("data")), str(e)) from None
    except (TypeError, ValueError) as e:
        raise ScenarioError("yaml", source.get("filename", source.get("data")), str(e)) from None


def _require(condition, field, value, why):
    if not condition:
        raise ScenarioError(field, value, why)


def _finite_positive(field, value):
    _require(
        isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
        field, value, "must be a finite number > 0",
    )


def _vector(field, value, size, *, positive=False):
    _require(isinstance(value, (list, tuple, np.ndarray)), field, value, "must be a list")
    _require(len(value) == size, field, value, f"must have {size} entries")
    _require(all(math.isfinite(v) for v in value), field, value, "entries must be finite")
    if positive:
        _require(all(v > 0 for v in value), field, value, "entries must be > 0")


def _validate_choi(c):
    """The Choi fields of ControllerConfig (C 8-12)."""
    for field in ("arm_damping", "arm_stiffness", "object_damping", "object_stiffness"):
        _vector(f"controller.{field}", getattr(c, field), 3)
    _require(c.decoupling in CHOI_DECOUPLINGS, "controller.decoupling", c.decoupling,
             f"must be one of {CHOI_DECOUPLINGS}")
    _require(c.mode in CHOI_MODES, "controller.mode", c.mode, f"must be one of {CHOI_MODES}")
    w = c.schedule
    _vector("controller.schedule.approach_offset", w.approach_offset, 6)
    _finite_positive("controller.schedule.approach_time", w.approach_time)
    _finite_positive("controller.schedule.grasp_time", w.grasp_time)
    _require(w.grasp_time >= w.approach_time, "controller.schedule.grasp_time", w.grasp_time,
             "must not come before the approach ends (schedule.approach_time)")
    _vector("controller.schedule.goal_pose", w.goal_pose, 3)
    _require(math.isfinite(w.carry_start) and w.carry_start >= w.grasp_time,
             "controller.schedule.carry_start", w.carry_start, "must be >= schedule.grasp_time")
    _finite_positive("controller.schedule.carry_time", w.carry_time)


def _per_arm_vector(field, value, size, k, *, nonnegative=False):
    """An empty list, ``size`` entries (every arm) or ``size * k`` (arm order)."""
    _require(isinstance(value, (list, tuple, np.ndarray)), field, value, "must be a list")
    if len(value) == 0:
        return
    _require(len(value) in (size, size * k), field, value,
             f"must have {size} entries (every arm) or {size * k} ({size} per arm)")
    _vector(field, value, len(value))
    if nonnegative:
        _require(all(v >= 0 for v in value), field, value, "entries must be >= 0")


def _validate_robust(r):
    """controller.kawasaki.robust (systems/robust_adaptation.py)."""
    field = "controller.kawasaki.robust"
    _require(r.type in ROBUST_ADAPTATION_TYPES, f"{field}.type", r.type,
             f"must be one of {ROBUST_ADAPTATION_TYPES}")
    _vector(f"{field}.object_sigma_gain", r.object_sigma_gain, 2)
    _require(all(v >= 0 for v in r.object_sigma_gain), f"{field}.object_sigma_gain", r.object_sigma_gain,
             "entries must be >= 0")
    _require(math.isfinite(r.arm_sigma_gain) and r.arm_sigma_gain >= 0, f"{field}.arm_sigma_gain",
             r.arm_sigma_gain, "must be >= 0")
    _vector(f"{field}.object_lower", r.object_lower, 2)
    _vector(f"{field}.object_upper", r.object_upper, 2)
    _require(all(lo <= up for lo, up in zip(r.object_lower, r.object_upper)), f"{field}.object_upper",
             r.object_upper, f"must be >= object_lower {r.object_lower}")
    _finite_positive(f"{field}.arm_bound", r.arm_bound)


def _validate_reliability(s):
    """sensors, actuators, plant_friction, guard (diagrams/sensors.py, diagrams/guard.py)."""
    k = len(s.arms)
    n = 3  # joints per arm; station.py checks the models
    h = s.controller.control_period
    e = s.sensors
    _require(isinstance(e.random_seed, int) and 0 <= e.random_seed < 2**32, "sensors.random_seed",
             e.random_seed, "must be a whole number in [0, 2^32)")
    _per_arm_vector("sensors.wrench_noise_std", e.wrench_noise_std, 3, k, nonnegative=True)
    _per_arm_vector("sensors.wrench_bias", e.wrench_bias, 3, k)
    _require(math.isfinite(e.encoder_resolution) and 0 <= e.encoder_resolution <= 0.1,
             "sensors.encoder_resolution", e.encoder_resolution, "must be in [0, 0.1] rad (0: ideal)")
    if e.object_pose_noise_std:
        _vector("sensors.object_pose_noise_std", e.object_pose_noise_std, 3)
        _require(all(v >= 0 for v in e.object_pose_noise_std), "sensors.object_pose_noise_std",
                 e.object_pose_noise_std, "entries must be >= 0")
    d = e.object_pose_delay
    _require(math.isfinite(d) and 0 <= d <= 1.0, "sensors.object_pose_delay", d, "must be in [0, 1] s")
    _require(abs(d / h - round(d / h)) < 1e-6, "sensors.object_pose_delay", d,
             f"must be a whole number of control periods ({h:g} s)")
    _per_arm_vector("actuators.torque_limit", s.actuators.torque_limit, n, k, nonnegative=True)
    f = s.plant_friction
    _per_arm_vector("plant_friction.coulomb", f.coulomb, n, k, nonnegative=True)
    _finite_positive("plant_friction.velocity_scale", f.velocity_scale)
    g = s.guard
    _finite_positive("guard.max_grasp_violation", g.max_grasp_violation)
    _finite_positive("guard.check_period", g.check_period)


def validate(scenario):
    """Raises ScenarioError naming the first field whose value cannot run."""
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
        "the weld constraints of the grasp need 'sap'",
    )
    _require(len(s.arms) >= 2, "arms", [a.name for a in s.arms], "cooperative manipulation needs k >= 2 arms")
    names = s.arm_names()
    for i, arm in enumerate(s.arms):
        prefix = f"arms[{i}]"
        _require(bool(arm.name) and arm.name.isidentifier(), f"{prefix}.name", arm.name,
                 "must be a non-empty identifier")
        _require(arm.name != "object", f"{prefix}.name", arm.name, "'object' is the object's prefix")
        _require(arm.name not in names[:i], f"{prefix}.name", arm.name, "arm names must be unique")
        _require(arm.model.startswith("package://"), f"{prefix}.model", arm.model,
                 "must be a package:// URL")
        _vector(f"{prefix}.base", arm.base, 2)
        _vector(f"{prefix}.grasp.position", arm.grasp.position, 2)
        _require(math.isfinite(arm.grasp.angle), f"{prefix}.grasp.angle", arm.grasp.angle, "must be finite")
        _require(arm.elbow in ("up", "down"), f"{prefix}.elbow", arm.elbow, "must be 'up' or 'down'")
    o = s.object
    _finite_positive("object.mass", o.mass)
    _require(math.isfinite(o.inertia) and o.inertia >= 0, "object.inertia", o.inertia,
             "must be >= 0 (0: a solid box of object.size)")
    _vector("object.size", o.size, 3, positive=True)
    # A rigid body's principal moments obey the triangle inequality: the
    # in-plane one is at most the sum of the box's other two.
    a, c, depth = o.size
    bound = o.mass * (depth**2 + c**2) / 12.0 + o.mass * (a**2 + depth**2) / 12.0
    _require(o.inertia <= bound, "object.inertia", o.inertia,
             f"a {o.mass:g} kg body of object.size {list(o.size)} has at most {bound:.3g} kg m^2 "
             "(triangle inequality of its principal moments)")
    _vector("object.initial_pose", o.initial_pose, 3)
    t = s.trajectory
    _require(t.type in TRAJECTORY_TYPES, "trajectory.type", t.type, f"must be one of {TRAJECTORY_TYPES}")
    _require(math.isfinite(t.radius) and t.radius >= 0, "trajectory.radius", t.radius, "must be >= 0")
    _finite_positive("trajectory.period", t.period)
    _require(isinstance(t.revolutions, int) and t.revolutions >= 0, "trajectory.revolutions",
             t.revolutions, "must be a whole number >= 0")
    c = s.controller
    _require(c.type in CONTROLLER_TYPES, "controller.type", c.type, f"must be one of {CONTROLLER_TYPES}")
    _finite_positive("controller.control_period", c.control_period)
    _require(s.plant.time_step * (1 - 1e-9) <= c.control_period <= 0.1, "controller.control_period",
             c.control_period, f"must be in [plant.time_step = {s.plant.time_step:g}, 0.1] s")
    if c.internal_force:
        _vector("controller.internal_force", c.internal_force, 3 * len(s.arms))
    _require(math.isfinite(c.hold_damping) and c.hold_damping >= 0, "controller.hold_damping",
             c.hold_damping, "must be >= 0")
    _require(math.isfinite(c.hold_stiffness) and c.hold_stiffness >= 0, "controller.hold_stiffness",
             c.hold_stiffness, "must be >= 0")
    k = c.kawasaki
    _require(k.variant in KAWASAKI_VARIANTS, "controller.kawasaki.variant", k.variant,
             f"must be one of {KAWASAKI_VARIANTS}")
    _vector("controller.kawasaki.arm_gain", k.arm_gain, 3, positive=True)
    _finite_positive("controller.kawasaki.rho", k.rho)
    _vector("controller.kawasaki.object_gain", k.object_gain, 3, positive=True)
    _vector("controller.kawasaki.object_adaptation_gain", k.object_adaptation_gain, 2, positive=True)
    _finite_positive("controller.kawasaki.arm_adaptation_gain", k.arm_adaptation_gain)
    _vector("controller.kawasaki.force_gain", k.force_gain, 3, positive=True)
    _vector("controller.kawasaki.force_integral_gain", k.force_integral_gain, 3, positive=True)
    _finite_positive("controller.kawasaki.force_filter_time_constant", k.force_filter_time_constant)
    if k.object_initial_estimate:
        _vector("controller.kawasaki.object_initial_estimate", k.object_initial_estimate, 2)
        _require(all(v >= 0 for v in k.object_initial_estimate), "controller.kawasaki.object_initial_estimate",
                 k.object_initial_estimate, "a mass and an inertia cannot be negative")
    _validate_robust(k.robust)
    _validate_reliability(s)
    _validate_choi(c)
    if c.type == "choi":
        _require(len(s.arms) == 2, "arms", names, "Choi's scheme (C 1-12) is for two arms")
    _finite_positive("visualization.publish_period", s.visualization.publish_period)
    _require(s.visualization.publish_period >= 1e-3, "visualization.publish_period",
             s.visualization.publish_period, "must be >= 1e-3 s (1000 frames a second)")
    _require(math.isfinite(s.log_period) and s.log_period >= 0, "log_period", s.log_period, "must be >= 0")
    _require(s.log_period == 0 or s.log_period >= s.plant.time_step * (1 - 1e-9), "log_period",
             s.log_period, f"must be 0 (every control period) or >= plant.time_step = {s.plant.time_step:g} s")
