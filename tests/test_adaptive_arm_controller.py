"""Contract of AdaptiveArmController (K 20-29) and its pure functions, against
K 23-28 written out in plain numpy, and against Drake's dynamics of the arm."""

import math

import numpy as np
import pytest
from pydrake.multibody.tree import MultibodyForces

from coopmanip.diagrams.config.scenario import Scenario
from coopmanip.diagrams.station.arms import MakeArmPlant
from coopmanip.systems.arms.arm_regressor import ArmRegressor
from coopmanip.systems.arms.planar_arm import PlanarArm, link_lengths_from_plant
from coopmanip.systems.common.linear_algebra import MIN_RECIPROCAL_CONDITION, inverse_3x3
from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.hardware.sensor_monitor import WristSensorMonitor
from coopmanip.systems.kawasaki.arm_controller import AdaptiveArmController, AdaptiveArmGains
from coopmanip.systems.kawasaki.terms import ArmReference, adaptive_law_terms, arm_reference_terms


def arm_reference(r_o, rd_o, r_d, rd_d, rdd_d, p_O, **options):
    """K 23 of planar states: the generic terms with the planar task space."""
    return arm_reference_terms(PLANAR, PLANAR.split_object_state(np.r_[r_o, rd_o]),
                               PLANAR.split_object_state(np.r_[r_d, rd_d]), np.asarray(rdd_d, dtype=float), p_O,
                               **options)


def adaptive_law(*args, **options):
    """K 25-29 with a planar arm's kinematics (its closed-form inverse)."""
    return adaptive_law_terms(*args, **options)

H = 5e-4  # the paper's control period
# Gains unlike the paper's round numbers, and Gamma large enough that one
# update moves sigma^ visibly: a slip between two gains cannot hide.
GAINS = AdaptiveArmGains(K=np.array([400.0, 300.0, 6.0]), rho=50.0, Omega=np.array([3e-3, 2e-3, 0.05]),
                         Psi=np.array([1.5, 0.8, 7.0]), Gamma=0.37, filter_time_constant=0.004)
# K 23-28 by hand and the system agree to rounding: the largest entries
# (tau ~ 10 N m, r''_ir ~ 1e3) times a few ulps.
EXACT = {"rtol": 1e-9, "atol": 1e-11}


class Arm:
    """Arm A of the paper's experiment, as the Kawasaki wiring builds it."""

    def __init__(self, config):
        self.config = config
        self.plant = MakeArmPlant(config, PLANAR)
        instance = self.plant.GetModelInstanceByName(config.name)
        self.kinematics = PlanarArm(*link_lengths_from_plant(self.plant, instance))
        # The lead is moving construction to ArmRegressor.from_plant(plant).
        from_plant = getattr(ArmRegressor, "from_plant", None)
        self.regressor = from_plant(self.plant) if from_plant else ArmRegressor(self.plant)
        self.grasp = np.array(config.grasp.position)
        # The start of the paper's experiment: object at (0, 0.12), theta = 0.
        p = np.array([0.0, 0.12]) + self.grasp
        self.q0 = self.kinematics.closed_form_inverse([p[0], p[1], config.grasp.angle], elbow=config.elbow)


@pytest.fixture(scope="module")
def arm():
    return Arm(Scenario().arms[0])


def by_hand(arm, gains, *, x, F, x_o, x_d, a_d, F_d, sigma, eta, z, use_force=True, adapt=True):
    """K 23-28 and one explicit Euler step, in plain numpy."""
    q, v = x[:3], x[3:]
    r_o, rd_o, r_d, rd_d = x_o[:3], x_o[3:], x_d[:3], x_d[3:]
    c, s_ = math.cos(r_o[2]), math.sin(r_o[2])
    p = np.array([[c, -s_], [s_, c]]) @ arm.grasp  # p_oci = R(theta_o) p_oci^O
    w = rd_o[2]
    W_T = np.array([[1.0, 0.0, -p[1]], [0.0, 1.0, p[0]], [0.0, 0.0, 1.0]])  # W_i^T (K 20)
    # p' = w (-p_z, p_x), so d/dt(-p_z) = -w p_x and d/dt(p_x) = -w p_z.
    W_T_dot = np.array([[0.0, 0.0, -w * p[0]], [0.0, 0.0, -w * p[1]], [0.0, 0.0, 0.0]])
    e_o = r_d - r_o
    dF = F_d - F  # K 23
    dF_rate = (dF - z) / gains.filter_time_constant
    rd_r = W_T @ rd_d + gains.rho * W_T @ e_o  # K 21, K 23
    rdd_r = W_T @ a_d + W_T_dot @ rd_d + gains.rho * (W_T @ (rd_d - rd_o) + W_T_dot @ e_o)
    if use_force:
        rd_r = rd_r + gains.Omega * dF + gains.Psi * eta
        rdd_r = rdd_r + gains.Omega * dF_rate + gains.Psi * dF
    J, J_dot = arm.kinematics.jacobian(q), arm.kinematics.jacobian_dot(q, v)
    s = J @ v - rd_r  # K 26
    qd_r = np.linalg.solve(J, rd_r)
    qdd_r = np.linalg.solve(J, rdd_r - J_dot @ qd_r)
    Y = np.linalg.solve(J.T, arm.regressor.joint_regressor(q, v, qd_r, qdd_r))  # Y_i = J^-T Y_q
    u = Y @ sigma + F_d - gains.K * s  # K 26
    return {
        "rd_r": rd_r, "s": s, "tau": J.T @ u,  # K 29
        "sigma": sigma - H * gains.Gamma * (Y.T @ s) if adapt else sigma,  # K 28
        "eta": eta + H * dF if use_force else eta,  # K 24
        "z": z + H * dF_rate,
    }


def random_inputs(arm, rng):
    """One operating point near the experiment's start, every term nonzero."""
    x = np.concatenate([arm.q0 + rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.5, 0.5, 3)])
    assert np.linalg.svd(arm.kinematics.jacobian(x[:3]), compute_uv=False)[-1] > 0.02
    return {
        "x": x,
        "F": rng.normal(0.0, 0.3, 3),
        "x_o": np.concatenate([[0.001, 0.121, 0.02], rng.normal(0.0, 0.05, 3)]) + rng.normal(0.0, 0.002, 6),
        "x_d": np.concatenate([[0.0, 0.12, 0.0], rng.normal(0.0, 0.05, 3)]),
        "a_d": rng.normal(0.0, 0.5, 3),
        "F_d": rng.normal(0.0, 0.3, 3),
        "sigma": arm.regressor.true_parameters() * rng.uniform(0.5, 1.5, arm.regressor.num_parameters),
        "eta": rng.normal(0.0, 0.01, 3),
        "z": rng.normal(0.0, 0.3, 3),
    }


def make_controller(arm, *, adapt=True, use_force=True):
    return AdaptiveArmController(
        kinematics=arm.kinematics, regressor=arm.regressor, grasp_point=arm.grasp, gains=GAINS, period=H,
        initial_estimate=np.zeros(arm.regressor.num_parameters), adapt=adapt, use_force=use_force,
    )


def fix(controller, context, inputs):
    for port, key in [("estimated_state", "x"), ("wrench_measured", "F"), ("object.estimated_state", "x_o"),
                      ("desired_state", "x_d"), ("desired_acceleration", "a_d"), ("wrench_desired", "F_d")]:
        controller.GetInputPort(port).FixValue(context, inputs[key])
    state = context.get_mutable_discrete_state()
    for group, key in enumerate(["sigma", "eta", "z"]):
        state.get_mutable_vector(group).SetFromVector(inputs[key])


def test_ports_and_state(arm):
    controller = make_controller(arm)
    p = arm.regressor.num_parameters
    inputs = [("estimated_state", 6), ("wrench_measured", 3), ("object.estimated_state", 6), ("desired_state", 6),
              ("desired_acceleration", 3), ("wrench_desired", 3)]
    outputs = [("actuation", 3), ("residual", 3), ("parameter_estimate", p), ("force_integral", 3)]
    assert [(controller.get_input_port(i).get_name(), controller.get_input_port(i).size())
            for i in range(controller.num_input_ports())] == inputs
    assert [(controller.get_output_port(i).get_name(), controller.get_output_port(i).size())
            for i in range(controller.num_output_ports())] == outputs
    assert controller.num_continuous_states() == 0
    assert controller.num_discrete_state_groups() == 3
    context = controller.CreateDefaultContext()
    assert [context.get_discrete_state(i).size() for i in range(3)] == [p, 3, 3]
    # The estimates are state: no input reaches them within a tick.
    for name in ("parameter_estimate", "force_integral"):
        output = controller.GetOutputPort(name).get_index()
        assert not any(controller.HasDirectFeedthrough(i, output) for i in range(6))
    assert controller.HasDirectFeedthrough(controller.GetInputPort("wrench_measured").get_index(),
                                           controller.GetOutputPort("actuation").get_index())
    timing = controller.GetUniquePeriodicDiscreteUpdateAttribute()
    assert (timing.period_sec(), timing.offset_sec()) == (H, 0.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_outputs_and_one_update_are_K_23_to_28(arm, seed):
    inputs = random_inputs(arm, np.random.default_rng(seed))
    expected = by_hand(arm, GAINS, **inputs)
    controller = make_controller(arm)
    context = controller.CreateDefaultContext()
    fix(controller, context, inputs)
    np.testing.assert_allclose(controller.GetOutputPort("actuation").Eval(context), expected["tau"], **EXACT)
    np.testing.assert_allclose(controller.GetOutputPort("residual").Eval(context), expected["s"], **EXACT)
    np.testing.assert_allclose(controller.GetOutputPort("parameter_estimate").Eval(context), inputs["sigma"])
    np.testing.assert_allclose(controller.GetOutputPort("force_integral").Eval(context), inputs["eta"])
    update = controller.EvalUniquePeriodicDiscreteUpdate(context)
    # The increments, not the states: a 10 % slip in Gamma is 1e-6 of sigma^.
    np.testing.assert_allclose(update.get_vector(0).CopyToVector() - inputs["sigma"],
                               expected["sigma"] - inputs["sigma"], **EXACT)
    np.testing.assert_allclose(update.get_vector(1).CopyToVector() - inputs["eta"],
                               expected["eta"] - inputs["eta"], **EXACT)
    np.testing.assert_allclose(update.get_vector(2).CopyToVector() - inputs["z"],
                               expected["z"] - inputs["z"], **EXACT)


def test_sensorless_and_known_variants(arm):
    """use_force=False drops Omega dF + Psi eta from K 23 and freezes eta;
    adapt=False freezes sigma^ (K §4, §5)."""
    inputs = random_inputs(arm, np.random.default_rng(7))
    for adapt, use_force in [(True, False), (False, True)]:
        expected = by_hand(arm, GAINS, **inputs, use_force=use_force, adapt=adapt)
        controller = make_controller(arm, adapt=adapt, use_force=use_force)
        context = controller.CreateDefaultContext()
        fix(controller, context, inputs)
        tau = controller.GetOutputPort("actuation").Eval(context)
        np.testing.assert_allclose(tau, expected["tau"], **EXACT)
        update = controller.EvalUniquePeriodicDiscreteUpdate(context)
        np.testing.assert_array_equal(update.get_vector(0).CopyToVector() == inputs["sigma"], not adapt)
        np.testing.assert_array_equal(update.get_vector(1).CopyToVector() == inputs["eta"], not use_force)
        np.testing.assert_allclose(update.get_vector(0).CopyToVector(), expected["sigma"], **EXACT)


def test_constructor_refuses_what_it_cannot_control(arm):
    with pytest.raises(ValueError, match="3-joint"):
        AdaptiveArmController(kinematics=PlanarArm((0.0, 0.0), (0.1, 0.1)), regressor=arm.regressor,
                              grasp_point=arm.grasp, gains=GAINS, period=H,
                              initial_estimate=np.zeros(arm.regressor.num_parameters))
    with pytest.raises(ValueError, match="parameters"):
        AdaptiveArmController(kinematics=arm.kinematics, regressor=arm.regressor, grasp_point=arm.grasp,
                              gains=GAINS, period=H, initial_estimate=np.zeros(3))


def test_gains_are_checked():
    good = {"K": [500.0, 500.0, 5.0], "rho": 100.0, "Omega": [1e-3, 1e-3, 0.1], "Psi": [1.0, 1.0, 10.0],
            "Gamma": 1e-3,
                "filter_time_constant": 5e-3}
    gains = AdaptiveArmGains(**good)
    assert isinstance(gains.K, np.ndarray) and not gains.K.flags.writeable
    for field, value, match in [("K", [500.0, 0.0, 5.0], "positive"), ("K", [1.0, 2.0], "3 finite"),
                                ("Omega", [-1e-3, 0, 0], ">= 0"), ("Psi", [np.nan, 1, 1], "3 finite"),
                                ("rho", 0.0, "positive"), ("filter_time_constant", -1.0, "positive"),
                                ("Gamma", math.inf, "finite")]:
        with pytest.raises(ValueError, match=match):
            AdaptiveArmGains(**{**good, field: value})


# --- arm_reference (K 21-23) -----------------------------------------------------


def test_arm_reference_by_hand():
    # Object turned a quarter turn: p_oci^O = (-0.02, 0) points along -z,
    # p = (0, -0.02). Measured at the desired pose, so e_o = 0.
    r = np.array([0.0, 0.1, math.pi / 2])
    rd_o = np.array([0.0, 0.0, 2.0])
    rd_d = np.array([0.1, 0.0, 1.0])
    ref = arm_reference(r, rd_o, r, rd_d, np.array([0.0, 0.3, 0.0]), (-0.02, 0.0), rho=100.0)
    # W^T r'_d = (v_x - w p_z, v_z + w p_x, w) = (0.1 + 0.02, 0, 1);
    # r''_ir = W^T (r''_d + rho (r'_d - r'_o)) + (W^T)' r'_d, with
    # r'_d - r'_o = (0.1, 0, -1): W^T (10, 0.3, -100) = (10 - 2, 0.3, -100),
    # (W^T)' r'_d = w_d w_o (-p_x, -p_z, 0) = (0, 0.04, 0).
    np.testing.assert_allclose(ref.rd_r, [0.12, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(ref.rdd_r, [8.0, 0.34, -100.0], atol=1e-12)
    forced = arm_reference(r, rd_o, r, rd_d, np.array([0.0, 0.3, 0.0]), (-0.02, 0.0), rho=100.0,
                           force_term=np.array([1.0, 2.0, 3.0]), force_term_rate=np.array([-1.0, 0.0, 1.0]))
    np.testing.assert_allclose(forced.rd_r, ref.rd_r + [1.0, 2.0, 3.0], atol=1e-15)
    np.testing.assert_allclose(forced.rdd_r, ref.rdd_r + [-1.0, 0.0, 1.0], atol=1e-12)


def _path(t, c):
    """A smooth object motion r(t) and its two derivatives."""
    r = c[0] + c[1] * t + c[2] * t**2 + c[3] * np.sin(3 * t)
    rd = c[1] + 2 * c[2] * t + 3 * c[3] * np.cos(3 * t)
    rdd = 2 * c[2] - 9 * c[3] * np.sin(3 * t)
    return r, rd, rdd


def test_arm_reference_is_the_grasp_point_motion_and_its_derivative():
    """With rho = 0 and the object on its desired path, r'_ir is the grasp
    point's velocity (twist duality, K 20) and r''_ir its acceleration; with
    rho > 0 and the object elsewhere, r''_ir is still d/dt r'_ir along the
    measured motion. Both by central differences of independent kinematics."""
    rng = np.random.default_rng(3)
    desired, measured = rng.normal(0, 0.3, (4, 3)), rng.normal(0, 0.3, (4, 3))
    p_O = np.array([0.022, -0.01])

    def grasp_point(t):
        r, _, _ = _path(t, desired)
        c, s = math.cos(r[2]), math.sin(r[2])
        return np.array([r[0] + c * p_O[0] - s * p_O[1], r[1] + s * p_O[0] + c * p_O[1], r[2]])

    def reference(t, rho):
        r_o, rd_o, _ = _path(t, desired if rho == 0 else measured)
        return arm_reference(r_o, rd_o, *_path(t, desired), tuple(p_O), rho=rho)

    eps = 1e-5
    for t in [0.1, 0.7, 1.3]:
        ref = reference(t, 0.0)
        # Differences of O(1) values over 2e-5: truncation eps^2 ~ 1e-10,
        # rounding 1e-16 / eps ~ 1e-11 (1e-6 for the second difference).
        first = (grasp_point(t + eps) - grasp_point(t - eps)) / (2 * eps)
        np.testing.assert_allclose(ref.rd_r, first, atol=1e-9)
        second = (grasp_point(t + eps) - 2 * grasp_point(t) + grasp_point(t - eps)) / eps**2
        np.testing.assert_allclose(ref.rdd_r, second, atol=1e-5)
        rate = (reference(t + eps, 7.0).rd_r - reference(t - eps, 7.0).rd_r) / (2 * eps)
        np.testing.assert_allclose(reference(t, 7.0).rdd_r, rate, atol=1e-8)


# --- adaptive_law (K 25-29) ------------------------------------------------------


def test_adaptive_law_at_the_actual_motion_is_the_arm_dynamics(arm):
    """With r'_ir = J q', r''_ir = J q'' + J' q' (so s_i = 0 and q'_r = q',
    q''_r = q''), F_i^d = 0 and sigma^ the arm's true parameters, the torque is
    the arm's inverse dynamics with its viscous damping: H q'' + C q' - tau_g
    + D q' from Drake."""
    rng = np.random.default_rng(11)
    plant, context = arm.plant, arm.plant.CreateDefaultContext()
    sigma = arm.regressor.true_parameters()
    damping = sigma[arm.regressor.num_inertial_parameters:][:3]
    for _ in range(5):
        q, v, a = arm.q0 + rng.uniform(-0.3, 0.3, 3), rng.normal(0, 1, 3), rng.normal(0, 3, 3)
        J, J_dot = arm.kinematics.jacobian(q), arm.kinematics.jacobian_dot(q, v)
        law = adaptive_law(arm.kinematics, arm.regressor, q, v, ArmReference(J @ v, J @ a + J_dot @ v),
                           np.zeros(3), sigma, K=GAINS.K, Gamma=GAINS.Gamma)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        expected = (plant.CalcInverseDynamics(context, a, MultibodyForces(plant))
                    - plant.CalcGravityGeneralizedForces(context) + damping * v)
        np.testing.assert_allclose(law.s, 0.0, atol=1e-14)
        # J^-1 amplifies rounding by the Jacobian's condition (~1e2 here).
        np.testing.assert_allclose(law.tau, expected, rtol=1e-9, atol=1e-10)
        # s = 0: nothing to adapt.
        np.testing.assert_allclose(law.adaptation_rate, 0.0, atol=1e-12)


def test_adaptive_law_feedback_and_adaptation_terms(arm):
    """tau is affine in F_i^d and K_i s_i through J^T (K 26, 29), and the
    adaptation rate is -Gamma Y_i^T s_i with Y_i = J^-T Y_q (K 28)."""
    rng = np.random.default_rng(5)
    q, v = arm.q0 + rng.uniform(-0.1, 0.1, 3), rng.normal(0, 0.5, 3)
    ref = ArmReference(rng.normal(0, 0.5, 3), rng.normal(0, 3, 3))
    sigma = rng.normal(0, 0.05, arm.regressor.num_parameters)
    F_d = rng.normal(0, 0.3, 3)
    law = adaptive_law(arm.kinematics, arm.regressor, q, v, ref, F_d, sigma, K=GAINS.K, Gamma=GAINS.Gamma)
    free = adaptive_law(arm.kinematics, arm.regressor, q, v, ref, np.zeros(3), sigma,
                        K=np.zeros(3), Gamma=1.0)
    J = arm.kinematics.jacobian(q)
    np.testing.assert_allclose(law.s, J @ v - ref.rd_r, atol=1e-15)
    np.testing.assert_allclose(law.tau - free.tau, J.T @ (F_d - GAINS.K * law.s), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(law.adaptation_rate, GAINS.Gamma * free.adaptation_rate,
                               rtol=1e-12, atol=1e-15)
    # The rate is -Y_i^T s_i: along any direction d of sigma, -(Y_i d) . s_i,
    # with Y_i d = J^-T (tau(sigma) - tau(sigma - d)) read off the law itself.
    d = rng.normal(size=arm.regressor.num_parameters)
    Y_i_d = (free.tau - adaptive_law(arm.kinematics, arm.regressor, q, v, ref, np.zeros(3), sigma - d,
                                     K=np.zeros(3), Gamma=1.0).tau)
    np.testing.assert_allclose(free.adaptation_rate @ d, -np.linalg.solve(J.T, Y_i_d) @ law.s, rtol=1e-9)


@pytest.mark.parametrize("fallback, monitored", [("hold_integral", True), ("sensorless", True), ("none", True),
                                                  ("hold_integral", False)])
def test_a_reading_that_is_not_a_number_enters_no_state(arm, fallback, monitored):
    """One tick with a NaN wrench entry, then numbers again: every state group
    stays finite (the filter z of dF' and eta_i hold their values, sigma_i^
    pauses), and the torque is a number on every tick, before and after the
    monitor's release."""
    monitor = WristSensorMonitor.from_times(size=3, max_wrench=[20.0, 20.0, 2.0], max_jump=[1.0, 1.0, 1.0],
                                            frozen_time=0.01, frozen_tolerance=1e-9, hold_off=2 * H, period=H)
    controller = AdaptiveArmController(
        kinematics=arm.kinematics, regressor=arm.regressor, grasp_point=arm.grasp, gains=GAINS, period=H,
        initial_estimate=np.zeros(arm.regressor.num_parameters), monitor=monitor if monitored else None,
        fallback=fallback)
    context = controller.CreateDefaultContext()
    inputs = random_inputs(arm, np.random.default_rng(4))
    fix(controller, context, inputs)
    F = inputs["F"]
    readings = [F, F + 0.01, np.array([np.nan, F[1], F[2]])] + [F + 0.01 * j for j in range(2, 8)]
    groups = (0, 1, 2)  # sigma_i^, eta_i, z
    for k, reading in enumerate(readings):
        controller.GetInputPort("wrench_measured").FixValue(context, reading)
        tau = controller.GetOutputPort("actuation").Eval(context)
        assert np.all(np.isfinite(tau)), (k, tau)
        before = [context.get_discrete_state(g).CopyToVector() for g in groups]
        context.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(context))
        after = [context.get_discrete_state(g).CopyToVector() for g in groups]
        for g in range(context.num_discrete_state_groups()):
            assert np.all(np.isfinite(context.get_discrete_state(g).CopyToVector())), (k, g)
        if k == 2:
            for g in groups:
                np.testing.assert_array_equal(after[g], before[g])
    if monitored:
        assert controller.GetOutputPort("sensor_healthy").Eval(context)[0] == 1.0


# --- inverse_3x3 -----------------------------------------------------------------


def test_inverse_3x3_inverts_and_refuses_singular_matrices():
    rng = np.random.default_rng(2)
    for _ in range(20):
        A = rng.normal(size=(3, 3))
        # Rounding grows with the condition number: cond * eps, with margin.
        np.testing.assert_allclose(inverse_3x3(A) @ A, np.eye(3), atol=1e-14 * np.linalg.cond(A))
    # Exactly singular, and singular to rounding at any scale: the test is
    # relative to the matrix's norm, so scaling does not change the verdict.
    singular = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]])
    nearly = np.diag([1.0, 1.0, 1e-13])
    for A in [singular, nearly, 1e-9 * nearly, 1e9 * nearly, np.zeros((3, 3))]:
        with pytest.raises(np.linalg.LinAlgError, match="singular to working precision"):
            inverse_3x3(A)
    # A small but well-conditioned matrix is fine (det = 1e-30 here).
    np.testing.assert_allclose(inverse_3x3(1e-10 * np.eye(3)), 1e10 * np.eye(3))
    # Just on either side of the threshold: diag(1, 1, x) has adjugate
    # diag(x, x, 1), so its reciprocal condition is x / sqrt((2 + x^2)(1 + 2 x^2)) ~ x / sqrt(2).
    inverse_3x3(np.diag([1.0, 1.0, 1.6 * MIN_RECIPROCAL_CONDITION]))
    with pytest.raises(np.linalg.LinAlgError):
        inverse_3x3(np.diag([1.0, 1.0, 1.2 * MIN_RECIPROCAL_CONDITION]))
    with pytest.raises(np.linalg.LinAlgError, match="not finite"):
        inverse_3x3(np.array([[1.0, 0, 0], [0, np.nan, 0], [0, 0, 1]]))
    with pytest.raises(ValueError, match="3 x 3"):
        inverse_3x3(np.eye(2))
