"""Contract of WristWrenchSensor: ports, and a hand-computed rotation."""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.systems.framework import PortDataType

from coopmanip.systems.hardware.wrist_sensor import WristWrenchSensor, planar_wrench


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
    assert [sensor.get_input_port(i).get_name() for i in range(sensor.num_input_ports())] == [
        "reaction_forces", "body_poses"]
    assert all(sensor.get_input_port(i).get_data_type() == PortDataType.kAbstractValued for i in range(2))
    assert [(sensor.get_output_port(i).get_name(), sensor.get_output_port(i).size())
            for i in range(sensor.num_output_ports())] == [("wrench_measured", 3)]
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


def test_reads_its_own_joint_and_body_at_a_general_angle():
    """Only entry joint_index of the reaction forces and entry
    sensor_body_index of the poses matter; at theta = 0.3 the planar wrench
    is (R f)_x, (R f)_z and -(R torque)_y, by hand."""
    theta = 0.3
    c, s = math.cos(theta), math.sin(theta)
    sensor = WristWrenchSensor(joint_index=2, sensor_body_index=0)
    context = sensor.CreateDefaultContext()
    own = SpatialForce([0.1, 0.2, 0.3], [1.0, 2.0, 3.0])
    rng = np.random.default_rng(0)
    others = [SpatialForce(rng.normal(size=3), rng.normal(size=3)) for _ in range(3)]
    turned = RigidTransform(RotationMatrix.MakeYRotation(-theta), [0.5, 0.0, 0.1])
    poses = [turned, RigidTransform(RotationMatrix.MakeYRotation(1.0), [0, 0, 0])]
    forces = others[:2] + [own, others[2]]
    sensor.GetInputPort("reaction_forces").FixValue(context, AbstractValue.Make(forces))
    sensor.GetInputPort("body_poses").FixValue(context, AbstractValue.Make(poses))
    # A rotation by theta about -y maps x to (c, 0, s) and z to (-s, 0, c).
    f_x, f_z = c * 1.0 - s * 3.0, s * 1.0 + c * 3.0
    np.testing.assert_allclose(sensor.GetOutputPort("wrench_measured").Eval(context), [f_x, f_z, -0.2],
                               atol=1e-15)
