"""Contracts of QuantizedEncoder and CoulombJointFriction: ports, sizes, and
outputs by hand."""

import math

import numpy as np
import pytest

from coopmanip.systems.hardware.coulomb_friction import CoulombJointFriction, coulomb_torque
from coopmanip.systems.hardware.encoder import QuantizedEncoder, quantize


def ports(system):
    return ([(system.get_input_port(i).get_name(), system.get_input_port(i).size())
             for i in range(system.num_input_ports())],
            [(system.get_output_port(i).get_name(), system.get_output_port(i).size())
             for i in range(system.num_output_ports())])


def test_encoder_contract():
    encoder = QuantizedEncoder(num_joints=3, resolution=2 * math.pi / 4096)
    assert ports(encoder) == ([("state", 6)], [("state_measured", 6)])
    assert encoder.num_continuous_states() == 0 and encoder.num_discrete_state_groups() == 0
    assert encoder.HasDirectFeedthrough(0, 0)
    context = encoder.CreateDefaultContext()
    step = 2 * math.pi / 4096
    # 0.3 step rounds down, 0.7 up, -1.6 to -2; velocities pass untouched.
    x = np.array([10.3 * step, -3.7 * step, -1.6 * step, 0.123, -4.5, 7e-9])
    encoder.get_input_port().FixValue(context, x)
    np.testing.assert_allclose(encoder.get_output_port().Eval(context),
                               [10 * step, -4 * step, -2 * step, 0.123, -4.5, 7e-9], rtol=1e-15, atol=0)
    # The error is at most half a step.
    q = np.random.default_rng(0).uniform(-3, 3, 1000)
    assert np.max(np.abs(quantize(q, step) - q)) <= 0.5 * step * (1 + 1e-12)
    for bad in [{"num_joints": 0, "resolution": 0.01}, {"num_joints": 3, "resolution": 0.0},
                {"num_joints": 3, "resolution": math.nan}]:
        with pytest.raises(ValueError):
            QuantizedEncoder(**bad)


def test_friction_contract():
    arms = [("arm_a", [0, 1, 2], [0.05, 0.04, 0.03]), ("arm_b", [4, 5, 6], [0.02] * 3)]
    friction = CoulombJointFriction(arms=arms, num_velocities=7, velocity_scale=0.01)
    assert ports(friction) == ([("arm_a.state", 6), ("arm_b.state", 6)], [("generalized_force", 7)])
    assert friction.num_continuous_states() == 0 and friction.num_discrete_state_groups() == 0
    context = friction.CreateDefaultContext()
    # Positions are ignored; velocity 0.01 rad/s = v_s gives tanh(1).
    friction.GetInputPort("arm_a.state").FixValue(context, [9.0, 9.0, 9.0, 0.01, -0.02, 0.0])
    friction.GetInputPort("arm_b.state").FixValue(context, [-9.0, 0.0, 0.0, -1.0, 0.005, 2.0])
    tau = friction.get_output_port().Eval(context)
    expected = [-0.05 * math.tanh(1.0), 0.04 * math.tanh(2.0), 0.0,
                0.0,  # index 3 belongs to no arm (the object's velocity, say)
                0.02 * math.tanh(100.0), -0.02 * math.tanh(0.5), -0.02 * math.tanh(200.0)]
    np.testing.assert_allclose(tau, expected, rtol=1e-15, atol=0)
    # Dissipative at any velocity: tau . v <= 0.
    v = np.random.default_rng(1).normal(0, 0.05, (100, 3))
    assert np.all(np.sum(coulomb_torque(v, [0.05, 0.04, 0.03], 0.01) * v, axis=1) <= 0)


def test_friction_refuses_inconsistent_arms():
    for arms, match in [([("a", [0, 1], [0.1])], "friction values"),
                        ([("a", [0, 7], [0.1, 0.1])], "outside"),
                        ([("a", [0, 1], [0.1, 0.1]), ("b", [1, 2], [0.1, 0.1])], "shared"),
                        ([("a", [1, 1], [0.1, 0.1])], "repeated")]:
        with pytest.raises(ValueError, match=match):
            CoulombJointFriction(arms=arms, num_velocities=7, velocity_scale=0.01)
    with pytest.raises(ValueError, match="velocity_scale"):
        CoulombJointFriction(arms=[], num_velocities=7, velocity_scale=0.0)
