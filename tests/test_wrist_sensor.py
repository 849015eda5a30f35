"""Contract of WristWrenchSensor: ports, and a hand-computed rotation."""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce

from coopmanip.systems.wrist_sensor import WristWrenchSensor, planar_wrench


def test_planar_wrench_by_hand():
    # Frame J turned by theta about -y: its x axis points along (cos, 0, sin).
    theta = math.pi / 2
    R = RotationMatrix.MakeYRotation(-theta).matrix()
    # 1 N along J's x is 1 N along world z; a torque of 1 N m about J's -y is
    # a moment n = 1 (the -y axis is the same in both frames).
    F_J = np.array([0, -1.0, 0, 1.0, 0, 0])
    np.testing.assert_allclose(planar_wrench(R, F_J), [0.0, 1.0, 1.0], atol=1e-15)


def test_contract():
    sensor = WristWrenchSensor(joint_index=1, sensor_body_index=2)
    assert sensor.num_input_ports() == 2
    assert sensor.GetInputPort("reaction_forces")
    assert sensor.GetInputPort("body_poses")
    assert sensor.GetOutputPort("wrench_measured").size() == 3
    assert sensor.num_discrete_state_groups() == 0 and sensor.num_continuous_states() == 0
    context = sensor.CreateDefaultContext()
    forces = [SpatialForce(np.zeros(3), np.zeros(3)), SpatialForce([0, 0.5, 0], [2.0, 0, 3.0])]
    poses = [RigidTransform(), RigidTransform(), RigidTransform(RotationMatrix.MakeYRotation(-math.pi), [1, 2, 3])]
    sensor.GetInputPort("reaction_forces").FixValue(context, AbstractValue.Make(forces))
    sensor.GetInputPort("body_poses").FixValue(context, AbstractValue.Make(poses))
    # Turned by pi: x -> -x, z -> -z, y unchanged; n = -torque_y.
    np.testing.assert_allclose(
        sensor.GetOutputPort("wrench_measured").Eval(context), [-2.0, -3.0, -0.5], atol=1e-12
    )
