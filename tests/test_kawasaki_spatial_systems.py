"""The Kawasaki et al. systems in the spatial task space (m = 6), and the generic
terms (systems/kawasaki/terms.py) against the planar fast paths.

Contract tests of the spatial ObjectReferenceModel and AdaptiveArmController
(ports, sizes, one update against K 13-16 and K 21-28 in plain numpy at a
random rotation, with a UR5's Pinocchio kinematics and regressor), the
spatial distributor's invariants (K 17-18), the spatial reference's
derivatives (the spatial reference scenario (docs/scenarios.md)), V of K 35 spatially, and the generic path equal to
the planar fast path on planar inputs to 1e-12 (so the planar experiment's
numbers cannot move).
"""

import dataclasses as dc
import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.station.station import MakeStation
from coopmanip.systems.arms.arm_kind import ArmKind
from coopmanip.systems.arms.arm_model import ArmModel
from coopmanip.systems.arms.planar_arm import PlanarArm
from coopmanip.systems.common import rotations
from coopmanip.systems.common.desired_trajectory import DesiredObjectTrajectory, SpatialCircleReference
from coopmanip.systems.common.grasp import distribute_wrench
from coopmanip.systems.common.linear_algebra import checked_inverse
from coopmanip.systems.common.task_space import PLANAR, SPATIAL
from coopmanip.systems.kawasaki import terms as kt
from coopmanip.systems.kawasaki.arm_controller import AdaptiveArmController, AdaptiveArmGains
from coopmanip.systems.kawasaki.force_distributor import ForceDistributor, ObjectFrameDistribution
from coopmanip.systems.kawasaki.lyapunov import kawasaki_lyapunov, quadratic, task_space_inertias
from coopmanip.systems.kawasaki.object_reference_model import ObjectGains, ObjectReferenceModel

G = 9.81
H = 1e-3  # the spatial scenario's control period (the spatial reference scenario (docs/scenarios.md))
SAMPLES = 30
# The box of the spatial reference scenario (docs/scenarios.md) with a deliberately wrong estimate: products of
# inertia nonzero, so every column of Y_o acts.
SIGMA_O = np.array([2.0, 0.0217, 0.0133, 0.0217, 0.0, 0.0, 0.0])
SIGMA_HAT = np.array([1.7, 0.03, 0.011, 0.025, 0.002, -0.001, 0.0015])
K_O = np.array([30.0, 25.0, 35.0, 0.4, 0.3, 0.5])
GAMMA_O = np.array([0.01, 1e-3, 2e-3, 1.5e-3, 1e-3, 3e-3, 2e-3])


def hat(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def drake_R(rpy):
    return RotationMatrix(RollPitchYaw(rpy)).matrix()


def log_R(R):
    """The rotation vector of R, from Drake's AngleAxis."""
    aa = RotationMatrix(R).ToAngleAxis()
    return aa.angle() * aa.axis()


def left_jacobian(phi):
    """J_l of SO(3), the textbook forward form (not its inverse, which the code
    uses); 1 − cos θ as 2 sin²(θ/2), which keeps its digits at small θ."""
    theta = np.linalg.norm(phi)
    P = hat(phi)
    return np.eye(3) + 2 * math.sin(theta / 2) ** 2 / theta**2 * P + (theta - math.sin(theta)) / theta**3 * P @ P


def random_spatial_motion(rng, *, error=0.1):
    """A measured and a desired spatial object state near each other, every term nonzero."""
    rpy = np.array([rng.uniform(-math.pi, math.pi), rng.uniform(-1.2, 1.2), rng.uniform(-math.pi, math.pi)])
    p = np.array([0.0, 0.0, 0.4]) + rng.normal(0, 0.02, 3)
    R = drake_R(rpy)
    R_d = drake_R(rng.normal(0, error, 3)) @ R
    p_d = p + rng.normal(0, 0.01, 3)
    x_o = np.concatenate([p, rpy, rng.normal(0, 0.2, 3), rng.normal(0, 0.5, 3)])
    x_d = np.concatenate([p_d, RollPitchYaw(RotationMatrix(R_d)).vector(), rng.normal(0, 0.2, 3),
                          rng.normal(0, 0.5, 3)])
    return x_o, x_d, rng.normal(0, 1.0, 6)


# --- object states and the orientation error ------------------------------------


def test_object_state_layout():
    rng = np.random.default_rng(0)
    for _ in range(SAMPLES):
        x_o, _, _ = random_spatial_motion(rng)
        motion = SPATIAL.split_object_state(x_o)
        np.testing.assert_allclose(motion.R, drake_R(x_o[3:6]), atol=1e-15)
        np.testing.assert_array_equal(motion.twist, x_o[6:])
        np.testing.assert_array_equal(motion.omega, x_o[9:])
        np.testing.assert_array_equal(motion.pose[0], x_o[:3])
        np.testing.assert_allclose(SPATIAL.object_state(motion.pose, motion.twist), x_o, atol=1e-14)
    assert SPATIAL.object_state_size == 12 and PLANAR.object_state_size == 6
    with pytest.raises(ValueError, match="12 entries"):
        SPATIAL.split_object_state(np.zeros(13))


@pytest.mark.parametrize("angle", [1e-5, 5e-3, 1.5e-2, 0.3, 1.5, 2.8])
def test_left_jacobian_inverse(angle):
    """J_l⁻¹ inverts the textbook J_l, on both sides of the series threshold,
    and maps the left angular velocity of E to the rate of log(E) (central
    differences: truncation ~eps² |ω|³, rounding ~1e-16 / eps)."""
    rng = np.random.default_rng(int(angle * 1e5))
    phi = rng.normal(size=3)
    phi *= angle / np.linalg.norm(phi)
    np.testing.assert_allclose(rotations.left_jacobian_inverse(phi) @ left_jacobian(phi), np.eye(3), atol=1e-13)
    w = rng.normal(size=3)
    E = AngleAxis(angle, phi / angle).rotation()
    eps = 1e-6
    rate = (log_R(AngleAxis(eps * np.linalg.norm(w), w / np.linalg.norm(w)).rotation() @ E)
            - log_R(AngleAxis(-eps * np.linalg.norm(w), w / np.linalg.norm(w)).rotation() @ E)) / (2 * eps)
    np.testing.assert_allclose(rotations.left_jacobian_inverse(phi) @ w, rate, atol=1e-8)


def smooth_motion(t, c):
    """A spatial object state x(t) (12) with its rates: p quadratic plus a sine,
    R = R_z(a) R_y(b) R_x(c) with a, b, c smooth, ω = ȧ e_z + ḃ R_z e_y + ċ R_z R_y e_x."""
    p = c[0] + c[1] * t + c[2] * t**2 + 0.01 * np.sin(3 * t)
    pd = c[1] + 2 * c[2] * t + 0.03 * np.cos(3 * t)
    ang = c[3] + c[4] * t + c[5] * t**2
    dang = c[4] + 2 * c[5] * t
    _, pitch, yaw = ang
    Rz = drake_R([0.0, 0.0, yaw])
    Ry = drake_R([0.0, pitch, 0.0])
    omega = dang[2] * np.array([0, 0, 1.0]) + dang[1] * Rz @ [0, 1.0, 0] + dang[0] * Rz @ Ry @ [1.0, 0, 0]
    return np.concatenate([p, ang, pd, omega])


def test_reference_acceleration_is_the_rate_of_the_reference_velocity():
    """Spatially r̈_or = d/dt ṙ_or and r̈_ir = d/dt ṙ_ir along the measured
    motion, with the object off its desired path by ~0.2 rad: the exact rate
    of e_R (kawasaki_terms), by central differences of both motions."""
    rng = np.random.default_rng(4)
    measured_c, desired_c = rng.normal(0, 0.3, (6, 3)), rng.normal(0, 0.3, (6, 3))
    p_O = np.array([0.0, -0.15, 0.02])
    eps = 1e-5

    def terms(t):
        x_o, x_d = smooth_motion(t, measured_c), smooth_motion(t, desired_c)
        a_d = (smooth_motion(t + eps, desired_c)[6:] - smooth_motion(t - eps, desired_c)[6:]) / (2 * eps)
        m, d = SPATIAL.split_object_state(x_o), SPATIAL.split_object_state(x_d)
        obj = kt.object_reference_terms(SPATIAL, m, d, a_d, SIGMA_HAT, rho=7.0, K_o=K_O)
        arm = kt.arm_reference_terms(SPATIAL, m, d, a_d, p_O, rho=7.0)
        return obj, arm

    for t in [0.2, 0.9]:
        obj, arm = terms(t)
        assert np.linalg.norm(obj.e_o[3:]) > 0.05
        # Values O(1) over 2e-5: truncation eps^2 ~ 1e-10, rounding 1e-11;
        # a_d itself is a central difference (error ~1e-10, times 1).
        plus, minus = terms(t + eps), terms(t - eps)
        np.testing.assert_allclose(obj.rdd_or, (plus[0].rd_or - minus[0].rd_or) / (2 * eps), atol=1e-7)
        np.testing.assert_allclose(arm.rdd_r, (plus[1].rd_r - minus[1].rd_r) / (2 * eps), atol=1e-7)


# --- ObjectReferenceModel, spatial (K 13-16) --------------------------------------


def make_object_model(**options):
    kwargs = {"period": H, "gains": ObjectGains(rho=20.0, K=K_O, Gamma=GAMMA_O),
              "initial_estimate": SIGMA_HAT, "task_space": SPATIAL}
    return ObjectReferenceModel(**{**kwargs, **options})


def fix_object_model(system, context, x_o, x_d, a_d):
    system.GetInputPort("desired_state").FixValue(context, x_d)
    system.GetInputPort("desired_acceleration").FixValue(context, a_d)
    system.GetInputPort("object.estimated_state").FixValue(context, x_o)


def newton_euler(sigma, R, omega, rd_r, rdd_r):
    """M_o r̈_r + C_o ṙ_r + g_o of a box with parameters sigma, by hand:
    (m (v̇_r + g e_z), I_w ω̇_r + ω × (I_w ω_r)), I_w = R I_b Rᵀ."""
    m, xx, yy, zz, xy, xz, yz = sigma
    I_w = R @ np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]) @ R.T
    return np.concatenate([m * (rdd_r[:3] + [0, 0, G]), I_w @ rdd_r[3:] + np.cross(omega, I_w @ rd_r[3:])])


def object_by_hand(x_o, x_d, a_d, rho, sigma, *, feedback=True):
    """K 13-16 and one step of K 15 in plain numpy (the orientation error from
    Drake's AngleAxis, its rate through the textbook J_l)."""
    R, R_d = drake_R(x_o[3:6]), drake_R(x_d[3:6])
    v, w, v_d, w_d = x_o[6:9], x_o[9:], x_d[6:9], x_d[9:]
    e_R = log_R(R_d @ R.T)
    e_o = np.concatenate([x_d[:3] - x_o[:3], e_R])
    # E = R_d Rᵀ turns at ω_d − E ω (left), and log E at J_l⁻¹ of that.
    e_rate = np.concatenate([v_d - v, np.linalg.solve(left_jacobian(e_R), w_d - R_d @ R.T @ w)])
    rd_or = x_d[6:] + rho * e_o  # K 13
    rdd_or = a_d + rho * e_rate
    s_o = x_o[6:] - rd_or  # K 16
    F = newton_euler(sigma, R, w, rd_or, rdd_or) - (K_O * s_o if feedback else 0.0)  # K 14
    # Y_o column by column: Newton–Euler, gravity included, is linear in sigma.
    Y_o = np.column_stack([newton_euler(np.eye(7)[j], R, w, rd_or, rdd_or) for j in range(7)])
    return {"e_o": e_o, "s_o": s_o, "rd_or": rd_or, "rdd_or": rdd_or, "F": F,
            "sigma_next": sigma - H * GAMMA_O * (Y_o.T @ s_o)}  # K 15


def test_spatial_object_model_ports():
    system = make_object_model()
    assert [(system.get_input_port(i).get_name(), system.get_input_port(i).size())
            for i in range(system.num_input_ports())] == [
        ("desired_state", 12), ("desired_acceleration", 6), ("object.estimated_state", 12)]
    assert [(system.get_output_port(i).get_name(), system.get_output_port(i).size())
            for i in range(system.num_output_ports())] == [
        ("wrench_desired", 6), ("residual", 6), ("reference_velocity", 6), ("reference_acceleration", 6),
        ("parameter_estimate", 7)]
    assert system.num_discrete_state_groups() == 1 and system.task_space() is SPATIAL
    timing = system.GetUniquePeriodicDiscreteUpdateAttribute()
    assert (timing.period_sec(), timing.offset_sec()) == (H, 0.0)
    for wrong in [{"gains": ObjectGains(rho=20.0, K=K_O[:3], Gamma=GAMMA_O)},
                  {"gains": ObjectGains(rho=20.0, K=K_O, Gamma=GAMMA_O[:2])}, {"initial_estimate": [0.0, 0.0]}]:
        with pytest.raises(ValueError, match="entries"):
            make_object_model(**wrong)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_spatial_object_model_is_K_13_to_16(seed):
    x_o, x_d, a_d = random_spatial_motion(np.random.default_rng(seed))
    expected = object_by_hand(x_o, x_d, a_d, 20.0, SIGMA_HAT)
    system = make_object_model()
    context = system.CreateDefaultContext()
    fix_object_model(system, context, x_o, x_d, a_d)
    # Forces ~20 N and r̈_or ~ 100: a few ulps of those.
    exact = {"rtol": 1e-10, "atol": 1e-11}
    for port, key in [("residual", "s_o"), ("reference_velocity", "rd_or"), ("reference_acceleration", "rdd_or"),
                      ("wrench_desired", "F")]:
        np.testing.assert_allclose(system.GetOutputPort(port).Eval(context), expected[key], **exact, err_msg=port)
    update = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).CopyToVector()
    # The increments, not the states: a slip in one Gamma_o entry is 1e-6 of sigma^.
    np.testing.assert_allclose(update - SIGMA_HAT, expected["sigma_next"] - SIGMA_HAT, rtol=1e-9, atol=1e-16)
    assert np.all(np.abs(update - SIGMA_HAT) > 0)
    # K 40: no K_o s_o term.
    known = make_object_model(feedback=False)
    known_context = known.CreateDefaultContext()
    fix_object_model(known, known_context, x_o, x_d, a_d)
    np.testing.assert_allclose(known.GetOutputPort("wrench_desired").Eval(known_context),
                               object_by_hand(x_o, x_d, a_d, 20.0, SIGMA_HAT, feedback=False)["F"], **exact)


def test_spatial_object_model_on_target_is_newton_euler():
    """On the desired motion with the true parameters: s_o = 0, F_o^d is the
    box's Newton–Euler wrench (gyroscopic term included), nothing adapts."""
    rng = np.random.default_rng(9)
    x_o, _, a_d = random_spatial_motion(rng)
    system = make_object_model(initial_estimate=SIGMA_O)
    context = system.CreateDefaultContext()
    fix_object_model(system, context, x_o, x_o, a_d)
    R, w = drake_R(x_o[3:6]), x_o[9:]
    np.testing.assert_allclose(system.GetOutputPort("residual").Eval(context), 0.0, atol=0)
    np.testing.assert_allclose(system.GetOutputPort("wrench_desired").Eval(context),
                               newton_euler(SIGMA_O, R, w, x_o[6:], a_d), rtol=1e-13, atol=1e-15)
    update = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).CopyToVector()
    np.testing.assert_array_equal(update, SIGMA_O)


# --- AdaptiveArmController, spatial (K 20-29), on a UR5 ---------------------------

# Arm A of the spatial reference scenario (docs/scenarios.md): base at (0, -0.55, 0) turned +90° about z, grasping the
# box's -y face.
X_WB_A = RigidTransform(RollPitchYaw(0, 0, math.pi / 2), [0, -0.55, 0])
GRASP_A = np.array([0.0, -0.15, 0.0])
# Elbow up (the spatial scenarios' ik_guess): smallest singular value of J 0.22.
Q_ELBOW_UP = np.array([0.0, -1.0, 1.5, -0.5, math.pi / 2, 0.0])
# Unlike the paper's round numbers, and Gamma large enough that one update
# moves sigma^ visibly: a slip between two gains cannot hide.
SPATIAL_GAINS = AdaptiveArmGains(
    K=np.array([400.0, 300.0, 450.0, 6.0, 4.0, 5.0]), rho=20.0,
    Omega=np.array([3e-3, 2e-3, 1e-3, 0.05, 0.04, 0.03]), Psi=np.array([1.5, 0.8, 1.2, 7.0, 6.0, 5.0]),
    Gamma=0.37, filter_time_constant=0.004)


class UR5:
    """Arm A's kind: its Pinocchio kinematics and regressor, its own-model plant."""

    def __init__(self):
        kind = ArmKind(ArmModel("package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf",
                                tool_frame="tool0"),
                       name="ur5", task_space=SPATIAL, base=[0.0, -0.55, 0.0, 0.0, 0.0, math.pi / 2])
        assert kind.X_WB.IsNearlyEqualTo(X_WB_A, 1e-15)
        self.kinematics, self.regressor, self.plant = kind.kinematics, kind.regressor, kind.plant


@pytest.fixture(scope="module")
def ur5():
    return UR5()


def make_arm_controller(ur5, **options):
    kwargs = {"kinematics": ur5.kinematics, "regressor": ur5.regressor, "grasp_point": GRASP_A,
              "gains": SPATIAL_GAINS, "period": H, "initial_estimate": np.zeros(ur5.regressor.num_parameters),
              "task_space": SPATIAL}
    return AdaptiveArmController(**{**kwargs, **options})


def arm_by_hand(ur5, gains, *, x, F, x_o, x_d, a_d, F_d, sigma, eta, z, use_force=True, adapt=True):
    """K 21-28 and one explicit Euler step, in plain numpy."""
    q, v = x[:6], x[6:]
    R = drake_R(x_o[3:6])
    w_o = x_o[9:]
    obj = object_by_hand(x_o, x_d, a_d, gains.rho, SIGMA_HAT)  # r'_or and r''_or of K 13
    rd_or, rdd_or = obj["rd_or"], obj["rdd_or"]
    p = R @ GRASP_A  # p_oci = R_o p_oci^O
    W_T = np.block([[np.eye(3), -hat(p)], [np.zeros((3, 3)), np.eye(3)]])  # W_iᵀ (K 4, K 20)
    # d/dt(v + ω × p) with ṗ = ω_o × p: the extra ω × (ω_o × p).
    W_T_dot_rd_or = np.concatenate([np.cross(rd_or[3:], np.cross(w_o, p)), np.zeros(3)])
    dF = F_d - F  # K 23
    dF_rate = (dF - z) / gains.filter_time_constant
    rd_r = W_T @ rd_or  # K 21, K 23
    rdd_r = W_T @ rdd_or + W_T_dot_rd_or
    if use_force:
        rd_r = rd_r + gains.Omega * dF + gains.Psi * eta
        rdd_r = rdd_r + gains.Omega * dF_rate + gains.Psi * dF
    J, J_dot = ur5.kinematics.jacobian(q), ur5.kinematics.jacobian_dot(q, v)
    s = J @ v - rd_r  # K 26
    qd_r = np.linalg.solve(J, rd_r)
    qdd_r = np.linalg.solve(J, rdd_r - J_dot @ qd_r)
    Y = np.linalg.solve(J.T, ur5.regressor.joint_regressor(q, v, qd_r, qdd_r))  # Y_i = J⁻ᵀ Y_q
    u = Y @ sigma + F_d - gains.K * s  # K 26
    return {
        "s": s, "tau": J.T @ u,  # K 29
        "sigma": sigma - H * gains.Gamma * (Y.T @ s) if adapt else sigma,  # K 28
        "eta": eta + H * dF if use_force else eta,  # K 24
        "z": z + H * dF_rate,
    }


def random_arm_inputs(ur5, rng):
    x = np.concatenate([Q_ELBOW_UP + rng.uniform(-0.1, 0.1, 6), rng.normal(0.0, 0.3, 6)])
    assert np.linalg.svd(ur5.kinematics.jacobian(x[:6]), compute_uv=False)[-1] > 0.1
    x_o, x_d, a_d = random_spatial_motion(rng)
    return {
        "x": x, "F": rng.normal(0.0, 3.0, 6), "x_o": x_o, "x_d": x_d, "a_d": a_d,
        "F_d": rng.normal(0.0, 3.0, 6),
        "sigma": ur5.regressor.true_parameters() * rng.uniform(0.5, 1.5, ur5.regressor.num_parameters)
        + rng.normal(0.0, 0.01, ur5.regressor.num_parameters),
        "eta": rng.normal(0.0, 0.01, 6), "z": rng.normal(0.0, 3.0, 6),
    }


def fix_arm(controller, context, inputs):
    for port, key in [("estimated_state", "x"), ("wrench_measured", "F"), ("object.estimated_state", "x_o"),
                      ("desired_state", "x_d"), ("desired_acceleration", "a_d"), ("wrench_desired", "F_d")]:
        controller.GetInputPort(port).FixValue(context, inputs[key])
    state = context.get_mutable_discrete_state()
    for group, key in enumerate(["sigma", "eta", "z"]):
        state.get_mutable_vector(group).SetFromVector(inputs[key])


def test_spatial_arm_controller_ports(ur5):
    controller = make_arm_controller(ur5)
    p = ur5.regressor.num_parameters
    assert [(controller.get_input_port(i).get_name(), controller.get_input_port(i).size())
            for i in range(controller.num_input_ports())] == [
        ("estimated_state", 12), ("wrench_measured", 6), ("object.estimated_state", 12), ("desired_state", 12),
        ("desired_acceleration", 6), ("wrench_desired", 6)]
    assert [(controller.get_output_port(i).get_name(), controller.get_output_port(i).size())
            for i in range(controller.num_output_ports())] == [
        ("actuation", 6), ("residual", 6), ("parameter_estimate", p), ("force_integral", 6)]
    context = controller.CreateDefaultContext()
    assert [context.get_discrete_state(i).size() for i in range(3)] == [p, 6, 6]
    assert controller.task_space() is SPATIAL
    timing = controller.GetUniquePeriodicDiscreteUpdateAttribute()
    assert (timing.period_sec(), timing.offset_sec()) == (H, 0.0)


def test_spatial_arm_controller_refuses_what_it_cannot_control(ur5):
    planar_gains = AdaptiveArmGains(K=[500.0, 500.0, 5.0], rho=100.0, Omega=[1e-3, 1e-3, 0.1], Psi=[1, 1, 10],
                                    Gamma=1e-3, filter_time_constant=5e-3)
    for options, match in [({"gains": planar_gains}, "3 entries per diagonal"),
                           ({"grasp_point": [0.0, -0.15]}, "3 entries"),
                           ({"task_space": PLANAR}, "3-joint"),
                           ({"kinematics": PlanarArm((0.0, 0.0), (0.1, 0.1, 0.1))}, "6-joint")]:
        with pytest.raises(ValueError, match=match):
            make_arm_controller(ur5, **options)
    with pytest.raises(ValueError, match="K has"):
        AdaptiveArmGains(K=[1.0] * 6, rho=1.0, Omega=[0.0] * 3, Psi=[0.0] * 6, Gamma=1.0, filter_time_constant=1.0)


@pytest.mark.parametrize("seed, adapt, use_force", [(0, True, True), (1, True, True), (2, True, False),
                                                    (3, False, True)])
def test_spatial_arm_controller_is_K_21_to_28(ur5, seed, adapt, use_force):
    inputs = random_arm_inputs(ur5, np.random.default_rng(seed))
    expected = arm_by_hand(ur5, SPATIAL_GAINS, **inputs, adapt=adapt, use_force=use_force)
    controller = make_arm_controller(ur5, adapt=adapt, use_force=use_force)
    context = controller.CreateDefaultContext()
    fix_arm(controller, context, inputs)
    # Torques ~100 N m through J⁻¹ (condition ~10): a few ulps of those.
    exact = {"rtol": 1e-9, "atol": 1e-10}
    np.testing.assert_allclose(controller.GetOutputPort("actuation").Eval(context), expected["tau"], **exact)
    np.testing.assert_allclose(controller.GetOutputPort("residual").Eval(context), expected["s"], **exact)
    update = controller.EvalUniquePeriodicDiscreteUpdate(context)
    for group, key in enumerate(["sigma", "eta", "z"]):
        # The increments, not the states: a 10 % slip in a gain is 1e-6 of a state.
        np.testing.assert_allclose(update.get_vector(group).CopyToVector() - inputs[key],
                                   expected[key] - inputs[key], rtol=1e-9, atol=1e-13, err_msg=key)
    np.testing.assert_array_equal(update.get_vector(0).CopyToVector() == inputs["sigma"], not adapt)
    np.testing.assert_array_equal(update.get_vector(1).CopyToVector() == inputs["eta"], not use_force)


def test_spatial_adaptive_law_at_the_actual_motion_is_the_ur5_dynamics(ur5):
    """With ṙ_ir = J q̇, r̈_ir = J q̈ + J̇ q̇ (so s_i = 0, q̇_r = q̇, q̈_r = q̈),
    F_i^d = 0 and σ̂ the UR5's true parameters, τ is Drake's inverse dynamics
    of the same URDF, H q̈ + C q̇ − τ_g (no damping in the URDF)."""
    rng = np.random.default_rng(12)
    plant, context = ur5.plant, ur5.plant.CreateDefaultContext()
    sigma = ur5.regressor.true_parameters()
    for _ in range(5):
        q, v, a = Q_ELBOW_UP + rng.uniform(-0.3, 0.3, 6), rng.normal(0, 1, 6), rng.normal(0, 3, 6)
        J, J_dot = ur5.kinematics.jacobian(q), ur5.kinematics.jacobian_dot(q, v)
        law = kt.adaptive_law_terms(ur5.kinematics, ur5.regressor, q, v, kt.ArmReference(J @ v, J @ a + J_dot @ v),
                                    np.zeros(6), sigma, K=SPATIAL_GAINS.K, Gamma=SPATIAL_GAINS.Gamma)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        expected = plant.CalcInverseDynamics(context, a, MultibodyForces(plant)) - plant.CalcGravityGeneralizedForces(
            context)
        np.testing.assert_allclose(law.s, 0.0, atol=1e-13)
        # Torques ~30 N m; J⁻¹ amplifies rounding by cond(J) ~ 10.
        np.testing.assert_allclose(law.tau, expected, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(law.adaptation_rate, 0.0, atol=1e-10)


# --- ForceDistributor, spatial (K 17-18) ------------------------------------------

# the spatial reference scenario's grasps on the box's ±y faces, and a third on its top.
SPATIAL_GRASPS = [[0.0, -0.15, 0.0], [0.0, 0.15, 0.0], [0.05, 0.0, 0.1]]


def spatial_grasp_matrix(p_ocs):
    """W = [W_1 … W_k], W_i = [[I, 0], [S(p), I]] (K 4), written out here."""
    return np.hstack([np.block([[np.eye(3), np.zeros((3, 3))], [hat(p), np.eye(3)]]) for p in p_ocs])


@pytest.mark.parametrize("k", [2, 3])
def test_spatial_distributor(k):
    """K 17-18 at a turned box: W W⁺ = I (the arms apply F_o^d exactly),
    W (I − W⁺W) = 0 (the internal part makes no net wrench), and the system
    equals grasp.distribute_wrench at the turned grasp vectors."""
    names = ["arm_a", "arm_b", "arm_c"][:k]
    grasps = SPATIAL_GRASPS[:k]
    system = ForceDistributor(arm_names=names, grasp_points=grasps, task_space=SPATIAL)
    assert [(system.get_input_port(i).get_name(), system.get_input_port(i).size())
            for i in range(system.num_input_ports())] == [
        ("wrench_desired", 6), ("object.estimated_state", 12), ("internal_force", 6 * k)]
    assert [(system.get_output_port(i).get_name(), system.get_output_port(i).size())
            for i in range(system.num_output_ports())] == [(f"{n}.wrench_desired", 6) for n in names]
    rng = np.random.default_rng(20 + k)
    context = system.CreateDefaultContext()
    for _ in range(5):
        x_o, _, _ = random_spatial_motion(rng)
        R = drake_R(x_o[3:6])
        W = spatial_grasp_matrix([R @ p for p in grasps])
        W_pinv = W.T @ np.linalg.inv(W @ W.T)
        # Lever arms of 0.15 m: |W| ~ 1, so 1e-12 is rounding.
        np.testing.assert_allclose(W @ W_pinv, np.eye(6), atol=1e-12)
        np.testing.assert_allclose(W @ (np.eye(6 * k) - W_pinv @ W), 0.0, atol=1e-12)
        F_o, f_int = rng.normal(0, 10, 6), rng.normal(0, 10, 6 * k)
        system.GetInputPort("object.estimated_state").FixValue(context, x_o)
        system.GetInputPort("wrench_desired").FixValue(context, F_o)

        def distributed(f):
            system.GetInputPort("internal_force").FixValue(context, f)
            return np.concatenate([system.GetOutputPort(f"{n}.wrench_desired").Eval(context) for n in names])

        F, F_external = distributed(f_int), distributed(np.zeros(6 * k))
        np.testing.assert_allclose(W @ F, F_o, atol=1e-11)
        np.testing.assert_allclose(F_external, W_pinv @ F_o, atol=1e-11)
        np.testing.assert_allclose(F - F_external, (np.eye(6 * k) - W_pinv @ W) @ f_int, atol=1e-11)
        assert np.linalg.norm(F - F_external) > 0.1 * np.linalg.norm(f_int)
        np.testing.assert_allclose(F, distribute_wrench(W, F_o, f_int).ravel(), atol=1e-11)


def test_planar_distribution_is_the_generic_one():
    """The planar distributor is the same class; on planar inputs it equals
    distribute_wrench (the generic K 17-18) to 1e-12."""
    rng = np.random.default_rng(31)
    grasps = rng.uniform(-0.05, 0.05, (2, 2))
    distribution = ObjectFrameDistribution(grasps, PLANAR)
    for _ in range(SAMPLES):
        theta = rng.uniform(-math.pi, math.pi)
        F_o, f_int = rng.normal(size=3), rng.normal(size=6)
        W = PLANAR.grasp_matrix_at(theta, grasps)
        np.testing.assert_allclose(distribution(theta, F_o, f_int), distribute_wrench(W, F_o, f_int),
                                   rtol=1e-12, atol=1e-12)


# --- the spatial reference (the spatial reference scenario (docs/scenarios.md)) ---------------------------------------------

SPATIAL_START = (0.0, 0.0, 0.40)


def test_spatial_reference_by_hand_and_at_rest():
    ref = SpatialCircleReference(start_position=SPATIAL_START, radius=0.05, period=4.0, revolutions=3)
    x, twist, acc = ref(2.0)  # mid-revolution: phi = pi, phi'' = 0, psi = 0.2 sin(pi) = 0
    dphi = 2 * math.pi * 1.875 / 4.0
    np.testing.assert_allclose(x, [-0.1, 0.0, 0.40, 0.0, 0.0, 0.0], atol=1e-15)
    # v = R phi' (0, 0, -1); psi' = 0.2 cos(pi) phi' = -0.2 phi'.
    np.testing.assert_allclose(twist, [0.0, 0.0, -0.05 * dphi, 0.0, 0.0, -0.2 * dphi], atol=1e-15)
    # Centripetal pull towards the centre (+x); psi'' = 0.2 (cos phi phi'' - sin phi phi'^2) = 0.
    np.testing.assert_allclose(acc, [0.05 * dphi**2, 0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-14)
    for t in [0.0, 4.0, 8.0, 12.0, 20.0]:
        x, twist, acc = ref(t)
        np.testing.assert_allclose(x, [*SPATIAL_START, 0.0, 0.0, 0.0], atol=1e-15)
        np.testing.assert_allclose(np.concatenate([twist, acc]), 0.0, atol=1e-15)
    # A quarter into a revolution: tau = 1/4, s = tau^3 (10 - 15 tau + 6 tau^2)
    # = 0.103515625, phi = 2 pi s; psi = 0.2 sin phi about z.
    phi = 2 * math.pi * 0.103515625
    x, _, _ = ref(9.0)  # the third revolution, at 1 s into it
    np.testing.assert_allclose(x, [0.05 * (math.cos(phi) - 1), 0.0, 0.40 + 0.05 * math.sin(phi),
                                   0.0, 0.0, 0.2 * math.sin(phi)], atol=1e-15)


def test_spatial_reference_derivatives_by_differences():
    """v and ω of the reference by central differences of its position and
    rotation (ω from log(R(t + ε) R(t − ε)ᵀ) / 2ε, in the world), and its
    acceleration by differences of the twist."""
    ref = SpatialCircleReference(start_position=SPATIAL_START, radius=0.05, period=4.0, revolutions=3,
                                 start_rpy=(0.1, -0.2, 0.3))
    eps = 1e-6
    for t in [0.3, 1.1, 2.9, 5.2, 9.7]:
        x, twist, acc = ref(t)
        x_p, twist_p, _ = ref(t + eps)
        x_m, twist_m, _ = ref(t - eps)
        # Truncation eps² |x'''| ~ 1e-12, rounding 1e-16 / eps ~ 1e-10.
        np.testing.assert_allclose((x_p[:3] - x_m[:3]) / (2 * eps), twist[:3], atol=1e-9)
        omega = log_R(drake_R(x_p[3:]) @ drake_R(x_m[3:]).T) / (2 * eps)
        np.testing.assert_allclose(omega, twist[3:], atol=1e-9)
        np.testing.assert_allclose((twist_p - twist_m) / (2 * eps), acc, atol=1e-8)
        # The yaw turns about the world z axis only: R_d R_0ᵀ is a rotation about z.
        turn = drake_R(x[3:]) @ drake_R([0.1, -0.2, 0.3]).T
        np.testing.assert_allclose(turn[2], [0.0, 0.0, 1.0], atol=1e-15)
        assert abs(math.atan2(turn[1, 0], turn[0, 0])) <= 0.2 + 1e-15


def test_spatial_trajectory_system():
    ref = SpatialCircleReference(start_position=SPATIAL_START, radius=0.05, period=4.0, revolutions=3)
    system = DesiredObjectTrajectory(ref, task_space=SPATIAL)
    assert [(system.get_output_port(i).get_name(), system.get_output_port(i).size())
            for i in range(system.num_output_ports())] == [("desired_state", 12), ("desired_acceleration", 6)]
    context = system.CreateDefaultContext()
    context.SetTime(1.3)
    x, twist, acc = ref(1.3)
    np.testing.assert_array_equal(system.GetOutputPort("desired_state").Eval(context), np.concatenate([x, twist]))
    np.testing.assert_array_equal(system.GetOutputPort("desired_acceleration").Eval(context), acc)
    with pytest.raises(ValueError, match="task space needs"):
        DesiredObjectTrajectory(ref)  # a spatial reference on planar ports


# --- V of K 35, spatially ------------------------------------------------------------


def test_spatial_lyapunov_terms():
    """M_o(R) = blockdiag(m I, R I_b Rᵀ): ½ s_oᵀ M_o s_o is the box's kinetic
    energy of the twist s_o, computed in the body frame; M_i = J⁻ᵀ H J⁻¹ by
    sample; V sums them as K 35 says."""
    rng = np.random.default_rng(41)
    N = 8
    poses = np.column_stack([rng.normal(size=(N, 3)), rng.uniform(-3, 3, (N, 3))])
    rotations = np.array([drake_R(pose[3:]) for pose in poses])
    s_o = rng.normal(size=(N, 6))
    M_o = SPATIAL.object_mass_matrices(SIGMA_O, poses)
    assert M_o.shape == (N, 6, 6)
    I_b = np.diag(SIGMA_O[1:4])
    energy = [0.5 * SIGMA_O[0] * s[:3] @ s[:3] + 0.5 * (R.T @ s[3:]) @ I_b @ (R.T @ s[3:])
              for s, R in zip(s_o, rotations)]
    np.testing.assert_allclose(0.5 * quadratic(s_o, M_o), energy, rtol=1e-13)
    np.testing.assert_allclose(PLANAR.object_mass_matrices([0.05, 7.5e-6], np.zeros((N, 3))),
                               np.broadcast_to(np.diag([0.05, 0.05, 7.5e-6]), (N, 3, 3)))
    J = rng.normal(size=(N, 6, 6))
    A = rng.normal(size=(N, 6, 6))
    H_q = A @ np.transpose(A, (0, 2, 1)) + np.eye(6)
    M = task_space_inertias(H_q, J)
    for j in range(N):
        J_inv = np.linalg.inv(J[j])
        np.testing.assert_allclose(M[j], J_inv.T @ H_q[j] @ J_inv, rtol=1e-10, atol=1e-12)
    arm = {"s": rng.normal(size=(N, 6)), "M": M, "dsigma": rng.normal(size=(N, 48)), "Gamma": 2e-3,
           "eta": rng.normal(size=(N, 6)), "Psi": rng.uniform(0.5, 2, 6)}
    dsigma_o = rng.normal(size=(N, 7))
    V = kawasaki_lyapunov(s_o=s_o, M_o=M_o, dsigma_o=dsigma_o, Gamma_o=GAMMA_O, arms=[arm])
    by_hand = [0.5 * (s_o[j] @ M_o[j] @ s_o[j] + dsigma_o[j] @ (dsigma_o[j] / GAMMA_O)
                      + arm["s"][j] @ M[j] @ arm["s"][j] + arm["dsigma"][j] @ arm["dsigma"][j] / 2e-3
                      + arm["eta"][j] @ (arm["Psi"] * arm["eta"][j])) for j in range(N)]
    np.testing.assert_allclose(V, by_hand, rtol=1e-12)


# --- inverses that check their conditioning ------------------------------------


def test_checked_inverse():
    rng = np.random.default_rng(2)
    for n in (3, 6):
        A = rng.normal(size=(n, n))
        np.testing.assert_allclose(checked_inverse(A) @ A, np.eye(n), atol=1e-13 * np.linalg.cond(A))
    # Relative: the verdict does not change with the scale.
    nearly = np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 1e-13])
    for A in [nearly, 1e-9 * nearly, 1e9 * nearly, np.zeros((6, 6)), np.ones((6, 6))]:
        with pytest.raises(np.linalg.LinAlgError, match="singular to working precision"):
            checked_inverse(A)
    np.testing.assert_allclose(checked_inverse(1e-10 * np.eye(6)), 1e10 * np.eye(6))
    with pytest.raises(np.linalg.LinAlgError, match="not finite"):
        checked_inverse(np.diag([1.0, np.inf, 1.0]))
    with pytest.raises(ValueError, match="square"):
        checked_inverse(np.ones((6, 3)))


# --- the spatial loop closes on the spatial station ----------------------------------

# Gains for the UR5s (not the planar ones): the force terms of K 23 enter u_i
# through K_i Omega_i dF and, via r''_ir, through M_i (Omega_i dF'_filtered +
# Psi_i dF); with a stiff grasp the wrench follows u_i within a tick, so the
# loop gain on dF is about K Omega + M (Omega / tau_f + Psi), which must stay
# below 1. The UR5's task-space inertia at the start is up to 10.3 kg
# (translation) and 0.4 kg m^2 (rotation about x): Omega = 1e-4, Psi = 0.02
# give 0.05 + 10 (0.02 + 0.02) = 0.45 (translation), Omega = 3e-3, Psi = 0.5
# give 0.015 + 0.4 (0.6 + 0.5) = 0.45 (rotation). The planar force gains
# (Omega = 1e-3, Psi = 1: ~12 along the squeeze) diverge within 5 ticks.
UR5_GAINS = AdaptiveArmGains(K=np.array([500.0] * 3 + [5.0] * 3), rho=100.0,
                             Omega=np.array([1e-4] * 3 + [3e-3] * 3), Psi=np.array([0.02] * 3 + [0.5] * 3),
                             Gamma=1e-3, filter_time_constant=0.005)


def spatial_loop(arm_gains, duration):
    """The known variant (K §5, K 40) on the spatial station of the spatial reference scenario (docs/scenarios.md),
    wired as diagrams/controllers/kawasaki/wiring.py wires the planar one; returns the logs."""
    scenario = load_scenario(name="spatial_hold")
    builder = DiagramBuilder()
    station_diagram, model = MakeStation(scenario)
    station = builder.AddNamedSystem("station", station_diagram)
    box = scenario.object
    sigma_o = SPATIAL.object_parameters(box.mass, box.inertia_tensor())
    reference = SpatialCircleReference(start_position=tuple(box.initial_pose[:3]), radius=0.05, period=4.0,
                                       revolutions=3, start_rpy=tuple(box.initial_pose[3:]))
    trajectory = builder.AddSystem(DesiredObjectTrajectory(reference, task_space=SPATIAL))
    object_model = builder.AddSystem(ObjectReferenceModel(
        period=H, gains=ObjectGains(rho=arm_gains.rho, K=K_O, Gamma=GAMMA_O), initial_estimate=sigma_o,
        adapt=False, feedback=False, task_space=SPATIAL))
    names = scenario.arm_names()
    distributor = builder.AddSystem(ForceDistributor(arm_names=names, task_space=SPATIAL,
                                                     grasp_points=[a.grasp.position for a in scenario.arms]))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(6 * len(names))))
    x_o = station.GetOutputPort("object.state_estimated")
    desired = [trajectory.GetOutputPort("desired_state"), trajectory.GetOutputPort("desired_acceleration")]
    connect = builder.Connect
    connect(zero.get_output_port(), distributor.GetInputPort("internal_force"))
    connect(object_model.GetOutputPort("wrench_desired"), distributor.GetInputPort("wrench_desired"))
    consumers = [object_model]
    sinks = {}

    def log(name, port):
        sinks[name] = builder.AddSystem(VectorLogSink(port.size(), publish_period=H))
        connect(port, sinks[name].get_input_port())

    for arm in scenario.arms:
        regressor = model.arm_kinds[arm.name].regressor
        controller = builder.AddSystem(AdaptiveArmController(
            kinematics=model.arm_kinematics[arm.name], regressor=regressor, grasp_point=arm.grasp.position,
            gains=arm_gains, period=H, initial_estimate=regressor.true_parameters(), adapt=False,
            task_space=SPATIAL))
        consumers.append(controller)
        connect(station.GetOutputPort(f"{arm.name}.state_estimated"), controller.GetInputPort("estimated_state"))
        connect(station.GetOutputPort(f"{arm.name}.wrench_measured"), controller.GetInputPort("wrench_measured"))
        connect(distributor.GetOutputPort(f"{arm.name}.wrench_desired"), controller.GetInputPort("wrench_desired"))
        connect(controller.GetOutputPort("actuation"), station.GetInputPort(f"{arm.name}.actuation"))
        log(f"{arm.name}.F", station.GetOutputPort(f"{arm.name}.wrench_measured"))
        log(f"{arm.name}.F_d", distributor.GetOutputPort(f"{arm.name}.wrench_desired"))
    connect(x_o, distributor.GetInputPort("object.estimated_state"))
    for system in consumers:
        connect(x_o, system.GetInputPort("object.estimated_state"))
        connect(desired[0], system.GetInputPort("desired_state"))
        connect(desired[1], system.GetInputPort("desired_acceleration"))
    log("x_o", x_o)
    log("x_d", desired[0])
    simulator = Simulator(builder.Build())
    try:
        simulator.AdvanceTo(duration)
    except RuntimeError:  # a diverging loop may stop the plant's solver
        pass
    context = simulator.get_context()
    logs = {name: sink.FindLog(context).data().T for name, sink in sinks.items()}
    logs["names"] = names
    return logs


def test_the_spatial_loop_closes_on_the_spatial_station():
    """K 13-29 with the true parameters on the UR5 station: the box follows
    the spatial reference scenario's circle and yaw to micrometres and microradians, and each arm
    applies its F_i^d; with the planar force gains the internal force runs
    away within a few ticks (the loop-gain bound above UR5_GAINS: measured
    210 N by the fifth)."""
    logs = spatial_loop(UR5_GAINS, 0.5)
    x_o, x_d = logs["x_o"], logs["x_d"]
    assert len(x_o) == 501
    position = np.linalg.norm(x_o[:, :3] - x_d[:, :3], axis=1)
    angle = [np.linalg.norm(log_R(drake_R(d[3:6]) @ drake_R(o[3:6]).T)) for o, d in zip(x_o, x_d)]
    # Measured: 1.4 um and 0.011 mrad at most while the box moves 5.0 mm and
    # turns 0.020 rad in 0.5 s; ten times that as the bound.
    assert position.max() < 1.5e-5 and max(angle) < 1.1e-4
    assert np.linalg.norm(x_d[-1, :3] - x_d[0, :3]) > 4.5e-3 and abs(x_d[-1, 5]) > 0.018
    # After the first 50 ms (the wrist readings start at zero, K 23 kicks):
    # measured 0.009 N at most.
    for arm in logs["names"]:
        assert np.abs(logs[f"{arm}.F"][50:] - logs[f"{arm}.F_d"][50:]).max() < 0.1
    planar = spatial_loop(dc.replace(UR5_GAINS, Omega=np.array([1e-3] * 3 + [0.1] * 3),
                                     Psi=np.array([1.0] * 3 + [10.0] * 3)), 0.05)
    assert max(np.abs(planar[f"{arm}.F"]).max() for arm in planar["names"]) > 100.0
