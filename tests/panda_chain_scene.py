"""Test helper (not a test module): the station's scene for Franka Pandas holding the box, until
the arm kind (systems/arms/, "arms as data") builds it from the model file.

``AddPandaPlantWithArmsAndObject(builder, scenario)`` does for the Panda what
diagrams/station/spatial_scene.py does for the UR5, with the treatment of
docs/redundant_arms.md ("The Panda"): the URDF text of
tests/redundant_arm_models.py (no collisions or visuals, the fingers welded,
a wrist sensor body at ``panda_hand_tcp``), the base welded at the
scenario's base pose, one actuator per joint (the file has no
transmissions), the box on an ``RpyFloatingJoint``, one weld constraint per
arm; the start solved by the posture-resolved inverse kinematics of
tests/redundant_arm_models.py from ``ik_guess``, toward the middle of the
joint ranges. It returns the station's ``StationModel``, so that the
controller's model, the stability analysis and the linearization diagram
take it as their ``add_plant``. An arm whose model is the UR5 is added as
the spatial station adds it (a UR5 with a Panda: arms of 6 and 7 joints).

``pending_scenario(name)`` reads diagrams/scenarios/pending/<name>.yaml
unvalidated (the validation sizes the arm gains by the task space's 6
joints until the arm kind gives it the model's).
"""

from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, RevoluteJoint, RpyFloatingJoint
from redundant_arm_models import LOWER, UPPER, panda_urdf_text, redundant_ik

from coopmanip.diagrams.config.scenario import Scenario
from coopmanip.diagrams.run.scenarios import apply_scenario_text
from coopmanip.diagrams.station import spatial_scene
from coopmanip.diagrams.station.station import (
    OBJECT_BODY,
    SENSOR_BODY,
    StationModel,
    _object_sdf,
    make_parser,
)
from coopmanip.systems.arms import null_space as ns
from coopmanip.systems.arms import ur5_model
from coopmanip.systems.arms.spatial_ik import UR5_ELBOW_UP_GUESS, UR5_MODEL_URL, SpatialArm
from coopmanip.systems.common.rotations import X_from_vector
from coopmanip.systems.common.task_space import SPATIAL

PENDING = Path(__file__).resolve().parents[1] / "diagrams" / "scenarios" / "pending"


def pending_scenario(name):
    """The scenario of diagrams/scenarios/pending/<name>.yaml, not validated."""
    path = PENDING / f"{name}.yaml"
    return apply_scenario_text(path.read_text(), source=str(path), defaults=Scenario())


def posture_objective():
    """The middle of the Panda's joint ranges, with a barrier 0.3 rad inside each limit."""
    return ns.PostureObjective.mid_range(LOWER, UPPER, gain=1.0, margin=0.3, barrier_weight=5.0)


def AddPandaPlantWithArmsAndObject(builder, scenario):
    """Adds the plant of two Pandas and the box (module docstring); returns a StationModel."""
    plant, scene_graph = AddMultibodyPlant(scenario.plant, builder)
    plant.set_name("plant")
    parser = make_parser(plant)
    arm_instances, texts = {}, {}
    for arm in scenario.arms:
        if arm.model == UR5_MODEL_URL:
            texts[arm.name] = spatial_scene.arm_urdf(arm, visuals=False)
            arm_instances[arm.name] = ur5_model.add_ur5(plant, name=arm.name, X_WB=spatial_scene.base_pose(arm),
                                                        parser=parser, sensor_mass=spatial_scene.SENSOR_MASS)
            continue
        texts[arm.name] = panda_urdf_text(name=arm.name)
        (instance,) = parser.AddModelsFromString(texts[arm.name], "urdf")
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("panda_link0", instance),
                         spatial_scene.base_pose(arm))
        for j in plant.GetJointIndices(instance):
            joint = plant.get_joint(j)
            if isinstance(joint, RevoluteJoint):
                plant.AddJointActuator(f"{joint.name()}_actuator", joint)
        arm_instances[arm.name] = instance
    (object_instance,) = parser.AddModelsFromString(_object_sdf(parser, scenario.object), "sdf")
    box = plant.GetBodyByName(OBJECT_BODY, object_instance)
    plant.AddJoint(RpyFloatingJoint(spatial_scene.OBJECT_JOINT, plant.world_frame(), box.body_frame()))
    welds, grasps = {}, {}
    for arm in scenario.arms:
        X_OC = spatial_scene.grasp_frame(arm)
        plant.AddFrame(FixedOffsetFrame(f"{arm.name}_grasp", box.body_frame(), X_OC))
        welds[arm.name] = plant.AddWeldConstraint(plant.GetBodyByName(SENSOR_BODY, arm_instances[arm.name]),
                                                  RigidTransform(), box, X_OC)
        grasps[arm.name] = X_OC
    plant.Finalize()
    pose = np.asarray(scenario.object.initial_pose, dtype=float)
    X_WO = X_from_vector(pose)
    kinematics, initial = {}, {}
    for arm in scenario.arms:
        X_WC = X_WO @ grasps[arm.name]
        if arm.model == UR5_MODEL_URL:
            kin = SpatialArm(texts[arm.name], X_WB=spatial_scene.base_pose(arm))
            q0 = kin.inverse_kinematics(X_WC, guess=arm.ik_guess or UR5_ELBOW_UP_GUESS)
        else:
            kin = SpatialArm(texts[arm.name], X_WB=spatial_scene.base_pose(arm), lower=LOWER, upper=UPPER,
                             frame=SENSOR_BODY)
            q0 = redundant_ik(kin, X_WC, arm.ik_guess, posture_objective())
        plant.SetDefaultPositions(arm_instances[arm.name], q0)
        kinematics[arm.name], initial[arm.name] = kin, q0
    plant.SetDefaultPositions(object_instance, np.concatenate([pose[3:], pose[:3]]))
    return StationModel(plant=plant, scene_graph=scene_graph, arm_instances=arm_instances,
                        object_instance=object_instance, weld_constraints=welds, arm_kinematics=kinematics,
                        initial_positions=initial, task_space=SPATIAL, grasp_frames=grasps)
