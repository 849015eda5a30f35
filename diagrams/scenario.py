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
    # Replay and live view.
    visualization: VisualizationConfig = dc.field(default_factory=VisualizationConfig)
    # Period (s) of the signal log; zero means every control period.
    log_period: float = 0.0

    def arm_names(self):
        return [arm.name for arm in self.arms]


CONTROLLER_TYPES = ("none", "hold", "kawasaki")
KAWASAKI_VARIANTS = ("adaptive", "adaptive_object", "known", "sensorless")
TRAJECTORY_TYPES = ("circle", "hold")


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


def validate(scenario):
    """Raises ScenarioError naming the first field whose value cannot run."""
    s = scenario
    _finite_positive("duration", s.duration)
    _finite_positive("plant.time_step", s.plant.time_step)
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
    _finite_positive("visualization.publish_period", s.visualization.publish_period)
    _require(math.isfinite(s.log_period) and s.log_period >= 0, "log_period", s.log_period, "must be >= 0")
