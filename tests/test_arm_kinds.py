"""Every arm kind (systems/arms/arm_kind.py) against Drake's plant of the same model file:
the planar arms (closed forms, symbolic regressor) and the UR3, UR5 and UR10 (Pinocchio), each
on a base of its own (one tilted, so gravity is off the base's z axis).

- Drake's mass matrix and gravity against Pinocchio's model of the arm (reflected rotor
  inertias included) at random states;
- the grasp frame's pose, task Jacobian J and its rate J̇ against Drake's (J̇ q̇ against the bias
  acceleration) and J̇ against a central difference of J;
- the regressor times the true parameters against Drake's inverse dynamics (Slotine–Li form
  by polarization, plus the joint damping Drake applies as a force element);
- the inverse kinematics' solution: its pose error, conditioning and limits;
- the planar arms: the closed forms against the arm's Pinocchio kinematics in the planar task
  space, and Pinocchio's regressor put in the symbolic basis against ArmRegressor to rounding.
"""

import numpy as np
import pinocchio
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from coopmanip.systems.arms.arm_kind import _POSE_VECTOR, MIN_SINGULAR_VALUE, ArmKind, symbolic_basis
from coopmanip.systems.arms.arm_model import SENSOR_BODY, ArmModel
from coopmanip.systems.arms.arm_regressor import ArmRegressor
from coopmanip.systems.arms.pinocchio_kinematics import PinocchioArmKinematics
from coopmanip.systems.arms.pinocchio_regressor import PinocchioArmRegressor
from coopmanip.systems.arms.planar_arm import PlanarArm
from coopmanip.systems.common.errors import KinematicsError
from coopmanip.systems.common.object_model import STANDARD_GRAVITY
from coopmanip.systems.common.task_space import PLANAR, SPATIAL

UR = "package://example-robot-data/robots/ur_description/urdf/{}_robot.urdf"
ELBOW_UP = (0.0, -1.0, 1.5, -0.5, np.pi / 2, 0.0)
# (model, task space, base, ik_guess, a configuration near which the arm is well conditioned).
KINDS = {
    "arm_a": ("package://coop/arms/arm_a.sdf", PLANAR, [-0.12, 0.0], (), (2.1486, -1.7736, -0.375)),
    "arm_b": ("package://coop/arms/arm_b.sdf", PLANAR, [0.12, 0.0], (), (0.6685, 1.9216, 0.5514)),
    "ur3": (UR.format("ur3"), SPATIAL, [0.1, -0.35, 0.05, 0.0, 0.0, np.pi / 2], ELBOW_UP, ELBOW_UP),
    # Tilted 0.3 rad about x: gravity has a component along the base's y axis.
    "ur5": (UR.format("ur5"), SPATIAL, [0.0, -0.55, 0.0, 0.3, 0.0, np.pi / 2], ELBOW_UP, ELBOW_UP),
    "ur10": (UR.format("ur10"), SPATIAL, [0.0, 0.8, -0.1, 0.0, 0.0, -np.pi / 2], ELBOW_UP, ELBOW_UP),
}
# Relative to the largest entry: round-off of two O(n) recursions on entries
# up to ~10 (measured below 1e-14); a modelling error (a missing 15 g body,
# a misplaced joint) is above 1e-4.
RTOL = 1e-12


@pytest.fixture(scope="module", params=list(KINDS))
def kind(request):
    url, space, base, guess, _ = KINDS[request.param]
    return ArmKind(ArmModel(url, tool_frame="tool0"), name=request.param, task_space=space, base=base,
                   ik_guess=guess)


def states(kind, seed, count, spread=1.0):
    """(q, v, v_r, a_r) near the kind's well-conditioned configuration."""
    rng = np.random.default_rng(seed)
    q0 = np.asarray(KINDS[kind.name][4])
    n = kind.num_joints
    return [(q0 + spread * rng.uniform(-0.3, 0.3, n), *rng.normal(size=(3, n))) for _ in range(count)]


def close(actual, expected, rtol=RTOL):
    np.testing.assert_allclose(actual, expected, rtol=0, atol=rtol * max(1.0, np.abs(expected).max()))


def sensor_frame(plant):
    return plant.GetBodyByName(SENSOR_BODY).body_frame()


def test_the_kind_chooses_its_implementation(kind):
    planar = kind.task_space is PLANAR
    assert isinstance(kind.kinematics, PlanarArm if planar else PinocchioArmKinematics)
    assert isinstance(kind.regressor, ArmRegressor if planar else PinocchioArmRegressor)
    assert kind.kinematics.num_joints == kind.num_joints == kind.regressor.num_velocities
    assert kind.plant is kind.plant and kind.make_plant() is not kind.plant
    assert kind.plant.GetFrameByName(kind.model.base_link).CalcPoseInWorld(
        kind.plant.CreateDefaultContext()).IsNearlyEqualTo(kind.X_WB, 1e-15)


def test_drake_and_pinocchio_agree_on_mass_matrix_and_gravity(kind):
    plant = kind.plant
    context = plant.CreateDefaultContext()
    model = pinocchio.Model(kind.model.pinocchio)
    model.gravity.linear = kind.X_WB.rotation().matrix().T @ np.array([0.0, 0.0, -STANDARD_GRAVITY])
    data = model.createData()
    for q, *_ in states(kind, 1, 10, spread=10.0):
        plant.SetPositions(context, q)
        H = plant.CalcMassMatrix(context)
        pinocchio.crba(model, data, q)  # with the reflected rotor inertias (armature) on the diagonal
        close(np.triu(data.M) + np.triu(data.M, 1).T, H)
        close(pinocchio.computeGeneralizedGravity(model, data, q), -plant.CalcGravityGeneralizedForces(context))


def test_pose_jacobian_and_its_rate_against_drake(kind):
    plant, kin, space = kind.plant, kind.kinematics, kind.task_space
    context = plant.CreateDefaultContext()
    G, W = sensor_frame(plant), plant.world_frame()
    h = 1e-6
    for q, v, *_ in states(kind, 2, 10, spread=10.0):
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        assert kin.pose(q).IsNearlyEqualTo(G.CalcPoseInWorld(context), 1e-14)
        J = kin.jacobian(q)
        close(J, space.select(plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, G, np.zeros(3),
                                                                W, W)))
        J_again, J_dot = kin.jacobian_and_derivative(q, v)
        close(J_again, J, rtol=1e-15)
        np.testing.assert_array_equal(kin.jacobian_dot(q, v), J_dot)
        bias = plant.CalcBiasSpatialAcceleration(context, JacobianWrtVariable.kV, G, np.zeros(3), W, W)
        close(J_dot @ v, space.from_drake_spatial_velocity(bias.get_coeffs()))
        difference = (kin.jacobian(q + h * v) - kin.jacobian(q - h * v)) / (2 * h)
        np.testing.assert_allclose(J_dot, difference, atol=1e-8)  # O(h²) truncation, 1e-10 round-off
        # forward is the task space's pose vector of pose (the planar angle unwrapped).
        distance, angle = space.pose_errors(kin.forward(q), _POSE_VECTOR[space.name](kin.pose(q)))
        assert distance < 1e-15 and angle < 1e-14


def drake_slotine_li(plant, context, q, v, v_r, a_r):
    """H a_r + C(q, v) v_r − τ_g by the polarization identity on Drake's inverse dynamics."""
    forces = MultibodyForces(plant)
    plant.SetPositions(context, q)

    def ID(velocity, acceleration):
        plant.SetVelocities(context, velocity)
        return plant.CalcInverseDynamics(context, acceleration, forces) - plant.CalcGravityGeneralizedForces(context)

    zero = np.zeros(len(q))
    return ID(zero, a_r) + (ID(v + v_r, zero) - ID(v - v_r, zero)) / 4


def test_regressor_times_true_parameters_is_drake_inverse_dynamics(kind):
    """Y_q σ = H a_r + C v_r − τ_g + D v_r (D the joint damping, outside
    Drake's CalcInverseDynamics) at states the derivation never saw."""
    plant = kind.plant
    context = plant.CreateDefaultContext()
    damping = np.array([plant.get_joint(plant.GetJointByName(j).index()).default_damping()
                        for j in kind.joint_names])
    regressor = kind.regressor
    sigma = regressor.true_parameters()
    for q, v, v_r, a_r in states(kind, 3, 15, spread=10.0):
        expected = drake_slotine_li(plant, context, q, v, v_r, a_r) + damping * v_r
        close(regressor.joint_regressor(q, v, v_r, a_r) @ sigma, expected)


def test_inverse_kinematics_solves_with_its_checks(kind):
    """From a nearby guess (the closed form needs none), the solution puts the
    grasp frame on the target to 1e-12, inside the limits and conditioned;
    an unreachable target and a tighter conditioning bound are refused."""
    kin, space = kind.kinematics, kind.task_space
    lower, upper = kind.position_limits
    for q_star, *_ in states(kind, 4, 5, spread=0.3):
        target = kin.pose(q_star)
        q = kind.solve(target, guess=q_star + 0.05)
        distance, angle = space.pose_errors(_POSE_VECTOR[space.name](target), _POSE_VECTOR[space.name](kin.pose(q)))
        assert distance < 1e-12 and angle < 1e-12
        assert np.all((lower <= q) & (q <= upper))
        sigma = np.linalg.svd(kin.jacobian(q), compute_uv=False)
        assert sigma[-1] >= MIN_SINGULAR_VALUE
        with pytest.raises(KinematicsError, match="near-singular"):
            kind.solve(target, guess=q_star + 0.05, min_singular_value=1.01 * sigma[-1])
    far = RigidTransform(kind.X_WB.translation() + [0.0, 0.0, 5.0])
    with pytest.raises(KinematicsError, match="out of reach"):
        kind.solve(far)


@pytest.mark.parametrize("name", ["arm_a", "arm_b"])
def test_planar_closed_forms_are_the_pinocchio_kinematics_in_the_plane(name):
    """PlanarArm (injected) against the generic Pinocchio implementation of
    the same arm in the planar task space: pose, J, J̇ to rounding, and the
    generic damped least squares IK finds the closed form's solution."""
    url, space, base, _, q0 = KINDS[name]
    kind = ArmKind(ArmModel(url, tool_frame="tool0"), name=name, task_space=space, base=base)
    generic = PinocchioArmKinematics(kind.model.pinocchio, frame=SENSOR_BODY, X_WB=kind.X_WB, task_space=PLANAR,
                                     pose_vector=PLANAR.from_drake_pose)
    closed = kind.kinematics
    for q, v, *_ in states(kind, 5, 10, spread=10.0):
        assert generic.pose(q).IsNearlyEqualTo(closed.pose(q), 1e-15)
        for a, b in zip(generic.jacobian_and_derivative(q, v), closed.jacobian_and_derivative(q, v)):
            close(a, b, rtol=1e-14)
    target = closed.pose(q0)
    np.testing.assert_allclose(generic.inverse_kinematics(target, guess=np.asarray(q0) + 0.1),
                               closed.inverse_kinematics(target), atol=1e-12)


@pytest.mark.parametrize("name", ["arm_a", "arm_b"])
def test_pinocchio_in_the_symbolic_basis_is_the_symbolic_regressor(name):
    """Pinocchio's regressor of a planar arm put in the basis the symbolic
    derivation chose, Y_S = Y_std A⁺ (β_S = A π, A fitted at other random
    states), against ArmRegressor: to rounding (measured 2e-15 relative). So
    the planar arms could run on Pinocchio's regressor; why they keep the
    symbolic one is in systems/arms/arm_kind.py."""
    url, space, base, _, _ = KINDS[name]
    kind = ArmKind(ArmModel(url, tool_frame="tool0"), name=name, task_space=space, base=base)
    symbolic = kind.regressor
    numeric = PinocchioArmRegressor(kind.model.pinocchio)
    assert numeric.num_inertial_parameters == symbolic.num_inertial_parameters  # the same identifiable set
    A_plus = np.linalg.pinv(symbolic_basis(symbolic, numeric))
    b = symbolic.num_inertial_parameters
    for q, v, v_r, a_r in states(kind, 6, 10, spread=10.0):
        close(numeric.standard_regressor(q, v, v_r, a_r) @ A_plus, symbolic.joint_regressor(q, v, v_r, a_r)[:, :b],
              rtol=1e-13)
