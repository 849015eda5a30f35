"""The station: k arms rigidly holding one object, with wrist sensors, planar or spatial.

``MakeStation(scenario)`` returns a ``Diagram`` holding a discrete SAP
``MultibodyPlant`` (docs/drake_notes.md) and its ``SceneGraph``. The grasp is closed by
one weld constraint per arm between its wrist sensor body and the object at
its grasp frame; the initial arm configuration is solved from the object pose
so that every weld holds at t = 0. ``scenario.task_space`` picks the scene:

- "planar": the planar arms of models/ and the block on a ``PlanarJoint``
  (docs/conventions.md), closed-form inverse kinematics (systems/arms/planar_arm.py);
- "spatial": UR5 arms and a box on a free joint, inverse kinematics by damped
  least squares (diagrams/station/spatial_scene.py).

Exported ports, for every arm name ``{arm}``, with m = 3 (planar) or 6
(spatial) and n joints:

- ``{arm}.actuation`` (input, n joint torques),
- ``{arm}.state_estimated`` (q, q'),
- ``{arm}.wrench_measured`` (F_i, m entries, applied by the arm to the
  object at its grasp point, world frame, force first: planar
  (f_x, f_z, n), spatial (f, n); docs/conventions.md),

and ``object.state_estimated`` (r_o, r_o'), 2m entries: planar
(x, z, theta, x', z', theta'); spatial (x, y, z, roll, pitch, yaw, v, w),
the centre of mass, Drake's roll-pitch-yaw, then the twist linear first in
the world (w the angular velocity, not the angle rates); ``query_object``,
``body_poses``; input ``applied_generalized_force`` (the plant's, for
unmodelled effects; unconnected means zero).

``StationModel`` carries per arm a kinematics object with the interface the
controllers and checks use (``num_joints``, ``forward``, ``jacobian`` m x n,
``jacobian_dot``, ``inverse_kinematics``; ``pose`` too in the spatial case),
and ``grasp_errors`` is the one grasp-violation computation of both task
spaces (diagrams/results/log_metrics.py, diagrams/run/guard.py).
"""

import copy
import dataclasses as dc
import math
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import (
    AddModel,
    AddWeld,
    ModelDirective,
    ModelDirectives,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, PlanarJoint
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.station import spatial_scene as spatial_station
from coopmanip.systems.arms import ur5_model
from coopmanip.systems.arms.arm_regressor import ArmRegressor
from coopmanip.systems.arms.pinocchio_regressor import PinocchioArmRegressor
from coopmanip.systems.arms.planar_arm import PlanarArm, link_lengths_from_plant
from coopmanip.systems.arms.spatial_ik import UR5_MODEL_URL
from coopmanip.systems.common.errors import KinematicsError
from coopmanip.systems.common.rotations import rotation_angles
from coopmanip.systems.common.task_space import PLANAR, SPATIAL
from coopmanip.systems.hardware.wrist_sensor import WristWrenchSensor

# Installed unzipped (as pip installs every wheel), so a real folder.
MODELS_DIR = Path(str(resources.files("coopmanip.models")))
OBJECT_NAME = "object"
OBJECT_BODY = "block"
SENSOR_BODY = "wrist_sensor"
SENSOR_JOINT = "wrist_ft"
# Smallest singular value of an arm's task Jacobian accepted at the start
# pose (units of J: m and 1; the UR5's at the spatial reference start is 0.197).
MIN_JACOBIAN_SINGULAR_VALUE = 0.01


def X_planar(x, z, theta):
    """The RigidTransform of a planar pose (x, z, theta), theta about -y."""
    return RigidTransform(RotationMatrix.MakeYRotation(-theta), [x, 0.0, z])


def make_parser(plant):
    """A Parser that resolves package://coop/ to models/."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_DIR / "package.xml"))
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


def arm_directives(arm):
    """Directives adding one arm and welding its base to the world."""
    transform = Transform()
    transform.translation = [arm.base[0], 0.0, arm.base[1]]
    return [
        ModelDirective(add_model=AddModel(name=arm.name, file=arm.model)),
        ModelDirective(add_weld=AddWeld(parent="world", child=f"{arm.name}::base", X_PC=transform)),
    ]


def scene_directives(scenario):
    """Model directives placing every arm of the scenario at its base."""
    return ModelDirectives(directives=[d for arm in scenario.arms for d in arm_directives(arm)])


def MakeArmPlant(arm):
    """A continuous plant of one arm alone, welded at its base: the model an
    arm's own controller has of its arm (nothing of the others)."""
    plant = MultibodyPlant(0.0)
    if arm.model == UR5_MODEL_URL:
        ur5_model.add_ur5(plant, name=arm.name, X_WB=spatial_station.base_pose(arm),
                          sensor_mass=spatial_station.SENSOR_MASS, visuals=False)
    else:
        ProcessModelDirectives(ModelDirectives(directives=arm_directives(arm)), plant, make_parser(plant))
    plant.Finalize()
    return plant


# Regressors derived by ``arm_regressor``, per model file (and base rotation
# for a spatial arm, which turns gravity in its base frame). A regressor is
# immutable after construction, so one instance serves every controller of
# the same arm model in this process (and a sweep worker's later samples).
_REGRESSORS = {}


def arm_regressor(arm):
    """The joint-space regressor (K 25) of a scenario arm's own model,
    derived once per model file: planar, ``ArmRegressor`` of ``MakeArmPlant``
    (the base is a translation only, which changes no dynamics); the UR5,
    ``PinocchioArmRegressor`` of the station's URDF text (massless sensor)
    with gravity turned into its base frame."""
    if arm.model == UR5_MODEL_URL:
        key = (arm.model, tuple(float(v) for v in arm.base[3:6]))
        if key not in _REGRESSORS:
            R_WB = spatial_station.base_pose(arm).rotation().matrix()
            _REGRESSORS[key] = PinocchioArmRegressor(spatial_station.arm_urdf(arm, visuals=False), R_WB=R_WB)
        return _REGRESSORS[key]
    if arm.model not in _REGRESSORS:
        _REGRESSORS[arm.model] = ArmRegressor(MakeArmPlant(arm))
    return _REGRESSORS[arm.model]


@dc.dataclass
class StationModel:
    """What the builder needs to know about the plant it made."""

    plant: object
    scene_graph: object
    arm_instances: dict
    object_instance: object
    weld_constraints: dict
    arm_kinematics: dict
    initial_positions: dict
    # systems/common/task_space.py's PLANAR or SPATIAL.
    task_space: object = PLANAR
    # {arm: X_OC}, the grasp frame in the object frame.
    grasp_frames: dict = dc.field(default_factory=dict)

    def object_pose(self, plant_context):
        """The object's pose vector in ``plant_context``: the first half of
        ``object.state_estimated``."""
        q = self.plant.GetPositions(plant_context, self.object_instance)
        if self.task_space is PLANAR:
            return q
        return np.concatenate([q[3:], q[:3]])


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
        ScenarioError: a model does not parse, or an arm cannot take its
            grasp at the initial object pose (naming the arm).
    """
    config = copy.deepcopy(scenario.plant)
    plant, scene_graph = AddMultibodyPlant(config, builder)
    plant.set_name("plant")
    parser = make_parser(plant)
    task_space = task_space_of(scenario)
    if task_space is SPATIAL:
        arm_instances, object_instance, welds, grasps = spatial_station.add_scene(
            plant, parser, scenario, _object_sdf(parser, scenario.object),
            object_body=OBJECT_BODY, sensor_body=SENSOR_BODY)
        plant.Finalize()
        kinematics, initial = spatial_station.solve_start(
            plant, scenario, arm_instances, object_instance, min_singular_value=MIN_JACOBIAN_SINGULAR_VALUE)
        return StationModel(plant=plant, scene_graph=scene_graph, arm_instances=arm_instances,
                            object_instance=object_instance, weld_constraints=welds, arm_kinematics=kinematics,
                            initial_positions=initial, task_space=SPATIAL, grasp_frames=grasps)
    try:
        ProcessModelDirectives(scene_directives(scenario), plant, parser)
    except RuntimeError as e:
        raise ScenarioError("arms", [a.model for a in scenario.arms], str(e).splitlines()[0]) from None
    (object_instance,) = parser.AddModelsFromString(_object_sdf(parser, scenario.object), "sdf")
    block = plant.GetBodyByName(OBJECT_BODY, object_instance)
    # The planar joint's frames are turned +90 deg about x so that its
    # coordinates are (x, z, theta) with theta about -y (docs/conventions.md).
    X_turn = RigidTransform(RollPitchYaw(math.pi / 2, 0, 0), [0, 0, 0])
    F = plant.AddFrame(FixedOffsetFrame("object_planar_F", plant.world_frame(), X_turn))
    M = plant.AddFrame(FixedOffsetFrame("object_planar_M", block.body_frame(), X_turn))
    plant.AddJoint(PlanarJoint("object_planar", F, M))

    arm_instances = {a.name: plant.GetModelInstanceByName(a.name) for a in scenario.arms}
    welds = {}
    grasps = {}
    for arm in scenario.arms:
        sensor = plant.GetBodyByName(SENSOR_BODY, arm_instances[arm.name])
        X_OC = X_planar(arm.grasp.position[0], arm.grasp.position[1], arm.grasp.angle)
        plant.AddFrame(FixedOffsetFrame(f"{arm.name}_grasp", block.body_frame(), X_OC))
        welds[arm.name] = plant.AddWeldConstraint(sensor, RigidTransform(), block, X_OC)
        grasps[arm.name] = X_OC
    plant.Finalize()

    kinematics = {}
    initial = {}
    r_o = np.asarray(scenario.object.initial_pose, dtype=float)
    X_WO = X_planar(*r_o)
    for i, arm in enumerate(scenario.arms):
        base, lengths = link_lengths_from_plant(plant, arm_instances[arm.name])
        kin = PlanarArm(base=base, lengths=lengths)
        X_WC = X_WO @ grasps[arm.name]
        pose = np.array([X_WC.translation()[0], X_WC.translation()[2], r_o[2] + arm.grasp.angle])
        try:
            q0 = kin.inverse_kinematics(pose, elbow=arm.elbow)
        except KinematicsError as e:
            raise ScenarioError(f"arms[{i}] ({arm.name})", pose.round(4).tolist(), str(e)) from None
        sigma_min = np.linalg.svd(kin.jacobian(q0), compute_uv=False)[-1]
        if sigma_min < MIN_JACOBIAN_SINGULAR_VALUE:
            raise ScenarioError(
                f"arms[{i}] ({arm.name})", pose.round(4).tolist(),
                f"start pose is near-singular (smallest singular value {sigma_min:.4f} "
                f"< {MIN_JACOBIAN_SINGULAR_VALUE})",
            )
        plant.SetDefaultPositions(arm_instances[arm.name], q0)
        kinematics[arm.name] = kin
        initial[arm.name] = q0
    plant.SetDefaultPositions(object_instance, r_o)
    return StationModel(
        plant=plant,
        scene_graph=scene_graph,
        arm_instances=arm_instances,
        object_instance=object_instance,
        weld_constraints=welds,
        arm_kinematics=kinematics,
        initial_positions=initial,
        task_space=PLANAR,
        grasp_frames=grasps,
    )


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
    object_state = plant.get_state_output_port(model.object_instance)
    if model.task_space is SPATIAL:
        # (rpy, p, w, v) of the free joint to (p, rpy, v, w): a C++ gain, no Python tick.
        reorder = builder.AddNamedSystem(f"{OBJECT_NAME}.state_layout",
                                         MatrixGain(spatial_station.OBJECT_STATE_PERMUTATION))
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
