"""The station: k arms rigidly holding one object, with wrist sensors, planar or spatial.

``MakeStation(scenario)`` returns a ``Diagram`` holding a discrete SAP
``MultibodyPlant`` (docs/drake_notes.md) and its ``SceneGraph``. Each arm is
its arm kind (diagrams/station/arms.py, systems/arms/arm_kind.py): its model
file in memory, base welded where the scenario puts it, a massless wrist
sensor body welded at its grasp frame. The object and its joint are the task
space's scene, one dispatch by task-space name (``SCENES``):

- "planar": the block on a ``PlanarJoint`` (diagrams/station/planar_scene.py);
- "spatial": a box on a free joint (diagrams/station/spatial_scene.py).

The grasp is closed by one weld constraint per arm between its wrist sensor
body and the object at its grasp frame, or, for an arm whose
``grasp.kind`` is "friction", by a pad on the sensor body pressed against
the object's face (diagrams/station/pads.py: nothing else holds the
object); the initial arm configuration is solved from the object pose by
each arm kind's start IK, with its limit and conditioning checks, so that
every weld holds at t = 0 (every pad starts pressed in).

Exported ports, for every arm name ``{arm}``, with m = 3 (planar) or 6
(spatial) and n joints:

- ``{arm}.actuation`` (input, n joint torques),
- ``{arm}.state_estimated`` (q, q'),
- ``{arm}.wrench_measured`` (F_i, m entries, applied by the arm to the
  object at its grasp point, world frame, force first: planar
  (f_x, f_z, n), spatial (f, n); docs/conventions.md),
- ``{arm}.net_actuation`` (n joint torques the plant applied over its last
  step: the drives' torque, after any saturation or motor fault),

per friction grasp ``{arm}.pad_slip``, ``{arm}.contact_wrench`` and
``{arm}.friction_utilization`` (systems/hardware/pad_monitor.py),
and ``object.state_estimated`` (r_o, r_o'), 2m entries: planar
(x, z, theta, x', z', theta'); spatial (x, y, z, roll, pitch, yaw, v, w),
the centre of mass, Drake's roll-pitch-yaw, then the twist linear first in
the world (w the angular velocity, not the angle rates); ``query_object``,
``body_poses``; input ``applied_generalized_force`` (the plant's, for
unmodelled effects; unconnected means zero).

``StationModel`` carries per arm its kind and its kinematics (``num_joints``,
``pose``, ``forward``, ``jacobian`` m x n, ``jacobian_dot``,
``inverse_kinematics``, ...), and ``grasp_errors`` is the one
grasp-violation computation of both task spaces
(diagrams/results/log_metrics.py, diagrams/run/guard.py).
"""

import copy
import dataclasses as dc
import xml.etree.ElementTree as ET

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.station import pads as friction_pads
from coopmanip.diagrams.station import planar_scene, spatial_scene
from coopmanip.diagrams.station.arms import MakeArmPlant, arms_of
from coopmanip.diagrams.station.planar_scene import X_planar
from coopmanip.systems.arms import model_files
from coopmanip.systems.arms.arm_kind import MIN_SINGULAR_VALUE
from coopmanip.systems.arms.arm_model import SENSOR_BODY, SENSOR_JOINT
from coopmanip.systems.common.errors import KinematicsError
from coopmanip.systems.common.rotations import pose_vector, rotation_angles
from coopmanip.systems.hardware.wrist_sensor import WristWrenchSensor

__all__ = ["MIN_JACOBIAN_SINGULAR_VALUE", "OBJECT_NAME", "SCENES", "SENSOR_BODY", "SENSOR_JOINT", "MakeArmPlant",
           "MakeStation", "StationModel", "X_planar", "grasp_errors", "make_parser"]

# The project's models (package://coop/), package data installed unzipped.
MODELS_DIR = model_files.coop_path()
OBJECT_NAME = "object"
OBJECT_BODY = "block"
# The one conditioning bound of the start and the desired paths (systems/arms/arm_kind.py).
MIN_JACOBIAN_SINGULAR_VALUE = MIN_SINGULAR_VALUE
# The object's scene per task-space name: its joint (``add_object_joint``),
# the grasp frames (``grasp_frame``), the order of the pose vector in the
# joint's positions (``POSE_ORDER``) and the permutation of its state into
# ``object.state_estimated`` (``OBJECT_STATE_PERMUTATION``, None: none).
SCENES = {"planar": planar_scene, "spatial": spatial_scene}


def make_parser(plant):
    """A Parser that resolves package://coop/ to models/ and
    package://example-robot-data/ to the installed robots."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_DIR / "package.xml"))
    model_files.add_packages(parser)
    return parser


def resolve_url(parser, url):
    return parser.package_map().ResolveUrl(url)


def _object_sdf(parser, config):
    """The object's model text with the scenario's mass and inertia
    (``ObjectConfig.inertia_tensor``, principal axes along the object
    frame's), its box geometry resized to ``size``."""
    tree = ET.parse(resolve_url(parser, config.model))
    inertial = tree.find(".//link/inertial")
    if inertial is None:
        raise ScenarioError("object.model", config.model, "has no <inertial> to set the mass on")
    inertial.find("mass").text = repr(float(config.mass))
    for size in tree.findall(".//link/*/geometry/box/size"):
        size.text = " ".join(repr(float(v)) for v in config.size)
    inertia = inertial.find("inertia")
    for tag, value in zip(("ixx", "iyy", "izz"), np.diag(config.inertia_tensor())):
        inertia.find(tag).text = repr(float(value))
    return ET.tostring(tree.getroot(), encoding="unicode")


@dc.dataclass
class StationModel:
    """What the builder needs to know about the plant it made."""

    plant: object
    scene_graph: object
    arm_instances: dict
    object_instance: object
    weld_constraints: dict
    # {arm: its kinematics}, the arm kinds' (``arm_kinds[arm].kinematics``).
    arm_kinematics: dict
    initial_positions: dict
    # systems/common/task_space.py's PLANAR or SPATIAL.
    task_space: object
    # {arm: X_OC}, the grasp frame in the object frame.
    grasp_frames: dict = dc.field(default_factory=dict)
    # {arm: ArmKind} (systems/arms/arm_kind.py).
    arm_kinds: dict = dc.field(default_factory=dict)
    # The object pose vector's entries in the object joint's positions (the scene's POSE_ORDER).
    object_pose_order: np.ndarray = None
    # {arm: PadModel} of the friction grasps (diagrams/station/pads.py);
    # ``weld_constraints`` holds the welded arms alone.
    pads: dict = dc.field(default_factory=dict)

    def object_pose(self, plant_context):
        """The object's pose vector in ``plant_context``: the first half of
        ``object.state_estimated``."""
        return self.plant.GetPositions(plant_context, self.object_instance)[self.object_pose_order]


def grasp_errors(task_space, kinematics, X_OC, q, object_pose):
    """Distance (m) and angle (rad) between an arm's wrist sensor frame and
    its grasp frame on the object, at every sample.

    Args:
        task_space: the station's task space (systems/common/task_space.py).
        kinematics: the arm's (``StationModel.arm_kinematics``).
        X_OC: the arm's grasp frame in the object frame
            (``StationModel.grasp_frames``).
        q: joint positions (N x n).
        object_pose: object pose vectors (N x pose size), the first part of
            ``object.state_estimated``.

    Returns:
        (distance (N), angle (N)).
    """
    r_o = np.asarray(object_pose, dtype=float)
    p_O, R_O = task_space.world_positions(r_o), task_space.world_rotations(r_o)
    p_C = p_O + R_O @ X_OC.translation()
    R_C = R_O @ X_OC.rotation().matrix()
    p_W, R_W = kinematics.world_poses(q)
    return np.linalg.norm(p_W - p_C, axis=1), rotation_angles(np.swapaxes(R_C, -1, -2) @ R_W)


def AddPlantWithArmsAndObject(builder, scenario):
    """Adds the plant and scene graph; returns a StationModel.

    Raises:
        ScenarioError: an arm's model does not load or has no such tool frame
            (naming the field), or an arm cannot take its grasp at the initial
            object pose (naming the arm).
    """
    kinds = arms_of(scenario)
    task_space = task_space_of(scenario)
    scene = SCENES[task_space.name]
    config = copy.deepcopy(scenario.plant)
    plant, scene_graph = AddMultibodyPlant(config, builder)
    plant.set_name("plant")
    parser = make_parser(plant)
    arm_instances = {}
    for i, arm in enumerate(scenario.arms):
        try:
            arm_instances[arm.name] = kinds[arm.name].add_to(plant, parser=parser)
        except RuntimeError as e:  # the meshes of the visuals, which the arm kind's own plant does not load
            raise ScenarioError(f"arms[{i}].model", arm.model, str(e).splitlines()[0]) from None
    (object_instance,) = parser.AddModelsFromString(_object_sdf(parser, scenario.object), "sdf")
    body = plant.GetBodyByName(OBJECT_BODY, object_instance)
    scene.add_object_joint(plant, body)
    welds, grasps, pad_ids = {}, {}, {}
    for arm in scenario.arms:
        sensor = plant.GetBodyByName(SENSOR_BODY, arm_instances[arm.name])
        X_OC = scene.grasp_frame(arm)
        plant.AddFrame(FixedOffsetFrame(f"{arm.name}_grasp", body.body_frame(), X_OC))
        if arm.grasp.kind == "friction":
            pad_ids[arm.name] = friction_pads.add_pad(plant, sensor, arm, scene.PAD_FRAME)
        else:
            welds[arm.name] = plant.AddWeldConstraint(sensor, RigidTransform(), body, X_OC)
        grasps[arm.name] = X_OC
    if pad_ids:
        friction_pads.make_faces_frictional(plant, scene_graph, body, scenario.object.friction)
    plant.Finalize()
    pads = {arm.name: friction_pads.pad_model(scenario, i, grasps[arm.name], scene.PAD_FRAME, pad_ids[arm.name])
            for i, arm in enumerate(scenario.arms) if arm.name in pad_ids}

    initial = {}
    r_o = np.asarray(scenario.object.initial_pose, dtype=float)
    X_WO = task_space.world_pose(r_o)
    for i, arm in enumerate(scenario.arms):
        # A friction grasp starts with its pad pressed in (diagrams/station/pads.py).
        X_OC = grasps[arm.name] if arm.name not in pads else friction_pads.pressed_grasp_frame(
            grasps[arm.name], pads[arm.name])
        X_WC = X_WO @ X_OC
        try:
            q0 = kinds[arm.name].start(X_WC)
        except KinematicsError as e:
            raise ScenarioError(f"arms[{i}] ({arm.name})", _target(X_WC),
                                f"cannot take its grasp at the start: {e}") from None
        plant.SetDefaultPositions(arm_instances[arm.name], q0)
        initial[arm.name] = q0
    q_object = np.empty(task_space.pose_size)
    q_object[scene.POSE_ORDER] = r_o
    plant.SetDefaultPositions(object_instance, q_object)
    return StationModel(
        plant=plant, scene_graph=scene_graph, arm_instances=arm_instances, object_instance=object_instance,
        weld_constraints=welds, arm_kinematics={name: kind.kinematics for name, kind in kinds.items()},
        initial_positions=initial, task_space=task_space, grasp_frames=grasps, arm_kinds=kinds,
        object_pose_order=scene.POSE_ORDER, pads=pads)


def _target(X):
    """A grasp frame's pose (x, y, z, roll, pitch, yaw), for a message."""
    return np.round(pose_vector(X), 4).tolist()


def MakeStation(scenario):
    """Builds the station diagram; returns (diagram, StationModel).

    The scenario is not modified.
    """
    builder = DiagramBuilder()
    model = AddPlantWithArmsAndObject(builder, scenario)
    plant = model.plant
    for arm in scenario.arms:
        instance = model.arm_instances[arm.name]
        builder.ExportInput(plant.get_actuation_input_port(instance), f"{arm.name}.actuation")
        builder.ExportOutput(plant.get_state_output_port(instance), f"{arm.name}.state_estimated")
        # The torque the plant applied over the step that just ended (what a
        # momentum observer needs: systems/hardware/momentum_observer.py).
        builder.ExportOutput(plant.get_net_actuation_output_port(instance), f"{arm.name}.net_actuation")
        sensor = builder.AddNamedSystem(
            f"{arm.name}.wrist_sensor",
            WristWrenchSensor(
                joint_index=plant.GetJointByName(SENSOR_JOINT, instance).index(),
                sensor_body_index=plant.GetBodyByName(SENSOR_BODY, instance).index(),
                task_space=model.task_space,
            ),
        )
        builder.Connect(plant.get_reaction_forces_output_port(), sensor.GetInputPort("reaction_forces"))
        builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
        builder.ExportOutput(sensor.GetOutputPort("wrench_measured"), f"{arm.name}.wrench_measured")
    friction_pads.AddPadMonitors(
        builder, model, plant.GetBodyByName(OBJECT_BODY, model.object_instance),
        {name: plant.GetBodyByName(SENSOR_BODY, model.arm_instances[name]) for name in model.pads})
    object_state = plant.get_state_output_port(model.object_instance)
    permutation = SCENES[model.task_space.name].OBJECT_STATE_PERMUTATION
    if permutation is not None:
        # E.g. (rpy, p, w, v) of the free joint to (p, rpy, v, w): a C++ gain, no Python tick.
        reorder = builder.AddNamedSystem(f"{OBJECT_NAME}.state_layout", MatrixGain(permutation))
        builder.Connect(object_state, reorder.get_input_port())
        object_state = reorder.get_output_port()
    builder.ExportOutput(object_state, f"{OBJECT_NAME}.state_estimated")
    # Unmodelled effects (diagrams/station/hardware.py: joint Coulomb friction); left
    # unconnected, the plant applies none.
    builder.ExportInput(plant.get_applied_generalized_force_input_port(), "applied_generalized_force")
    builder.ExportOutput(model.scene_graph.get_query_output_port(), "query_object")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    diagram = builder.Build()
    diagram.set_name("station")
    return diagram, model
