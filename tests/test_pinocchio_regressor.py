"""The Slotine–Li regressor from Pinocchio (systems/arms/pinocchio_regressor.py) of a UR5,
against Drake's plant of the same model (docs/kawasaki.md, K 25, K P2): the Christoffel form,
the identifiable base parameters, the friction and rotor columns, a tilted base. Every arm
kind's regressor against Drake's inverse dynamics is in tests/test_arm_kinds.py."""

import numpy as np
import pinocchio
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import MultibodyForces

from coopmanip.systems.arms.arm_model import ArmModel
from coopmanip.systems.arms.pinocchio_regressor import PinocchioArmRegressor

UR5 = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"

# Torques of the UR5 reach ~100 N m; 1e-9 of that is far above round-off
# (~1e-13 measured) and far below any modelling error (a missing 0.05 kg
# body of 50 g is ~0.05 N m).
RTOL = 1e-9


@pytest.fixture(scope="module")
def arm():
    return ArmModel(UR5, tool_frame="tool0")


@pytest.fixture(scope="module")
def regressor(arm):
    return PinocchioArmRegressor(arm.pinocchio)


@pytest.fixture(scope="module")
def drake_plant(arm):
    def make(X_WB=None, rotor_inertia=None):
        return _plant(arm, X_WB, rotor_inertia)
    return make


def _plant(arm, X_WB, rotor_inertia):
    plant = arm.make_plant(name="ur5", X_WB=X_WB)
    context = plant.CreateDefaultContext()
    if rotor_inertia is not None:
        for J, index in zip(rotor_inertia, plant.GetJointActuatorIndices()):
            actuator = plant.get_joint_actuator(index)
            actuator.SetGearRatio(context, 1.0)
            actuator.SetRotorInertia(context, J)
    return plant, context


def drake_slotine_li(plant, context, q, v, v_r, a_r):
    """H a_r + C(q, v) v_r − τ_g by the polarization identity on Drake's inverse dynamics."""
    forces = MultibodyForces(plant)
    plant.SetPositions(context, q)

    def ID(velocity, acceleration):
        plant.SetVelocities(context, velocity)
        return plant.CalcInverseDynamics(context, acceleration, forces) - plant.CalcGravityGeneralizedForces(
            context)

    zero = np.zeros(6)
    return ID(zero, a_r) + (ID(v + v_r, zero) - ID(v - v_r, zero)) / 4


def states(seed, count):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, 6), *rng.normal(size=(3, 6))) for _ in range(count)]


def assert_torques_close(actual, expected):
    np.testing.assert_allclose(actual, expected, rtol=0, atol=RTOL * max(1.0, np.abs(expected).max()))


def test_regressor_times_true_parameters_is_drake_dynamics(regressor, drake_plant):
    plant, context = drake_plant()
    for q, v, v_r, a_r in states(1, 20):
        Y = regressor.joint_regressor(q, v, v_r, a_r)
        assert Y.shape == (6, regressor.num_parameters)
        assert_torques_close(Y @ regressor.true_parameters(), drake_slotine_li(plant, context, q, v, v_r, a_r))


def test_slotine_li_form_with_the_christoffel_coriolis_matrix(regressor, drake_plant):
    """Y σ = H a_r + C(q, v) v_r − τ_g with Drake's H and τ_g and a C that is
    Christoffel-consistent: C(q, v) v is Drake's bias term and Ḣ − 2C is skew
    (K P2), Ḣ by a central difference of Drake's mass matrix along v."""
    plant, context = drake_plant()
    model, data = regressor.model, regressor.model.createData()
    h = 1e-6
    for q, v, v_r, a_r in states(2, 10):
        C = pinocchio.computeCoriolisMatrix(model, data, q, v)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        np.testing.assert_allclose(C @ v, plant.CalcBiasTerm(context), atol=1e-10)
        H = plant.CalcMassMatrix(context)
        expected = H @ a_r + C @ v_r - plant.CalcGravityGeneralizedForces(context)
        assert_torques_close(regressor.joint_regressor(q, v, v_r, a_r) @ regressor.true_parameters(), expected)
        plant.SetPositions(context, q + h * v)
        H_plus = plant.CalcMassMatrix(context)
        plant.SetPositions(context, q - h * v)
        N = (H_plus - plant.CalcMassMatrix(context)) / (2 * h) - 2 * C
        np.testing.assert_allclose(N + N.T, 0, atol=1e-7)  # central difference: O(h²) on entries ~1


def test_pinocchio_and_drake_mass_matrix_and_gravity_agree(regressor, drake_plant):
    plant, context = drake_plant()
    model, data = regressor.model, regressor.model.createData()
    for q, *_ in states(3, 10):
        pinocchio.crba(model, data, q)
        H_pin = np.triu(data.M) + np.triu(data.M, 1).T  # crba fills the upper triangle
        plant.SetPositions(context, q)
        H = plant.CalcMassMatrix(context)
        np.testing.assert_allclose(H_pin, H, rtol=0, atol=1e-13 * np.abs(H).max())
        np.testing.assert_allclose(
            pinocchio.computeGeneralizedGravity(model, data, q), -plant.CalcGravityGeneralizedForces(context),
            rtol=0, atol=1e-12)


def test_base_parameters_are_identifiable_and_complete(regressor):
    """At states the derivation never saw: the base columns have full rank, and
    β(π) reproduces the standard regressor's torques for any π (the regrouping
    is an identity of the columns, not a fit of the true parameters)."""
    assert regressor.num_inertial_parameters == 36  # measured for the UR5 (its massless sensor adds none)
    assert regressor.num_standard_parameters == 60
    rng = np.random.default_rng(4)
    rows_base, rows_full = [], []
    for q, v, v_r, a_r in states(5, 30):
        Y_full = regressor.standard_regressor(q, v, v_r, a_r)
        Y = regressor.joint_regressor(q, v, v_r, a_r)[:, :36]
        pi = rng.normal(size=60)
        assert_torques_close(Y @ regressor.base_parameters(pi), Y_full @ pi)
        rows_base.append(Y)
        rows_full.append(Y_full)
    base, full = np.vstack(rows_base), np.vstack(rows_full)
    unit = base / np.linalg.norm(base, axis=0)
    assert np.linalg.svd(unit, compute_uv=False)[-1] > 1e-3
    assert np.linalg.matrix_rank(full, tol=1e-9 * np.abs(full).max()) == 36


def test_friction_columns(regressor):
    q, v, v_r, a_r = states(6, 1)[0]
    v[2] = 0.0
    Y = regressor.joint_regressor(q, v, v_r, a_r)
    b = regressor.num_inertial_parameters
    np.testing.assert_array_equal(Y[:, b : b + 6], np.diag(v_r))
    np.testing.assert_array_equal(Y[:, b + 6 :], np.diag(np.sign(v)))
    assert Y[2, b + 8] == 0.0  # sign(0) = 0
    names = regressor.parameter_names()
    assert len(names) == regressor.num_parameters
    assert names[b] == "viscous_shoulder_pan_joint" and names[-1] == "coulomb_wrist_3_joint"
    # The URDF's damping is zero: so are the true viscous coefficients.
    np.testing.assert_array_equal(regressor.true_parameters()[b:], np.zeros(12))


def test_rotor_inertia_columns_match_drake_reflected_inertia(arm, drake_plant):
    """A model with reflected rotor inertias (Pinocchio's armature, as the
    arm kind sets it from Drake's actuators) gets one rotor column per joint."""
    armature = np.array([0.3, 0.25, 0.2, 0.05, 0.04, 0.03])
    model = pinocchio.Model(arm.pinocchio)
    model.armature = armature
    regressor = PinocchioArmRegressor(model)
    assert regressor.num_standard_parameters == 66
    # Joint 1's rotor is Izz of the shoulder link to the torques; the others add.
    assert regressor.num_inertial_parameters > 36
    plant, context = drake_plant(rotor_inertia=armature)
    for q, v, v_r, a_r in states(7, 10):
        assert_torques_close(regressor.joint_regressor(q, v, v_r, a_r) @ regressor.true_parameters(),
                             drake_slotine_li(plant, context, q, v, v_r, a_r))


def test_tilted_base_changes_gravity(arm, drake_plant):
    """A base turned about x sees gravity off its z axis; about z (the spatial
    set-up's bases) it does not."""
    for rpy in ((0.3, 0.0, 0.0), (0.0, 0.0, np.pi / 2)):
        X_WB = RigidTransform(RollPitchYaw(*rpy), [0.1, -0.55, 0.0])
        regressor = PinocchioArmRegressor(arm.pinocchio, R_WB=X_WB.rotation().matrix())
        plant, context = drake_plant(X_WB=X_WB)
        for q, v, v_r, a_r in states(8, 5):
            assert_torques_close(regressor.joint_regressor(q, v, v_r, a_r) @ regressor.true_parameters(),
                                 drake_slotine_li(plant, context, q, v, v_r, a_r))
