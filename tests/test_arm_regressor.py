"""Tests of the arm regressor (docs/kawasaki.md, K 9, K 25, K 29) against Drake's
numeric dynamics of the same model files."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import MultibodyForces, SpatialInertia

from coopmanip.diagrams.config.scenario import Scenario
from coopmanip.diagrams.station.arms import MakeArmPlant, arm_kind
from coopmanip.systems.arms.planar_arm import PlanarArm, link_lengths_from_plant
from coopmanip.systems.common.task_space import PLANAR

NUM_STATES = 25
TOLERANCE = {"rtol": 1e-9, "atol": 1e-9}
# Task-space tests stay away from the singularities, where J^{-1} amplifies
# rounding past any fixed tolerance.
MIN_JACOBIAN_SINGULAR_VALUE = 0.02

ARMS = {arm.name: arm for arm in Scenario().arms}


class Arm:
    """One default arm: its regressor and an independent numeric plant."""

    def __init__(self, config):
        self.config = config
        self.regressor = arm_kind(config, PLANAR).regressor
        self.sigma = self.regressor.true_parameters()
        # Built again, not taken from the regressor: the reference dynamics
        # are Drake's double-valued plant of the model file.
        self.plant = MakeArmPlant(config, PLANAR)
        self.context = self.plant.CreateDefaultContext()
        self.n = self.plant.num_velocities()
        instance = self.plant.GetModelInstanceByName(config.name)
        self.kinematics = PlanarArm(*link_lengths_from_plant(self.plant, instance))
        self.plant_ad = self.plant.ToAutoDiffXd()
        self.context_ad = self.plant_ad.CreateDefaultContext()

    def damping(self):
        return joint_damping(self.plant, self.context)

    def inverse_dynamics(self, q, v, a):
        """H a + C v − τ_g from Drake (no damping: see the first test)."""
        plant, context = self.plant, self.context
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        forces = MultibodyForces(plant)
        return plant.CalcInverseDynamics(context, a, forces) - plant.CalcGravityGeneralizedForces(context)

    def mass_matrix_and_gradient(self, q):
        """H(q) and dH[i, j, k] = ∂H_ij/∂q_k, by automatic differentiation."""
        q_ad = np.array([AutoDiffXd(q[k], np.eye(self.n)[k]) for k in range(self.n)])
        self.plant_ad.SetPositions(self.context_ad, q_ad)
        H_ad = self.plant_ad.CalcMassMatrix(self.context_ad)
        H = np.array([[x.value() for x in row] for row in H_ad])
        dH = np.array([[x.derivatives() for x in row] for row in H_ad])
        return H, dH

    def gravity(self, q):
        self.plant.SetPositions(self.context, q)
        return self.plant.CalcGravityGeneralizedForces(self.context)


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request):
    return Arm(ARMS[request.param])


def joint_damping(plant, context):
    """The viscous coefficient of every joint, by velocity index."""
    D = np.zeros(plant.num_velocities())
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_velocities():
            D[joint.velocity_start()] = joint.GetDamping(context)
    return D


def random_states(seed, n, count=NUM_STATES):
    """(q, v, v_r, a_r) drawn over the whole joint range and brisk speeds."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-3.0, 3.0, n),
            rng.uniform(-3.0, 3.0, n),
            rng.uniform(-20.0, 20.0, n),
        )


def regular_states(seed, kinematics, n, count=NUM_STATES):
    """random_states with J well conditioned."""
    for q, v, v_r, a_r in random_states(seed, n, count=20 * count):
        if np.linalg.svd(kinematics.jacobian(q), compute_uv=False)[-1] >= MIN_JACOBIAN_SINGULAR_VALUE:
            yield q, v, v_r, a_r
            count -= 1
            if count == 0:
                return
    raise AssertionError("too few well-conditioned random states")


def test_drake_inverse_dynamics_excludes_gravity_and_damping(arm):
    # The premise of the derivation and of true_parameters: with no applied
    # forces CalcInverseDynamics is H a + C v, and the force elements (gravity
    # and joint damping) add exactly −τ_g + D v.
    plant, context = arm.plant, arm.context
    for q, v, _, a in random_states(0, arm.n, count=5):
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        bare = plant.CalcInverseDynamics(context, a, MultibodyForces(plant))
        H_a_plus_Cv = plant.CalcMassMatrix(context) @ a + plant.CalcBiasTerm(context)
        np.testing.assert_allclose(bare, H_a_plus_Cv, **TOLERANCE)
        elements = MultibodyForces(plant)
        plant.CalcForceElementsContribution(context, elements)
        with_elements = plant.CalcInverseDynamics(context, a, elements)
        np.testing.assert_allclose(
            with_elements, bare - plant.CalcGravityGeneralizedForces(context) + arm.damping() * v, **TOLERANCE
        )


def test_regressor_at_actual_motion_is_inverse_dynamics(arm):
    # Y_q(q, v, v, a) σ = H a + C v − τ_g + D v, Drake's numbers.
    D = arm.damping()
    assert np.all(D > 0), "the model files have joint damping; the viscous entries must carry it"
    for q, v, _, a in random_states(1, arm.n):
        expected = arm.inverse_dynamics(q, v, a) + D * v
        actual = arm.regressor.joint_regressor(q, v, v, a) @ arm.sigma
        np.testing.assert_allclose(actual, expected, **TOLERANCE)


def test_plant_driven_by_the_regressor_torque_accelerates_as_asked(arm):
    # Forward dynamics, which include the joint damping and the reflected
    # inertia as the simulator sees them: τ = Y_q(q, v, v, a) σ gives v' = a.
    plant, context = arm.plant, arm.context
    actuation = plant.get_actuation_input_port()
    for q, v, _, a in random_states(2, arm.n, count=5):
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        actuation.FixValue(context, arm.regressor.joint_regressor(q, v, v, a) @ arm.sigma)
        vdot = plant.EvalTimeDerivatives(context).get_generalized_velocity().CopyToVector()
        np.testing.assert_allclose(vdot, a, rtol=1e-8, atol=1e-8)


def christoffel_coriolis(dH, v):
    """C_ij = Σ_k Γ_ijk v_k, Γ_ijk = ½ (∂H_ij/∂q_k + ∂H_ik/∂q_j − ∂H_jk/∂q_i)."""
    gamma = 0.5 * (dH + dH.transpose(0, 2, 1) - dH.transpose(2, 0, 1))
    return gamma @ v


def test_christoffel_helper_matches_drake_bias(arm):
    # The test's own Christoffel symbols must give Drake's C(q, v) v.
    for q, v, _, _ in random_states(3, arm.n, count=5):
        _, dH = arm.mass_matrix_and_gradient(q)
        arm.plant.SetPositions(arm.context, q)
        arm.plant.SetVelocities(arm.context, v)
        Cv = christoffel_coriolis(dH, v) @ v
        np.testing.assert_allclose(Cv, arm.plant.CalcBiasTerm(arm.context), **TOLERANCE)


def test_regressor_is_the_slotine_li_form_with_christoffel_coriolis(arm):
    # v_r != v: Y_q σ = H a_r + C(q, v) v_r − τ_g + D v_r with C from the
    # Christoffel symbols of H (independent of the polarization identity).
    D = arm.damping()
    for q, v, v_r, a_r in random_states(4, arm.n):
        H, dH = arm.mass_matrix_and_gradient(q)
        expected = H @ a_r + christoffel_coriolis(dH, v) @ v_r - arm.gravity(q) + D * v_r
        actual = arm.regressor.joint_regressor(q, v, v_r, a_r) @ arm.sigma
        np.testing.assert_allclose(actual, expected, **TOLERANCE)


def test_coriolis_of_the_regressor_makes_Hdot_minus_2C_skew(arm):
    # K P2, with C built column by column from the regressor itself. (Skewness
    # alone does not pin C: C + S with S skew and S v = 0 passes it too. The
    # Christoffel test above is the one that does.)
    reg, sigma, D = arm.regressor, arm.sigma, arm.damping()
    zero = np.zeros(arm.n)
    for q, v, _, _ in random_states(5, arm.n):
        without_v_r = reg.joint_regressor(q, v, zero, zero) @ sigma
        C = np.column_stack([
            reg.joint_regressor(q, v, e, zero) @ sigma - without_v_r - D * e for e in np.eye(arm.n)
        ])
        _, dH = arm.mass_matrix_and_gradient(q)
        H_dot = dH @ v
        assert np.abs(H_dot).max() > 1e-4, "a state with no inertia change checks nothing"
        N = H_dot - 2 * C
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-10)


def test_friction_columns(arm):
    # Viscous on v_r, Coulomb on sign(v): chosen with v and v_r of opposite
    # signs, so swapping them fails.
    reg = arm.regressor
    q = np.full(arm.n, 0.3)
    v = np.array([0.5, -1.0, 2.0])
    v_r = np.array([-0.7, 0.4, -1.5])
    Y = reg.joint_regressor(q, v, v_r, np.zeros(arm.n))
    friction = Y[:, reg.num_inertial_parameters :]
    np.testing.assert_array_equal(friction[:, : arm.n], np.diag(v_r))
    np.testing.assert_array_equal(friction[:, arm.n :], np.diag(np.sign(v)))
    names = reg.parameter_names()[reg.num_inertial_parameters :]
    assert names == [f"viscous_joint{j}" for j in (1, 2, 3)] + [f"coulomb_joint{j}" for j in (1, 2, 3)]
    friction_parameters = arm.sigma[reg.num_inertial_parameters :]
    np.testing.assert_allclose(friction_parameters, np.r_[arm.damping(), np.zeros(arm.n)])


def test_base_parameters_are_identifiable(arm):
    # docs/kawasaki.md, docs/drake_notes.md: 3-link planar arm, rank-deficient lumped set. With the
    # reflected rotor inertias: 13 lumped, 11 base (+ 3 viscous + 3 Coulomb).
    reg = arm.regressor
    assert reg.num_lumped_parameters == 13
    assert reg.num_inertial_parameters == 11
    assert reg.num_parameters == 17 == len(arm.sigma) == len(set(reg.parameter_names()))
    stacked = np.vstack([reg.joint_regressor(*state) for state in random_states(6, arm.n, count=40)])
    unit_columns = stacked / np.linalg.norm(stacked, axis=0)
    assert np.linalg.svd(unit_columns, compute_uv=False)[-1] > 1e-3


def _perturb_model(arm, rng):
    """A context of the regressor's plant with other inertias, rotor inertias
    and damping, and a mass on the (massless) wrist sensor."""
    plant = arm.regressor.plant
    context = plant.CreateDefaultContext()
    for name in ("link1", "link2", "link3", "wrist_sensor"):
        body = plant.GetBodyByName(name)
        m = rng.uniform(0.05, 0.5)
        # A box about its centre, turned (products of inertia) and off the
        # link's axis in all three directions.
        M_BBcm = SpatialInertia.SolidBoxWithMass(m, *rng.uniform(0.01, 0.1, 3)).ReExpress(
            RotationMatrix(RollPitchYaw(*rng.uniform(-np.pi, np.pi, 3)))
        )
        p_BoBcm = rng.uniform(-0.05, 0.05, 3)
        body.SetSpatialInertiaInBodyFrame(context, M_BBcm.Shift(-p_BoBcm))
    for i in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(i)
        actuator.SetRotorInertia(context, rng.uniform(1e-6, 5e-6))
        actuator.SetGearRatio(context, rng.uniform(50, 150))
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_velocities():
            joint.SetDamping(context, rng.uniform(0.001, 0.02))
    return context


def test_parameters_follow_the_model(arm):
    # The regressor is structural: σ computed from other masses, centres of
    # mass (off-axis too), inertias, rotor inertias and damping still gives
    # Drake's dynamics of that model. Fails if numbers of the model file were
    # baked into Y_q, or if a welded body's inertia were lost.
    rng = np.random.default_rng(7)
    plant = arm.regressor.plant
    for trial in range(3):
        context = _perturb_model(arm, rng)
        sigma = arm.regressor.true_parameters(context)
        assert not np.allclose(sigma, arm.sigma)
        for q, v, v_r, a_r in random_states(8 + trial, arm.n, count=8):
            plant.SetPositions(context, q)
            H = plant.CalcMassMatrix(context)
            plant.SetVelocities(context, v + v_r)
            plus = plant.CalcInverseDynamics(context, np.zeros(arm.n), MultibodyForces(plant))
            plant.SetVelocities(context, v - v_r)
            minus = plant.CalcInverseDynamics(context, np.zeros(arm.n), MultibodyForces(plant))
            expected = (
                H @ a_r + (plus - minus) / 4 - plant.CalcGravityGeneralizedForces(context)
                + joint_damping(plant, context) * v_r
            )
            actual = arm.regressor.joint_regressor(q, v, v_r, a_r) @ sigma
            np.testing.assert_allclose(actual, expected, **TOLERANCE)


# The task-space map of K 9, K 25, K 29 written out independently of the
# controller's code (systems/kawasaki/terms.py), to check the regressor in
# task space against Drake's dynamics.
def task_space_references(kinematics, q, v, rd_r, rdd_r):
    """(q'_r, q''_r, J): J q'_r = r'_ir, J q''_r + J' q'_r = r''_ir (K 25)."""
    J = np.asarray(kinematics.jacobian(q), dtype=float)
    qd_r = np.linalg.solve(J, rd_r)
    qdd_r = np.linalg.solve(J, np.asarray(rdd_r, dtype=float) - kinematics.jacobian_dot(q, v) @ qd_r)
    return qd_r, qdd_r, J


def task_space_regressor(J, Y_q):
    """Y_i = J^-T Y_q (K 9, K 25)."""
    return np.linalg.solve(np.asarray(J).T, Y_q)


def joint_torques(J, u):
    """tau_i = J^T u_i (K 29)."""
    return np.asarray(J).T @ u


def test_task_space_references_invert_the_jacobian(arm):
    # K 25: J q'_r = r'_ir and J q''_r + J' q'_r = r''_ir.
    kin = arm.kinematics
    rng = np.random.default_rng(9)
    for q, v, _, _ in regular_states(10, kin, arm.n):
        rd_r, rdd_r = rng.uniform(-0.5, 0.5, 3), rng.uniform(-5, 5, 3)
        qd_r, qdd_r, J = task_space_references(kin, q, v, rd_r, rdd_r)
        np.testing.assert_allclose(J, kin.jacobian(q))
        np.testing.assert_allclose(J @ qd_r, rd_r, **TOLERANCE)
        np.testing.assert_allclose(J @ qdd_r + kin.jacobian_dot(q, v) @ qd_r, rdd_r, **TOLERANCE)


def test_joint_reference_acceleration_is_the_time_derivative(arm):
    # q''_r is d/dt of q'_r = J(q(t))^{-1} r'_ir(t) along the actual motion
    # q(t) = q + v t + a t²/2, with r'_ir(t) = r'_ir + r''_ir t: a central
    # difference, independent of J'.
    kin = arm.kinematics
    rng = np.random.default_rng(11)
    h = 1e-6
    for q, v, _, a in regular_states(12, kin, arm.n, count=10):
        rd_r, rdd_r = rng.uniform(-0.5, 0.5, 3), rng.uniform(-5, 5, 3)

        def qd_r_at(t, q=q, v=v, a=a, rd_r=rd_r, rdd_r=rdd_r):
            return np.linalg.solve(kin.jacobian(q + v * t + a * t * t / 2), rd_r + rdd_r * t)

        _, qdd_r, _ = task_space_references(kin, q, v, rd_r, rdd_r)
        np.testing.assert_allclose(qdd_r, (qd_r_at(h) - qd_r_at(-h)) / (2 * h), rtol=1e-5, atol=1e-5)


def test_task_space_regressor_maps_back_to_joint_torques(arm):
    # K 9, K 29: J^T (J^{-T} Y_q σ) = Y_q σ.
    reg, kin = arm.regressor, arm.kinematics
    for q, v, v_r, a_r in regular_states(13, kin, arm.n):
        J = kin.jacobian(q)
        Y_q = reg.joint_regressor(q, v, v_r, a_r)
        Y_i = task_space_regressor(J, Y_q)
        assert Y_i.shape == (3, reg.num_parameters)
        np.testing.assert_allclose(joint_torques(J, Y_i @ arm.sigma), Y_q @ arm.sigma, **TOLERANCE)
        np.testing.assert_allclose(J.T @ Y_i, Y_q, **TOLERANCE)


def test_task_space_model_at_actual_motion_is_the_arm_dynamics(arm):
    # K 8–9 through the whole chain: with r'_ir = r' = J v and
    # r''_ir = r'' = J a + J' v, τ = J^T Y_i σ is the arm's inverse dynamics.
    reg, kin, D = arm.regressor, arm.kinematics, arm.damping()
    for q, v, _, a in regular_states(14, kin, arm.n):
        rd = kin.jacobian(q) @ v
        rdd = kin.jacobian(q) @ a + kin.jacobian_dot(q, v) @ v
        qd_r, qdd_r, J = task_space_references(kin, q, v, rd, rdd)
        Y_i = task_space_regressor(J, reg.joint_regressor(q, v, qd_r, qdd_r))
        expected = arm.inverse_dynamics(q, v, a) + D * v
        np.testing.assert_allclose(joint_torques(J, Y_i @ arm.sigma), expected, rtol=1e-8, atol=1e-8)
