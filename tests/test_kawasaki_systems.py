"""Contract tests of the desired trajectory and the force distributor (K 17-18,
docs/scenarios.md), against hand computation; the object reference model and the arm
controller have their own files."""

import math

import numpy as np
import pytest

from coopmanip.systems.common.desired_trajectory import CircleReference, DesiredObjectTrajectory, minimum_jerk
from coopmanip.systems.common.grasp import (
    grasp_pseudo_inverse,
    internal_force_projector,
    rotate_planar,
)
from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.kawasaki.force_distributor import ForceDistributor

G = 9.81


def test_minimum_jerk_ends_at_rest():
    assert minimum_jerk(0.0) == (0.0, 0.0, 0.0)
    assert minimum_jerk(1.0) == (1.0, 0.0, 0.0)
    s, ds, dds = minimum_jerk(0.5)
    assert s == pytest.approx(0.5) and ds == pytest.approx(1.875) and dds == pytest.approx(0.0)


def test_circle_reference_by_hand_and_by_differences():
    ref = CircleReference(start=(0.0, 0.12, 0.0), radius=0.015, period=3.0, revolutions=5)
    r, rd, rdd = ref(1.5)  # half a revolution: phi = pi, the far side of the circle
    np.testing.assert_allclose(r, [-0.03, 0.12, 0.0], atol=1e-15)
    # phi' = 2 pi * 1.875 / 3 at mid-revolution, moving in -z there.
    np.testing.assert_allclose(rd, [0.0, -0.015 * 2 * math.pi * 1.875 / 3.0, 0.0], atol=1e-15)
    for t in [0.3, 1.1, 2.9, 4.2]:
        eps = 1e-6
        r_p, rd_p, _ = ref(t + eps)
        r_m, rd_m, _ = ref(t - eps)
        _, rd, rdd = ref(t)
        np.testing.assert_allclose((r_p - r_m) / (2 * eps), rd, atol=1e-8)
        np.testing.assert_allclose((rd_p - rd_m) / (2 * eps), rdd, atol=1e-6)
    for t in [0.0, 3.0, 15.0, 20.0]:
        r, rd, rdd = ref(t)
        np.testing.assert_allclose(r, [0.0, 0.12, 0.0], atol=1e-15)
        np.testing.assert_allclose(rd, 0, atol=1e-15)
        np.testing.assert_allclose(rdd, 0, atol=1e-15)


def test_desired_trajectory_contract():
    system = DesiredObjectTrajectory(CircleReference((0.0, 0.12, 0.0), 0.015, 3.0, 5))
    assert system.num_input_ports() == 0
    assert [(system.get_output_port(i).get_name(), system.get_output_port(i).size())
            for i in range(system.num_output_ports())] == [("desired_state", 6), ("desired_acceleration", 3)]
    assert system.num_continuous_states() == 0 and system.num_discrete_state_groups() == 0
    context = system.CreateDefaultContext()
    context.SetTime(1.5)
    # Mid-revolution: phi = pi, phi' = 2 pi 1.875 / 3, phi'' = 0, so
    # r' = R phi' (0, -1) and r'' = R phi'^2 (1, 0), the centripetal pull.
    dphi = 2 * math.pi * 1.875 / 3.0
    np.testing.assert_allclose(system.GetOutputPort("desired_state").Eval(context),
                               [-0.03, 0.12, 0.0, 0.0, -0.015 * dphi, 0.0], atol=1e-15)
    np.testing.assert_allclose(system.GetOutputPort("desired_acceleration").Eval(context),
                               [0.015 * dphi**2, 0.0, 0.0], atol=1e-14)
    context.SetTime(0.75)
    r, rd, rdd = CircleReference((0.0, 0.12, 0.0), 0.015, 3.0, 5)(0.75)
    np.testing.assert_array_equal(system.GetOutputPort("desired_state").Eval(context),
                                  np.concatenate([r, rd]))
    np.testing.assert_array_equal(system.GetOutputPort("desired_acceleration").Eval(context), rdd)


def test_object_regressor_is_the_object_dynamics():
    m, inertia = 0.05, 7.5e-6
    a = np.array([0.3, -0.2, 4.0])
    np.testing.assert_allclose(PLANAR.object_regressor(0.0, 0.0, np.zeros(3), a) @ [m, inertia], [m * a[0], m * (a[1] + G), inertia * a[2]])


@pytest.mark.parametrize("k", [2, 3])
def test_force_distributor_contract(k):
    names = ["arm_a", "arm_b", "arm_c"][:k]
    grasps = [[-0.022, 0.0], [0.022, 0.0], [0.0, 0.022]][:k]
    system = ForceDistributor(arm_names=names, grasp_points=grasps)
    assert [(system.get_input_port(i).get_name(), system.get_input_port(i).size())
            for i in range(system.num_input_ports())] == [
        ("wrench_desired", 3), ("object.estimated_state", 6), ("internal_force", 3 * k)]
    assert [(system.get_output_port(i).get_name(), system.get_output_port(i).size())
            for i in range(system.num_output_ports())] == [(f"{n}.wrench_desired", 3) for n in names]
    assert system.num_continuous_states() == 0 and system.num_discrete_state_groups() == 0
    context = system.CreateDefaultContext()
    theta = 0.3
    F_o = np.array([0.1, 0.49, 0.002])
    f_int = np.random.default_rng(k).normal(size=3 * k)
    system.GetInputPort("wrench_desired").FixValue(context, F_o)
    system.GetInputPort("object.estimated_state").FixValue(context, [0.0, 0.12, theta, 0, 0, 0])
    system.GetInputPort("internal_force").FixValue(context, f_int)
    F = [system.GetOutputPort(f"{n}.wrench_desired").Eval(context) for n in names]
    c, s = math.cos(theta), math.sin(theta)
    p = [np.array([c * x - s * z, s * x + c * z]) for x, z in grasps]
    np.testing.assert_allclose(sum(PLANAR.grasp_block(p[i]) @ F[i] for i in range(k)), F_o, atol=1e-12)
    if k == 2:
        # Two arms on a horizontal axis, f_int = 0 and no moment: each takes
        # half the force and no moment.
        system.GetInputPort("wrench_desired").FixValue(context, [0.1, 0.49, 0.0])
        system.GetInputPort("internal_force").FixValue(context, np.zeros(6))
        system.GetInputPort("object.estimated_state").FixValue(context, [0, 0.12, 0.0, 0, 0, 0])
        F = [system.GetOutputPort(f"{n}.wrench_desired").Eval(context) for n in names]
        np.testing.assert_allclose(F[0], [0.05, 0.245, 0.0], atol=1e-12)
        np.testing.assert_allclose(F[1], [0.05, 0.245, 0.0], atol=1e-12)


def distribute(system, names, theta, F_o, f_int):
    context = system.CreateDefaultContext()
    system.GetInputPort("wrench_desired").FixValue(context, F_o)
    system.GetInputPort("object.estimated_state").FixValue(context, [0.0, 0.12, theta, 0.1, -0.2, 0.3])
    system.GetInputPort("internal_force").FixValue(context, f_int)
    return np.concatenate([system.GetOutputPort(f"{n}.wrench_desired").Eval(context) for n in names])


@pytest.mark.parametrize("k", [2, 3])
def test_force_distributor_invariants(k):
    """K 17-18 at a turned object: the internal part makes no net wrench,
    W (I - W^+ W) f = 0, and W W^+ = I, so the arms apply F_o^d exactly; the
    part from F_o^d is the least-norm one, orthogonal to the internal part."""
    names = ["arm_a", "arm_b", "arm_c"][:k]
    grasps = [[-0.022, 0.0], [0.022, 0.0], [0.0, 0.022]][:k]
    system = ForceDistributor(arm_names=names, grasp_points=grasps)
    rng = np.random.default_rng(10 + k)
    theta = 0.4
    p = [rotate_planar(theta, g) for g in grasps]
    W = np.hstack([PLANAR.grasp_block(pi) for pi in p])
    # K 18 written out here, independent of grasp.py.
    projector = np.eye(3 * k) - W.T @ np.linalg.inv(W @ W.T) @ W
    for _ in range(5):
        F_o, f_int = rng.normal(size=3), rng.normal(size=3 * k)
        internal = distribute(system, names, theta, np.zeros(3), f_int)
        external = distribute(system, names, theta, F_o, np.zeros(3 * k))
        both = distribute(system, names, theta, F_o, f_int)
        # The grasp lever arms are 2 cm: |W| ~ 1, so 1e-12 is rounding.
        np.testing.assert_allclose(W @ internal, 0.0, atol=1e-12)
        np.testing.assert_allclose(W @ external, F_o, atol=1e-12)
        np.testing.assert_allclose(both, external + internal, atol=1e-12)
        # The internal part is f_int^d projected, and not nothing: for k >= 2
        # the null space of W has dimension 3 (k - 1).
        np.testing.assert_allclose(internal, projector @ f_int, atol=1e-12)
        assert np.linalg.norm(internal) > 0.1 * np.linalg.norm(f_int)
        assert abs(external @ internal) < 1e-12 * np.linalg.norm(external) * np.linalg.norm(internal) + 1e-15
        # Least norm: adding any null-space wrench only lengthens it.
        assert np.linalg.norm(external) <= np.linalg.norm(both) + 1e-15
    W_pinv = grasp_pseudo_inverse(W)
    np.testing.assert_allclose(W @ W_pinv, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(W @ internal_force_projector(W, W_pinv), 0.0, atol=1e-12)


def test_force_distributor_refuses_mismatched_arms():
    with pytest.raises(ValueError, match="one grasp point per arm"):
        ForceDistributor(arm_names=["arm_a", "arm_b"], grasp_points=[[0.0, 0.0]])
    with pytest.raises(ValueError, match="distinct"):
        ForceDistributor(arm_names=["arm_a", "arm_a"], grasp_points=[[-0.02, 0.0], [0.02, 0.0]])
