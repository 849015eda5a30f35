"""Contract tests of the Kawasaki et al. LeafSystems, against hand computation."""

import math

import numpy as np
import pytest

from coopmanip.systems.desired_trajectory import CircleReference, DesiredObjectTrajectory, minimum_jerk
from coopmanip.systems.force_distributor import ForceDistributor
from coopmanip.systems.grasp import grasp_block
from coopmanip.systems.object_model import object_regressor
from coopmanip.systems.object_reference_model import ObjectReferenceModel, object_reference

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
    assert system.GetOutputPort("desired_state").size() == 6
    assert system.GetOutputPort("desired_acceleration").size() == 3
    context = system.CreateDefaultContext()
    context.SetTime(1.5)
    np.testing.assert_allclose(system.GetOutputPort("desired_state").Eval(context)[:3], [-0.03, 0.12, 0.0],
                               atol=1e-15)


def test_object_regressor_is_the_object_dynamics():
    m, inertia = 0.05, 7.5e-6
    a = np.array([0.3, -0.2, 4.0])
    np.testing.assert_allclose(object_regressor(a) @ [m, inertia], [m * a[0], m * (a[1] + G), inertia * a[2]])


def test_object_reference_model_contract():
    system = ObjectReferenceModel(period=5e-4, rho=100.0, object_gain=[5.0, 5.0, 0.05],
                                  adaptation_gain=[0.01, 0.001], initial_estimate=[0.04, 1e-5])
    for name, size in [("desired_state", 6), ("desired_acceleration", 3), ("object_state", 6)]:
        assert system.GetInputPort(name).size() == size
    for name, size in [("wrench_desired", 3), ("residual", 3), ("reference_velocity", 3),
                       ("reference_acceleration", 3), ("parameter_estimate", 2)]:
        assert system.GetOutputPort(name).size() == size
    assert system.num_discrete_state_groups() == 1
    context = system.CreateDefaultContext()
    r_d, rd_d, rdd_d = np.array([0.01, 0.12, 0.0]), np.array([0.1, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    r_o, rd_o = np.array([0.0, 0.121, 0.001]), np.array([0.05, 0.01, 0.0])
    system.GetInputPort("desired_state").FixValue(context, np.concatenate([r_d, rd_d]))
    system.GetInputPort("desired_acceleration").FixValue(context, rdd_d)
    system.GetInputPort("object_state").FixValue(context, np.concatenate([r_o, rd_o]))
    # By hand: e_o = (0.01, -0.001, -0.001); r'_or = r'_d + 100 e_o = (1.1, -0.1, -0.1);
    # s_o = r'_o - r'_or = (-1.05, 0.11, 0.1); r''_or = r''_d + 100 (r'_d - r'_o) = (5, 0, 0).
    s_o = np.array([-1.05, 0.11, 0.1])
    np.testing.assert_allclose(system.GetOutputPort("residual").Eval(context), s_o, atol=1e-12)
    np.testing.assert_allclose(system.GetOutputPort("reference_velocity").Eval(context), [1.1, -0.1, -0.1],
                               atol=1e-12)
    np.testing.assert_allclose(system.GetOutputPort("reference_acceleration").Eval(context), [5.0, 0, 0],
                               atol=1e-12)
    F_expected = np.array([0.04 * 5.0, 0.04 * G, 0.0]) - np.array([5.0, 5.0, 0.05]) * s_o
    np.testing.assert_allclose(system.GetOutputPort("wrench_desired").Eval(context), F_expected, atol=1e-12)
    # One step of K 15: sigma^ - h Gamma_o Y_o^T s_o.
    update = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).CopyToVector()
    Y = object_regressor([5.0, 0.0, 0.0])
    np.testing.assert_allclose(update, [0.04, 1e-5] - 5e-4 * np.array([0.01, 0.001]) * (Y.T @ s_o), atol=1e-15)


def test_known_variant_has_no_object_feedback():
    terms = object_reference(np.zeros(3), np.ones(3), np.zeros(3), np.zeros(3), np.zeros(3),
                             np.array([0.05, 7.5e-6]), rho=100.0, K_o=np.ones(3), feedback=False)
    np.testing.assert_allclose(terms.F_o_desired, terms.Y_o @ [0.05, 7.5e-6])


@pytest.mark.parametrize("k", [2, 3])
def test_force_distributor_contract(k):
    names = ["arm_a", "arm_b", "arm_c"][:k]
    grasps = [[-0.022, 0.0], [0.022, 0.0], [0.0, 0.022]][:k]
    system = ForceDistributor(arm_names=names, grasp_points=grasps)
    assert system.GetInputPort("wrench_desired").size() == 3
    assert system.GetInputPort("object_state").size() == 6
    assert system.GetInputPort("internal_force").size() == 3 * k
    context = system.CreateDefaultContext()
    theta = 0.3
    F_o = np.array([0.1, 0.49, 0.002])
    f_int = np.random.default_rng(k).normal(size=3 * k)
    system.GetInputPort("wrench_desired").FixValue(context, F_o)
    system.GetInputPort("object_state").FixValue(context, [0.0, 0.12, theta, 0, 0, 0])
    system.GetInputPort("internal_force").FixValue(context, f_int)
    F = [system.GetOutputPort(f"{n}.wrench_desired").Eval(context) for n in names]
    c, s = math.cos(theta), math.sin(theta)
    p = [np.array([c * x - s * z, s * x + c * z]) for x, z in grasps]
    np.testing.assert_allclose(sum(grasp_block(p[i]) @ F[i] for i in range(k)), F_o, atol=1e-12)
    if k == 2:
        # Two arms on a horizontal axis, f_int = 0 and no moment: each takes
        # half the force and no moment.
        system.GetInputPort("wrench_desired").FixValue(context, [0.1, 0.49, 0.0])
        system.GetInputPort("internal_force").FixValue(context, np.zeros(6))
        system.GetInputPort("object_state").FixValue(context, [0, 0.12, 0.0, 0, 0, 0])
        F = [system.GetOutputPort(f"{n}.wrench_desired").Eval(context) for n in names]
        np.testing.assert_allclose(F[0], [0.05, 0.245, 0.0], atol=1e-12)
        np.testing.assert_allclose(F[1], [0.05, 0.245, 0.0], atol=1e-12)
