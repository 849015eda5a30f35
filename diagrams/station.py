"""The station: k planar arms rigidly holding one block, with wrist sensors.

``MakeStation(scenario)`` returns a ``Diagram`` holding a discrete SAP
``MultibodyPlant`` (docs/drake_notes.md) and its ``SceneGraph``. The grasp is closed by
one weld constraint per arm between its wrist sensor body and the block at
p_oci; the initial arm configuration is solved from the object pose so that
every weld holds at t = 0.

Exported ports, for every arm name ``{arm}``:

- ``{arm}.actuation`` (input, n joint torques),
- ``{arm}.state_estimated`` (q, q'),
- ``{arm}.wrench_measured`` (F_i = (f_x, f_z, n), docs/conventions.md),

and ``object.state_estimated`` (r_o, r_o'), ``query_object``,
``body_poses``; input ``applied_generalized_force`` (the plant's, for
unmodelled effects; unconnected means zero).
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

from coopmanip.diagrams.errors import ScenarioError
from coopmanip.systems.arm_regressor import ArmRegressor
from coopmanip.systems.planar_arm import KinematicsError, PlanarArm, link_lengths_from_plant
from coopmanip.systems.wrist_sensor import WristWrenchSensor

# Installed unzipped (as pip installs every wheel), so a real folder.
MODELS_DIR = Path(str(resources.files("coopmanip.models")))
OBJECT_NAME = "object"
OBJECT_BODY = "block"
SENSOR_BODY = "wrist_sensor"
SENSOR_JOINT = "wrist_ft"
# Smallest singular value of an arm's task Jacobian accepted at the start pose.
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
    """The object's model text with the scenario's mass and inertia."""
    tree = ET.parse(resolve_url(parser, config.model))
    inertial = tree.find(".//link/inertial")
    if inertial is None:
        raise ScenarioError("object.model", config.model, "has no <inertial> to set the mass on")
    inertial.find("mass").text = repr(float(config.mass))
    a, c, depth = config.size
    m = config.mass
    iyy = config.rotational_inertia()
    inertia = inertial.find("inertia")
    for tag, value in (
        ("ixx", m * (depth**2 + c**2) / 12.0),
        ("iyy", iyy),
        ("izz", m * (a**2 + depth**2) / 12.0),
    ):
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
    ProcessModelDirectives(ModelDirectives(directives=arm_directives(arm)), plant, make_parser(plant))
    plant.Finalize()
    return plant


# Regressors derived by ``arm_regressor``, per model file. An ArmRegressor is
# immutable after construction, so one instance serves every controller of
# the same arm model in this process (and a sweep worker's later samples).
_REGRESSORS = {}


def arm_regressor(arm):
    """The ArmRegressor (K 25) of a scenario arm's own model plant
    (``MakeArmPlant``), derived once per model file: the base is a
    translation only, which changes no dynamics."""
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
    for arm in scenario.arms:
        sensor = plant.GetBodyByName(SENSOR_BODY, arm_instances[arm.name])
        X_OC = X_planar(arm.grasp.position[0], arm.grasp.position[1], arm.grasp.angle)
        plant.AddFrame(FixedOffsetFrame(f"{arm.name}_grasp", block.body_frame(), X_OC))
        welds[arm.name] = plant.AddWeldConstraint(sensor, RigidTransform(), block, X_OC)
    plant.Finalize()

    kinematics = {}
    initial = {}
    r_o = np.asarray(scenario.object.initial_pose, dtype=float)
    X_WO = X_planar(*r_o)
    for i, arm in enumerate(scenario.arms):
        base, lengths = link_lengths_from_plant(plant, arm_instances[arm.name])
        kin = PlanarArm(base=base, lengths=lengths)
        X_OC = X_planar(arm.grasp.position[0], arm.grasp.position[1], arm.grasp.angle)
        X_WC = X_WO @ X_OC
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
            ),
        )
        builder.Connect(plant.get_reaction_forces_output_port(), sensor.GetInputPort("reaction_forces"))
        builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
        builder.ExportOutput(sensor.GetOutputPort("wrench_measured"), f"{arm.name}.wrench_measured")
    builder.ExportOutput(
        plant.get_state_output_port(model.object_instance), f"{OBJECT_NAME}.state_estimated"
    )
    # Unmodelled effects (diagrams/sensors.py: joint Coulomb friction); left
    # unconnected, the plant applies none.
    builder.ExportInput(plant.get_applied_generalized_force_input_port(), "applied_generalized_force")
    builder.ExportOutput(model.scene_graph.get_query_output_port(), "query_object")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    diagram = builder.Build()
    diagram.set_name("station")
    return diagram, model
