"""The grasp-frame kinematics of a UR5 (systems/arms/pinocchio_kinematics.py) against
Drake's plant of the same URDF text, with the base where the spatial set-up
puts arm A (docs/scenarios.md): pose, Jacobian (linear first, in the world,
docs/conventions.md) and its rate J̇ (K 25)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import JacobianWrtVariable

from coopmanip.systems.arms import ur5_model
from coopmanip.systems.arms.pinocchio_kinematics import PinocchioArmKinematics
from coopmanip.systems.common.task_space import SPATIAL

X_WB = RigidTransform(RollPitchYaw(0, 0, np.pi / 2), [0, -0.55, 0])


@pytest.fixture(scope="module")
def kinematics():
    return PinocchioArmKinematics(ur5_model.ur5_urdf_text(visuals=False), X_WB=X_WB)


@pytest.fixture(scope="module")
def drake():
    plant = ur5_model.make_ur5_plant(X_WB=X_WB)
    return plant, plant.CreateDefaultContext(), plant.GetBodyByName(ur5_model.SENSOR_BODY).body_frame()


def states(seed, count):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, 6), rng.normal(size=6)) for _ in range(count)]


def test_pose_and_jacobian_match_drake(kinematics, drake):
    plant, context, G = drake
    for q, v in states(1, 10):
        plant.SetPositions(context, q)
        assert kinematics.pose(q).IsNearlyEqualTo(G.CalcPoseInWorld(context), 1e-14)
        J6 = plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, G, np.zeros(3), plant.world_frame(), plant.world_frame())
        np.testing.assert_allclose(kinematics.jacobian(q), SPATIAL.select(J6), atol=1e-14)
        # ... so that J q̇ is the grasp frame's twist (v, ω) in the world.
        plant.SetVelocities(context, v)
        V = G.CalcSpatialVelocityInWorld(context)
        np.testing.assert_allclose(kinematics.jacobian(q) @ v, SPATIAL.from_drake_spatial_velocity(V), atol=1e-13)


def test_jacobian_rate(kinematics, drake):
    """J̇ against a central difference of J along q̇, and J̇ q̇ against Drake's
    bias acceleration of the grasp frame's origin."""
    plant, context, G = drake
    h = 1e-6
    for q, v in states(2, 10):
        Jd = kinematics.jacobian_dot(q, v)
        fd = (kinematics.jacobian(q + h * v) - kinematics.jacobian(q - h * v)) / (2 * h)
        np.testing.assert_allclose(Jd, fd, atol=1e-8)  # O(h²) truncation, 1e-10 round-off
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        A_bias = plant.CalcBiasSpatialAcceleration(
            context, JacobianWrtVariable.kV, G, np.zeros(3), plant.world_frame(), plant.world_frame())
        np.testing.assert_allclose(Jd @ v, SPATIAL.from_drake_spatial_velocity(A_bias.get_coeffs()), atol=1e-12)


def test_joint_references_reproduce_the_task_reference(kinematics):
    """The joint references of K 25 with this kinematics: J q̇_r = ṙ_ir and
    J q̈_r + J̇ q̇_r = r̈_ir."""
    rng = np.random.default_rng(3)
    q = np.array([0.3, -1.0, 1.5, -0.5, 1.2, 0.4])
    v, rd_r, rdd_r = rng.normal(size=(3, 6))
    J = kinematics.jacobian(q)
    qd_r = np.linalg.solve(J, rd_r)
    qdd_r = np.linalg.solve(J, rdd_r - kinematics.jacobian_dot(q, v) @ qd_r)
    np.testing.assert_allclose(J @ qd_r, rd_r, atol=1e-12)
    np.testing.assert_allclose(J @ qdd_r + kinematics.jacobian_dot(q, v) @ qd_r, rdd_r, atol=1e-12)


def test_unknown_frame():
    with pytest.raises(ValueError, match="no frame"):
        PinocchioArmKinematics(ur5_model.ur5_urdf_text(visuals=False), frame="gripper")
