"""The scenario: one dataclass tree that says everything a run needs.

Loaded from a named scenario or a file, then overridden by
``--scenario-text`` (the house style of Drake's ``hardware_sim``), by
``load_scenario_texts``: the schema's own typed reader
(``diagrams/config/typed_yaml.py``, Drake's ``yaml_load_typed`` semantics)
that names an unknown key, or a value of the wrong type, by its dotted path.
Defaults are the reference scenario of docs/scenarios.md (the paper's
experiment, K §6). The values are checked afterwards (``diagrams/config/
validation.py``, and the selected controller's section by its registry
entry), each refusal naming the field and the value.

The controller's parameters live in the section named after it
(``controller.hold``, ``controller.kawasaki``, ``controller.choi``, or the
section of a controller a user registers) beside the shared
``control_period`` and ``internal_force``; which sections exist is the
controller registry's to say, so the loader here takes their types as an
argument and ``load_scenario`` (the function to call) lives above the
registry, in ``diagrams/run/scenarios.py``. Per-arm data are maps keyed by
arm name (``EVERY_ARM``, "all", for every arm not named).

``scenario_yaml`` writes the resolved scenario back: every output folder
holds it as ``scenario.yaml``.
"""

import copy
import copyreg
import dataclasses as dc
import difflib
import math
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from pydrake.multibody.plant import MultibodyPlantConfig

from coopmanip.diagrams.config.checks import EVERY_ARM
from coopmanip.diagrams.config.controller import M_ENTRIES, ControllerConfig
from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.faults import FaultsConfig
from coopmanip.diagrams.config.grasp import GraspConfig, ObjectFrictionConfig
from coopmanip.diagrams.config.typed_yaml import TypedReader, dump_yaml, plain_data
from coopmanip.systems.common.task_space import TASK_SPACES

SCENARIO_DIR = Path(str(resources.files("coopmanip.diagrams.scenarios")))
DEFAULT_SCENARIO = "kawasaki_experiment"


def _plant_config(fields):
    return MultibodyPlantConfig(**fields)


# A scenario pickles (Dask ships scenarios; so does multiprocessing); Drake's
# bound MultibodyPlantConfig does not by itself: it pickles as its fields.
copyreg.pickle(MultibodyPlantConfig, lambda config: (_plant_config, (plain_data(config),)))


@dc.dataclass
class ArmConfig:
    # Name of the arm; prefixes every port of the arm ("{name}.actuation").
    name: str = "arm_a"
    # The arm's model file (docs/adding_an_arm.md): a URDF or SDFormat file,
    # as a package:// URL or a path. package://coop/... is a file under the
    # project's models/ (the planar arms: package://coop/arms/arm_a.sdf);
    # package://example-robot-data/... a robot of the installed
    # example-robot-data, e.g. the UR3, UR5 and UR10 of
    # package://example-robot-data/robots/ur_description/urdf/ (ur3_robot.urdf,
    # ur5_robot.urdf, ur10_robot.urdf). The station reads it in memory
    # (collisions dropped, joints off the chain to the tool frame welded,
    # systems/arms/model_text.py) and welds a massless wrist sensor body at the
    # grasp frame (systems/arms/arm_model.py).
    model: str = "package://coop/arms/arm_a.sdf"
    # Pose of the arm's base (the model's root link) in the world: planar
    # (x, z) in metres; spatial (x, y, z, roll, pitch, yaw), metres and
    # radians (roll-pitch-yaw as in GraspConfig.orientation).
    base: list[float] = dc.field(default_factory=lambda: [-0.12, 0.0])
    # The frame of the model the grasp frame is fixed to (a link, or an
    # SDFormat <frame>): the UR files' and the planar arms' "tool0".
    tool_frame: str = "tool0"
    # The grasp frame (the wrist sensor frame; in 3-D its z axis points into
    # the object) in the tool frame: (x, y, z, roll, pitch, yaw), metres and
    # radians; empty: the tool frame itself.
    tool_offset: list[float] = dc.field(default_factory=list)
    # Where the arm holds the object.
    grasp: GraspConfig = dc.field(default_factory=GraspConfig)
    # Elbow branch of the planar arms' closed-form inverse kinematics: "up"
    # puts the elbow above the base-to-wrist line, "down" below it. Other
    # arms take their branch from `ik_guess`.
    elbow: str = "up"
    # Joint positions (rad) the start's inverse kinematics (damped least
    # squares) starts from, which picks the branch; empty: the middle of the
    # model's joint ranges (0 for an unlimited joint). The desired-path check
    # follows the branch of the start. Planar arms with the closed form do
    # not need one.
    ik_guess: list[float] = dc.field(default_factory=list)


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
    # Model file of the grasped object; spatial: its visual box is resized
    # to `size`.
    model: str = "package://coop/objects/block.sdf"
    # Mass (kg) of the object; overrides the model file.
    mass: float = 0.05
    # Moment of inertia (kg m^2) about the object frame's y axis through the
    # centre of mass (in the plane: the axis of the object's rotations);
    # 0 means that of the solid box of `size` and `mass`.
    inertia: float = 0.0
    # Box size (x, y, z) in metres, in the object frame: the solid box's
    # inertia and its picture (the planar block: 30 x 20 x 30 mm, 20 mm
    # deep along y).
    size: list[float] = dc.field(default_factory=lambda: [0.03, 0.02, 0.03])
    # Initial object pose, at rest: a pose vector of the task space, planar
    # r_o = (x, z, theta), spatial (x, y, z, roll, pitch, yaw) of the centre
    # of mass, metres and radians.
    initial_pose: list[float] = dc.field(default_factory=lambda: [0.0, 0.12, 0.0])
    # The faces' friction, met by friction grasps' pads (unused by welds).
    friction: ObjectFrictionConfig = dc.field(default_factory=ObjectFrictionConfig)

    def inertia_tensor(self):
        """The inertia tensor (3 x 3) about the centre of mass, in the object
        frame: the solid box of ``size`` and ``mass``, its y moment replaced
        by ``inertia`` when that is given."""
        x, y, z = self.size
        m = self.mass
        I_yy = self.inertia if self.inertia > 0.0 else m * (x * x + z * z) / 12.0
        return np.diag([m * (y * y + z * z) / 12.0, I_yy, m * (x * x + y * y) / 12.0])


@dc.dataclass
class TrajectoryConfig:
    # Desired object motion: "circle" (docs/scenarios.md) or "hold" (stay at the start).
    type: str = "circle"
    # Circle radius (m): p^d = p_0 + R (cos(phi) - 1, sin(phi)).
    radius: float = 0.015
    # Time (s) for one revolution; phi follows a minimum-jerk profile 0 -> 2 pi.
    period: float = 3.0
    # Number of revolutions; after the last the reference rests at p_0.
    revolutions: int = 5
    # [A]: the object turns by A sin(phi) along the circle (rad; planar theta, spatial
    # yaw). Empty: the scene's (planar 0, the paper's path; spatial 0.2).
    turn_amplitude: list[float] = dc.field(default_factory=list)


@dc.dataclass
class SensorConfig:
    # What the controllers read, corrupted between the ideal station and them
    # (diagrams/station/hardware.py); the log keeps both ("measured.{port}" beside the
    # true "{port}"). Per-arm entries are maps keyed by arm name, where
    # "all" applies to every arm not named; every entry may be empty (that
    # effect off).
    # Seed of every noise source: the same scenario and seed repeat a run
    # bit for bit.
    random_seed: int = 0
    # Standard deviation of the white noise on each wrist wrench F_i (one
    # entry per wrench entry of the task space: planar (f_x, f_z, n), spatial
    # (f, n); N and N m), per arm. One independent Gaussian sample per
    # control period.
    wrench_noise_std: dict[str, list[float]] = dc.field(default_factory=dict, metadata=M_ENTRIES)
    # Constant bias added to each wrist wrench (entries as above), per arm.
    wrench_bias: dict[str, list[float]] = dc.field(default_factory=dict, metadata=M_ENTRIES)
    # Joint encoder resolution (rad): the measured q is resolution *
    # round(q / resolution); 0 is ideal. Joint velocities are not quantized.
    encoder_resolution: float = 0.0
    # Standard deviation of the white noise on each entry of the measured
    # object pose vector (planar (x, z, theta); spatial (x, y, z, roll,
    # pitch, yaw): m and rad), one sample per control period.
    object_pose_noise_std: list[float] = dc.field(default_factory=list)
    # Delay (s) of the object-state measurement (pose and velocity): a whole
    # number of control periods; 0 is none.
    object_pose_delay: float = 0.0


@dc.dataclass
class ActuatorConfig:
    # Joint torque limits (N m), |tau_j| <= limit, one entry per joint, per
    # arm (keyed by arm name, "all" for every arm not named); an entry 0
    # means no limit on that joint; an arm not given has none. The summary
    # reports when and where the commanded torque exceeded them.
    torque_limit: dict[str, list[float]] = dc.field(default_factory=dict)


@dc.dataclass
class PlantFrictionConfig:
    # Coulomb friction (N m) of the simulated arms' joints, not in their model
    # files (so unmodelled for every controller): one entry per joint, per
    # arm (keyed by arm name, "all" for every arm not named).
    coulomb: dict[str, list[float]] = dc.field(default_factory=dict)
    # Velocity scale v_s (rad/s) of the smoothed sign: tau_j = -F_c
    # tanh(v_j / v_s) (systems/hardware/coulomb_friction.py).
    velocity_scale: float = 0.01


@dc.dataclass
class GuardConfig:
    # Stop the run, keeping its log marked incomplete (exit code 1), when any
    # state is NaN or infinite, a grasp drifts past `max_grasp_violation`,
    # the object strays from its desired path, a commanded torque is not
    # finite or far past what the actuator can give, or the object estimate
    # leaves physical bounds (diagrams/run/guard.py). A limit of 0 is off.
    enabled: bool = True
    # Largest distance (m) between a wrist sensor frame and its grasp point
    # on the block (the weld holds it to micrometres).
    max_grasp_violation: float = 0.005
    # Simulated time (s) between two checks.
    check_period: float = 0.01
    # Largest distance (m) of the object from its desired position, for a
    # controller that has a desired object path (its "trajectory" system):
    # ten times the worst of the shipped runs (about 1.3 mm).
    max_position_error: float = 0.015
    # Largest angle (rad) of the object from its desired angle (the shipped
    # runs stay below 1 mrad).
    max_angle_error: float = 0.2
    # A commanded joint torque beyond this many times its actuator limit
    # (actuators.torque_limit) stops the run; the actuator clips at 1 times.
    max_torque_over_limit: float = 10.0
    # Largest commanded joint torque (N m) of a joint without a limit: a
    # hundred times what the shipped runs command (under 1 N m).
    max_torque: float = 100.0
    # The object mass estimate (kg) must stay within
    # [-min_mass_estimate_ratio, max_mass_estimate_ratio] times the true
    # mass (the adaptive estimate starts at 0 and may dip below it).
    min_mass_estimate_ratio: float = 1.0
    max_mass_estimate_ratio: float = 100.0
    # Tracking is checked from this time (s) on: the first samples of a run
    # are the grasp settling, not a departure from the path.
    tracking_check_start: float = 0.0
    # A friction grasp's pad slipping on its face since the grasp closed:
    # tangential distance (m) and twist about the normal (rad) that stop the
    # run (the shipped friction runs slip micrometres).
    max_pad_slip: float = 0.001
    max_pad_twist: float = 0.05
    # Stop when a joint passes its model file's position limit (ArmKind.position_limits).
    joint_limits: bool = True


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
    # The task space (systems/common/task_space.py): "planar" (arms and object in
    # the x-z plane, r = (x, z, theta)) or "spatial" (6-DOF arms, the object
    # on a free joint, r = (p, roll-pitch-yaw); docs/conventions.md). It
    # sets the length of every pose, grasp and wrench field.
    task_space: str = "planar"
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
    # Injected hardware faults and their detection.
    faults: FaultsConfig = dc.field(default_factory=FaultsConfig)
    # Replay and live view.
    visualization: VisualizationConfig = dc.field(default_factory=VisualizationConfig)
    # Period (s) of the signal log; zero (automatic) means every control
    # period, or for a long run the smallest multiple of it that keeps the
    # log within 120,000 samples (a 10-minute run at 0.5 ms: every 5 ms;
    # diagrams/run/build.py logging_period). The log streams to disk during the
    # run, so memory stays flat; log.npz costs about 1 kB a sample.
    log_period: float = 0.0

    def arm_names(self):
        return [arm.name for arm in self.arms]



# Keys of the schema before the controller sections (old path -> new path).
_MOVED_KEYS = {
    "controller.hold_damping": "controller.hold.arm_damping",
    "controller.hold_stiffness": "controller.hold.arm_stiffness",
    **{f"controller.{key}": f"controller.choi.{key}" for key in (
        "mode", "decoupling", "arm_damping", "arm_stiffness", "object_damping", "object_stiffness",
        "schedule")},
    "faults.detection.spatial_max_wrench": "faults.detection.max_wrench",
    "faults.detection.spatial_max_jump": "faults.detection.max_jump",
}
# Per-arm fields that were lists in arm order and are maps keyed by arm name.
_PER_ARM_MAPS = (
    "controller.internal_force", "controller.choi.schedule.approach_offset", "sensors.wrench_noise_std",
    "sensors.wrench_bias", "actuators.torque_limit", "plant_friction.coulomb",
)


def task_space_of(scenario):
    """The task-space object (systems/common/task_space.py: PLANAR or
    SPATIAL) that ``scenario.task_space`` names."""
    return TASK_SPACES[scenario.task_space]


def per_arm(mapping, arm_names):
    """{arm: np.ndarray or None} of a per-arm map (``EVERY_ARM`` for the rest)."""
    default = mapping.get(EVERY_ARM)
    out = {}
    for name in arm_names:
        value = mapping.get(name, default)
        out[name] = None if value is None else np.asarray(value, dtype=float)
    return out


def stacked_per_arm(mapping, arm_names, size):
    """A per-arm map as one vector in arm order, zeros where an arm has none."""
    values = per_arm(mapping, arm_names)
    return np.concatenate([np.zeros(size) if values[name] is None else values[name] for name in arm_names])


def named_scenarios():
    """Returns the names of the shipped scenarios."""
    return sorted(path.stem for path in SCENARIO_DIR.glob("*.yaml"))


def scenario_source(*, name=None, filename=None):
    """(text, source) of a shipped scenario's or a file's YAML; with neither,
    the default named scenario.

    Raises:
        ScenarioError: both given, no such name (with the nearest), no such
            file, or a file that cannot be read.
    """
    if name is not None and filename is not None:
        raise ScenarioError("scenario", (name, filename), "give a name or a file, not both")
    if filename is None:
        name = name or DEFAULT_SCENARIO
        filename = SCENARIO_DIR / f"{name}.yaml"
        if not filename.exists():
            close = difflib.get_close_matches(name, named_scenarios(), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ScenarioError("scenario", name, f"no such named scenario{hint} "
                                f"(have: {', '.join(named_scenarios())})")
    filename = Path(filename)
    if not filename.is_file():
        raise ScenarioError("scenario_file", str(filename), "no such file")
    try:
        return filename.read_text(), str(filename)
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError("scenario_file", str(filename), f"cannot be read ({e})") from None


def load_scenario_texts(texts, *, section_types, defaults=None):
    """``defaults`` (default ``Scenario()``) overridden by each YAML text in
    turn; not validated.

    The pure loader: the caller gives the controllers' section types
    (``{name: config dataclass}``, the registry's:
    ``diagrams/run/scenarios.py`` ``load_scenario`` is the function to call).

    Args:
        texts: [(text, source)], ``source`` what to call the text in an
            error (a file name or an option).

    Raises:
        ScenarioError: naming the source (with line and column) of YAML that
            does not parse, the dotted path of an unknown or moved key (with
            the nearest valid name), or of a value of the wrong type (what
            was expected: a list's length is the task space's).
    """
    scenario = copy.deepcopy(defaults) if defaults is not None else Scenario()
    parsed = [(parse_yaml(text, source=source), text, source) for text, source in texts]
    task_space = scenario.task_space
    for data, _, _ in parsed:
        if isinstance(data, dict) and isinstance(data.get("task_space"), str):
            task_space = data["task_space"]
    # The task space's lengths, for the fields whose metadata names a size.
    sizes = TASK_SPACES.get(task_space)
    for data, text, source in parsed:
        if data is None:
            continue
        if not isinstance(data, dict):
            raise ScenarioError(source, _snippet(text),
                                f"must be a YAML mapping of scenario fields, not a {type(data).__name__}")
        reader = TypedReader(source=source, section_types=section_types, moved=_MOVED_KEYS,
                             keyed_maps={path: "arm name" for path in _PER_ARM_MAPS},
                             sizes=lambda attribute: getattr(sizes, attribute, None))
        scenario = reader.merge(scenario, data)
    for name, kind in section_types.items():
        if not isinstance(scenario.controller.sections.get(name), kind):
            scenario.controller.sections[name] = kind()
    return scenario


def scenario_data(scenario):
    """The scenario as plain YAML data (dicts, lists, scalars), every field
    and every controller section included."""
    return plain_data(scenario)


def scenario_yaml(scenario, *, header=None):
    """The resolved scenario as YAML: every field after every file and
    overlay, loadable as it is (``coop simulate --scenario-file``)."""
    comment = "".join(f"# {line}\n" for line in (header or "").splitlines())
    return comment + dump_yaml(scenario_data(scenario))


def _snippet(text):
    return text if len(text) < 80 else text[:77] + "..."


def parse_yaml(text, *, source):
    """The YAML ``text`` as plain data; a syntax error names line and column."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ScenarioError(source, _snippet(text), f"is not valid YAML{where}: {problem}") from None
