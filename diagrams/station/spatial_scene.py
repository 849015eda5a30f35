"""The spatial station's scene: 6-DOF arms (UR5) rigidly holding one box on a free joint.

diagrams/station/station.py's ``MakeStation`` (the one entry) calls this when
``scenario.task_space`` is "spatial" (docs/conventions.md, spatial case;
docs/scenarios.md, spatial reference scenario):

- each arm is a UR5 from the installed ``example-robot-data``
  (``ur5_model.add_ur5``: collision elements dropped, visual meshes kept,
  ``base_link`` welded at the scenario's base pose) with a **massless** wrist
  sensor body at ``tool0``, so its weld's reaction force is exactly F_i
  (systems/hardware/wrist_sensor.py): nothing to subtract;
- the box is one body on an ``RpyFloatingJoint``: its positions are
  (roll, pitch, yaw, x, y, z) and its velocities (ω, v) in the world, so
  ``object.state_estimated`` = (x, y, z, roll, pitch, yaw, v, ω) is a fixed
  permutation of the plant's state (``OBJECT_STATE_PERMUTATION``; the pitch
  singularity at ±π/2 is far from every shipped run);
- one weld constraint per arm between its sensor body and the box at the
  grasp frame X_OC (``arms[i].grasp``: position and roll-pitch-yaw);
- the start: every grasp frame's pose X_WO X_OC at the initial box pose,
  solved for the arm's joints by damped least squares
  (systems/arms/spatial_ik.py) from ``arms[i].ik_guess`` or the elbow-up guess,
  checked against the joint limits and the conditioning of J.
"""

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import FixedOffsetFrame, RpyFloatingJoint

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.systems.arms import ur5_model
from coopmanip.systems.arms.spatial_ik import UR5_ELBOW_UP_GUESS, UR5_MODEL_URL, SpatialArm
from coopmanip.systems.common.errors import KinematicsError, ModelNotFoundError
from coopmanip.systems.common.rotations import X_from_vector

OBJECT_JOINT = "object_free"
# The wrist sensor is massless (module docstring).
SENSOR_MASS = 0.0


def _permutation():
    """P (12 × 12): (p, rpy, v, ω) = P (rpy, p, ω, v), the RpyFloatingJoint's state."""
    order = [3, 4, 5, 0, 1, 2, 9, 10, 11, 6, 7, 8]
    return np.eye(12)[order]


OBJECT_STATE_PERMUTATION = _permutation()


def base_pose(arm):
    """X_WB of an arm's base link, from its (x, y, z, roll, pitch, yaw)."""
    return X_from_vector(arm.base)


def grasp_frame(arm):
    """X_OC: the grasp frame in the object frame."""
    return RigidTransform(RollPitchYaw(arm.grasp.orientation), arm.grasp.position)


def arm_urdf(arm, *, visuals):
    """The URDF text of a spatial arm, as the plant, the kinematics and the
    regressor all read it (the same inertias, the massless sensor)."""
    return ur5_model.ur5_urdf_text(name=arm.name, sensor_mass=SENSOR_MASS, visuals=visuals)


def check_model(i, arm):
    """Raises ScenarioError unless ``arm`` names the one spatial arm model."""
    if arm.model != UR5_MODEL_URL:
        raise ScenarioError(f"arms[{i}].model", arm.model,
                            f"the spatial station has the UR5 only: {UR5_MODEL_URL}")


def add_scene(plant, parser, scenario, object_sdf, *, object_body, sensor_body):
    """Adds the arms, the box, its free joint and the grasp welds to an
    unfinalized ``plant``.

    Returns:
        (arm_instances, object_instance, weld_constraints, grasp_frames), the
        dicts keyed by arm name.
    """
    arm_instances = {}
    for i, arm in enumerate(scenario.arms):
        check_model(i, arm)
        try:
            arm_instances[arm.name] = ur5_model.add_ur5(
                plant, name=arm.name, X_WB=base_pose(arm), parser=parser, sensor_mass=SENSOR_MASS)
        except (RuntimeError, ModelNotFoundError) as e:
            raise ScenarioError(f"arms[{i}].model", arm.model, str(e).splitlines()[0]) from None
    (object_instance,) = parser.AddModelsFromString(object_sdf, "sdf")
    box = plant.GetBodyByName(object_body, object_instance)
    plant.AddJoint(RpyFloatingJoint(OBJECT_JOINT, plant.world_frame(), box.body_frame()))
    welds, grasps = {}, {}
    for arm in scenario.arms:
        sensor = plant.GetBodyByName(sensor_body, arm_instances[arm.name])
        X_OC = grasp_frame(arm)
        plant.AddFrame(FixedOffsetFrame(f"{arm.name}_grasp", box.body_frame(), X_OC))
        welds[arm.name] = plant.AddWeldConstraint(sensor, RigidTransform(), box, X_OC)
        grasps[arm.name] = X_OC
    return arm_instances, object_instance, welds, grasps


def solve_start(plant, scenario, arm_instances, object_instance, *, min_singular_value):
    """Sets the plant's default positions to the start (module docstring).

    Returns:
        ({arm: SpatialArm}, {arm: q0}).

    Raises:
        ScenarioError: an arm cannot take its grasp (naming the arm).
    """
    pose = np.asarray(scenario.object.initial_pose, dtype=float)
    X_WO = X_from_vector(pose)
    kinematics, initial = {}, {}
    for i, arm in enumerate(scenario.arms):
        instance = arm_instances[arm.name]
        lower = plant.GetPositionLowerLimits()[_position_indices(plant, instance)]
        upper = plant.GetPositionUpperLimits()[_position_indices(plant, instance)]
        kin = SpatialArm(arm_urdf(arm, visuals=False), X_WB=base_pose(arm), lower=lower, upper=upper)
        X_WC = X_WO @ grasp_frame(arm)
        guess = arm.ik_guess or UR5_ELBOW_UP_GUESS
        try:
            q0 = kin.inverse_kinematics(X_WC, guess=guess, min_singular_value=min_singular_value)
        except KinematicsError as e:
            target = np.concatenate([X_WC.translation(), RollPitchYaw(X_WC.rotation()).vector()])
            raise ScenarioError(f"arms[{i}] ({arm.name})", target.round(4).tolist(), str(e)) from None
        plant.SetDefaultPositions(instance, q0)
        kinematics[arm.name] = kin
        initial[arm.name] = q0
    # The RpyFloatingJoint's positions: (roll, pitch, yaw, x, y, z).
    plant.SetDefaultPositions(object_instance, np.concatenate([pose[3:], pose[:3]]))
    return kinematics, initial


def _position_indices(plant, instance):
    everything = np.arange(plant.num_positions(), dtype=float)
    return plant.GetPositionsFromArray(instance, everything).astype(int)
