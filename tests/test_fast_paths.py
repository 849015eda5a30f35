"""The hand-unrolled code of the control tick against plain numpy twins.

Each fast path the controllers run (K 13, K 17-18, K 23, K 25-29) is an
implementation the planar task space or the planar arm gives to the one
generic code path (systems/kawasaki/terms.py), kept only because it
measurably pays (benchmarks/README.md); its twin here is the textbook form,
in matrices, and the two agree to rounding at random inputs.
"""

import math

import numpy as np
import pytest

from coopmanip.diagrams.config.scenario import Scenario
from coopmanip.diagrams.station.arms import MakeArmPlant
from coopmanip.systems.arms.arm_regressor import ArmRegressor
from coopmanip.systems.arms.planar_arm import PlanarArm, link_lengths_from_plant
from coopmanip.systems.common.errors import KinematicsError
from coopmanip.systems.common.grasp import distribute_wrench, rotate_planar
from coopmanip.systems.common.linear_algebra import inverse_3x3
from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.common.task_space_base import TaskSpace
from coopmanip.systems.kawasaki import law_kernel
from coopmanip.systems.kawasaki.force_distributor import ObjectFrameDistribution
from coopmanip.systems.kawasaki.terms import (
    ArmReference,
    adaptive_law_terms,
    arm_jacobians,
    arm_law,
    arm_reference_terms,
    force_mode,
    force_terms,
)

SAMPLES = 50


def assert_twin(fast, twin):
    """Equal to 1e-12 relative to the result's largest entry: the two round
    differently (measured: below 2e-15 at these inputs)."""
    twin = np.asarray(twin)
    np.testing.assert_allclose(fast, twin, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(twin).max()))


def arm_reference_twin(r_o, rd_o, r_d, rd_d, rdd_d, p_O, rho, force_term=None, force_term_rate=None):
    """K 23 and its time derivative with the matrices W_i^T (K 4, K 20)."""
    c, s = np.cos(r_o[2]), np.sin(r_o[2])
    R = np.array([[c, -s], [s, c]])
    p = R @ np.asarray(p_O)
    p_dot = rd_o[2] * np.array([[0.0, -1.0], [1.0, 0.0]]) @ p
    W_T = np.array([[1.0, 0.0, -p[1]], [0.0, 1.0, p[0]], [0.0, 0.0, 1.0]])
    W_T_dot = np.zeros((3, 3))
    W_T_dot[0, 2], W_T_dot[1, 2] = -p_dot[1], p_dot[0]
    e = r_d - r_o
    e[2] = np.angle(np.exp(1j * e[2]))  # e_o with the angle wrapped (K 13)
    v = rd_d + rho * e
    a = rdd_d + rho * (rd_d - rd_o)
    rd_r, rdd_r = W_T @ v, W_T @ a + W_T_dot @ v
    if force_term is not None:
        rd_r, rdd_r = rd_r + force_term, rdd_r + force_term_rate
    return rd_r, rdd_r


def adaptive_law_twin(kinematics, regressor, q, v, reference, F_d, sigma, K, Gamma):
    """K 25-29 with linear solves and Y_i = J^-T Y_q formed explicitly."""
    J, J_dot = kinematics.jacobian(q), kinematics.jacobian_dot(q, v)
    s = J @ v - reference.rd_r
    qd_r = np.linalg.solve(J, reference.rd_r)
    qdd_r = np.linalg.solve(J, reference.rdd_r - J_dot @ qd_r)
    Y_i = np.linalg.solve(J.T, regressor.numpy_joint_regressor(q, v, qd_r, qdd_r))
    return s, J.T @ (Y_i @ sigma + F_d - K * s), -Gamma * Y_i.T @ s


@pytest.mark.parametrize("forced", [False, True])
def test_arm_reference(forced):
    rng = np.random.default_rng(int(forced))
    for _ in range(SAMPLES):
        r_o, rd_o, r_d, rd_d, rdd_d = rng.normal(size=(5, 3))
        r_o[2] = rng.uniform(-math.pi, math.pi)
        p_O = tuple(rng.uniform(-0.05, 0.05, 2))
        extra = {"force_term": rng.normal(size=3), "force_term_rate": rng.normal(size=3)} if forced else {}
        fast = arm_reference_terms(PLANAR, PLANAR.split_object_state(np.r_[r_o, rd_o]),
                                   PLANAR.split_object_state(np.r_[r_d, rd_d]), rdd_d, p_O, rho=100.0, **extra)
        rd_r, rdd_r = arm_reference_twin(r_o, rd_o, r_d, rd_d, rdd_d, p_O, 100.0, **extra)
        assert_twin(fast.rd_r, rd_r)
        assert_twin(fast.rdd_r, rdd_r)


def test_inverse_3x3():
    rng = np.random.default_rng(4)
    for _ in range(SAMPLES):
        # Condition numbers up to 1e2 (those of the arms' Jacobians): two
        # algorithms differ by about cond * eps relative to |A^-1|.
        U, _, Vt = np.linalg.svd(rng.normal(size=(3, 3)))
        A = rng.uniform(0.1, 10.0) * U @ np.diag(np.geomspace(1.0, rng.uniform(1e-2, 1.0), 3)) @ Vt
        assert_twin(inverse_3x3(A), np.linalg.inv(A))


@pytest.fixture(scope="module", params=[0, 1], ids=["arm_a", "arm_b"])
def arm(request):
    config = Scenario().arms[request.param]
    plant = MakeArmPlant(config, PLANAR)
    kinematics = PlanarArm(*link_lengths_from_plant(plant, plant.GetModelInstanceByName(config.name)))
    regressor = ArmRegressor(plant)
    start = [config.grasp.position[0], 0.12, config.grasp.angle]  # the experiment's start pose
    q0 = kinematics.closed_form_inverse(start, elbow=config.elbow)
    return kinematics, regressor, q0


ARM_GAIN = np.array([500.0, 500.0, 5.0])


def law_inputs(seed, regressor, q0):
    """SAMPLES of (q, v, reference, F_d, sigma) near the start pose q0."""
    rng = np.random.default_rng(seed)
    for _ in range(SAMPLES):
        q, v = q0 + rng.uniform(-0.2, 0.2, 3), rng.normal(size=3)
        reference = ArmReference(rng.normal(size=3), rng.normal(0, 10, 3))
        yield q, v, reference, rng.normal(size=3), rng.normal(0, 0.05, regressor.num_parameters)


def test_adaptive_law(arm):
    kinematics, regressor, q0 = arm
    K = ARM_GAIN
    for q, v, reference, F_d, sigma in law_inputs(6, regressor, q0):
        law = adaptive_law_terms(kinematics, regressor, q, v, reference, F_d, sigma, K=K, Gamma=1e-3)
        s, tau, rate = adaptive_law_twin(kinematics, regressor, q, v, reference, F_d, sigma, K, 1e-3)
        assert_twin(law.s, s)
        assert_twin(law.tau, tau)
        assert_twin(law.adaptation_rate, rate)


def test_planar_arm_reference_is_the_task_space_composition():
    """The planar one-pass ``arm_reference_motion`` against the base class's
    composition of the planar methods (object reference motion, grasp vector,
    W_iᵀ and its rate), with the angle error wrapped across ±π."""
    rng = np.random.default_rng(10)
    for _ in range(SAMPLES):
        r_o, rd_o, r_d, rd_d, a_d = rng.normal(size=(5, 3))
        r_o[2], r_d[2] = rng.uniform(-math.pi, math.pi, 2)
        measured, desired = PLANAR.split_object_state(np.r_[r_o, rd_o]), PLANAR.split_object_state(np.r_[r_d, rd_d])
        p_O = tuple(rng.uniform(-0.05, 0.05, 2))
        fast = PLANAR.arm_reference_motion(measured, desired, a_d, p_O, 100.0)
        composed = TaskSpace.arm_reference_motion(PLANAR, measured, desired, a_d, p_O, 100.0)
        for a, b in zip(fast, composed):
            assert_twin(a, b)


def test_compiled_regressor(arm):
    """systems/arms/regressor_kernel.py against the polynomial matrix in numpy,
    at brisk random states, a joint at rest (sign 0: no Coulomb column) and
    list inputs (copied into the one compiled layout)."""
    _, regressor, q0 = arm
    rng = np.random.default_rng(7)
    for i in range(SAMPLES):
        q, v, v_r, a_r = q0 + rng.uniform(-math.pi, math.pi, 3), *rng.normal(0.0, [[3.0], [3.0], [20.0]], (3, 3))
        v[i % 3] = 0.0
        args = (q, v, v_r, a_r) if i % 2 else tuple(x.tolist() for x in (q, v, v_r, a_r))
        compiled = regressor.joint_regressor(*args)
        assert compiled[i % 3, regressor.num_inertial_parameters + 3 + i % 3] == 0.0
        assert_twin(compiled, regressor.numpy_joint_regressor(q, v, v_r, a_r))


@pytest.mark.parametrize("clipped", [False, True], ids=["free", "clipped"])
def test_compiled_adaptive_law(arm, clipped):
    """systems/kawasaki/law_kernel.py against the numpy form of K 25-29
    (``compiled=False``), with the torque clipped on every sample or never."""
    kinematics, regressor, q0 = arm
    for q, v, reference, F_d, sigma in law_inputs(8, regressor, q0):
        common = {"K": ARM_GAIN, "Gamma": 1e-3, "torque_limit": np.full(3, 1e-3 if clipped else np.inf)}
        fast = adaptive_law_terms(kinematics, regressor, q, v, reference, F_d, sigma, **common)
        plain = adaptive_law_terms(kinematics, regressor, q, v, reference, F_d, sigma, compiled=False, **common)
        assert (fast.undelivered is not None) == clipped == (plain.undelivered is not None)
        for field in ("s", "tau", "adaptation_rate") + (("undelivered",) if clipped else ()):
            assert_twin(getattr(fast, field), getattr(plain, field))


def test_compiled_planar_arm_reference_is_the_python_one_bit_for_bit():
    """systems/common/planar_reference_kernel.py against the planar
    ``arm_reference_motion`` on Python floats: the same operations in the
    same order, so equal bit for bit, the angle error wrapped or not (on ±pi
    exactly, beyond it by turns, and just inside)."""
    rng = np.random.default_rng(12)
    kernel = PLANAR.arm_reference_kernel
    for i in range(4 * SAMPLES):
        r_o, rd_o, r_d, rd_d, a_d = rng.normal(size=(5, 3))
        r_o[2] = rng.uniform(-10.0, 10.0)
        r_d[2] = r_o[2] + [rng.uniform(-10.0, 10.0), math.pi, -math.pi, 3 * math.pi, -math.pi + 1e-15][i % 5]
        measured, desired = PLANAR.split_object_state(np.r_[r_o, rd_o]), PLANAR.split_object_state(np.r_[r_d, rd_d])
        p_O = tuple(rng.uniform(-0.05, 0.05, 2))
        python = PLANAR.arm_reference_motion(measured, desired, a_d, p_O, 100.0)
        compiled = kernel(r_o, rd_o, r_d, rd_d, a_d, 100.0, np.array(p_O))
        for a, b in zip(compiled, python):
            np.testing.assert_array_equal(a, b)


FORCE_MODES = {"none": law_kernel.NO_FORCE_TERMS, "force": law_kernel.FORCE_TERMS,
               "held": law_kernel.HELD_FORCE_TERMS, "given": law_kernel.GIVEN_FORCE_TERMS}


def test_the_force_mode_of_each_case():
    """terms.force_mode: the return ramp's blend, every term, the correction
    held (hold_integral on a faulty reading), none (sensorless or no force loop)."""
    cases = {(True, True, True, False): "given", (True, False, True, True): "force",
             (False, False, True, True): "held", (False, False, True, False): "none",
             (False, False, False, True): "none"}
    for (with_force_terms, blending, use_force, hold), mode in cases.items():
        assert force_mode(with_force_terms=with_force_terms, blending=blending, use_force=use_force,
                          hold=hold) == FORCE_MODES[mode]


@pytest.mark.parametrize("mode", list(FORCE_MODES))
def test_one_call_law_is_the_two_function_path_bit_for_bit(arm, mode):
    """terms.arm_law's compiled call (K 23 and K 25-29 in law_kernel.py
    ``square_step``) against ``arm_reference_terms`` then the compiled
    ``adaptive_law_terms``, in each way the force loop enters K 23: equal bit
    for bit (the same operations in the same order)."""
    kinematics, regressor, q0 = arm
    rng = np.random.default_rng(20 + list(FORCE_MODES).index(mode))
    Omega, Psi = np.array([0.001, 0.001, 0.1]), np.array([1.0, 1.0, 10.0])
    for q, v, _, F_d, sigma in law_inputs(9, regressor, q0):
        r_o, rd_o, r_d, rd_d, a_d, dF, dF_rate, eta, term, rate = rng.normal(size=(10, 3))
        measured, desired = PLANAR.split_object_state(np.r_[r_o, rd_o]), PLANAR.split_object_state(np.r_[r_d, rd_d])
        p_O = tuple(rng.uniform(-0.05, 0.05, 2))
        force = {"force_mode": FORCE_MODES[mode], "Omega": Omega, "Psi": Psi, "dF": dF, "dF_rate": dF_rate,
                 "eta": eta, "given_term": term if mode == "given" else None,
                 "given_rate": rate if mode == "given" else None}
        jacobians = arm_jacobians(kinematics, q, v)
        fast = arm_law(PLANAR, kinematics, regressor, q, v, jacobians, measured, desired, a_d, p_O, rho=100.0,
                       **force, F_d=F_d, sigma=sigma, K=ARM_GAIN, Gamma=1e-3)
        force_term, force_term_rate = force_terms(**force)
        assert (force_term is None) == (mode == "none")
        reference = arm_reference_terms(PLANAR, measured, desired, a_d, p_O, rho=100.0, force_term=force_term,
                                        force_term_rate=force_term_rate)
        two = adaptive_law_terms(kinematics, regressor, q, v, reference, F_d, sigma, K=ARM_GAIN, Gamma=1e-3,
                                 jacobians=jacobians)
        for field in ("s", "tau", "adaptation_rate"):
            np.testing.assert_array_equal(getattr(fast, field), getattr(two, field), err_msg=field)
        # With a torque limit the two-function path runs (the clipping's back-calculation).
        limited = arm_law(PLANAR, kinematics, regressor, q, v, jacobians, measured, desired, a_d, p_O, rho=100.0,
                          **force, F_d=F_d, sigma=sigma, K=ARM_GAIN, Gamma=1e-3, torque_limit=np.full(3, np.inf))
        np.testing.assert_array_equal(limited.tau, two.tau)


@pytest.mark.parametrize("k", [2, 3])
def test_object_frame_distribution(k):
    """K 17-18 turned into the object frame, against W and W^+ built at theta."""
    rng = np.random.default_rng(k)
    grasps = rng.uniform(-0.05, 0.05, (k, 2))
    distribution = ObjectFrameDistribution(grasps)
    for _ in range(SAMPLES):
        theta = rng.uniform(-math.pi, math.pi)
        F_o, f_int = rng.normal(size=3), rng.normal(size=3 * k)
        W = np.hstack([PLANAR.grasp_block(rotate_planar(theta, g)) for g in grasps])
        assert_twin(distribution(theta, F_o, f_int), distribute_wrench(W, F_o, f_int))
        assert_twin(distribution(theta, F_o), distribute_wrench(W, F_o))


@pytest.mark.parametrize("k", [2, 3])
def test_batched_net_and_internal_wrench(k):
    """W F and (I - W^+ W) F of a whole log at once (the reports') against W
    built at every sample."""
    rng = np.random.default_rng(10 + k)
    grasps = rng.uniform(-0.05, 0.05, (k, 2))
    distribution = ObjectFrameDistribution(grasps)
    poses = rng.normal(size=(SAMPLES, 3))
    F = rng.normal(size=(SAMPLES, k, 3))
    net, internal = distribution.net_and_internal(PLANAR.wrench_rotations(poses), F)
    for j in range(SAMPLES):
        W = np.hstack([PLANAR.grasp_block(rotate_planar(poses[j, 2], g)) for g in grasps])
        f = F[j].ravel()
        assert_twin(net[j], W @ f)
        assert_twin(internal[j], f - np.linalg.pinv(W) @ (W @ f))


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_closed_form_inverse_many(elbow):
    """The planar closed form on a stack of poses (the stability grid) is the
    one-pose form's pose by pose: the same refusals (out of reach, near the
    stretched or folded singularity) and the same angles to rounding."""
    config = Scenario().arms[0]
    plant = MakeArmPlant(config, PLANAR)
    kinematics = PlanarArm(*link_lengths_from_plant(plant, plant.GetModelInstanceByName(config.name)))
    rng = np.random.default_rng(4)
    reach = sum(kinematics.lengths)
    poses = np.column_stack([kinematics.base[0] + rng.uniform(-1.2, 1.2, 400) * reach,
                             kinematics.base[1] + rng.uniform(-1.2, 1.2, 400) * reach,
                             rng.uniform(-4.0, 4.0, 400)])
    Q, ok = kinematics.closed_form_inverse_many(poses, elbow=elbow)
    refused = 0
    for pose, q, solved in zip(poses, Q, ok):
        try:
            expected = kinematics.closed_form_inverse(pose, elbow=elbow)
        except KinematicsError:
            refused += 1
            assert not solved and np.isnan(q).all()
            continue
        assert solved
        assert_twin(q, expected)
    assert 0 < refused < len(poses)


def test_planar_frame_poses():
    """A frame fixed in the object, at many object poses in one pass (the
    stability grid's grasp frames), is the pose-by-pose composition
    world_pose(r) X_OF of the generic task space, to rounding."""
    rng = np.random.default_rng(5)
    poses = rng.normal(size=(300, 3)) * [0.3, 0.3, 2.5]
    for config in Scenario().arms:
        X_OF = PLANAR.to_drake_pose([config.grasp.position[0], config.grasp.position[1], config.grasp.angle])
        fast = PLANAR.frame_poses(poses, X_OF)
        twin = np.array(TaskSpace.frame_poses(PLANAR, poses, X_OF))
        assert_twin(fast, twin)
