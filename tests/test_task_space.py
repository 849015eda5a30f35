"""The task-space description (systems/common/task_space.py) against rigid-body motion and Drake.

Grasp duality K 20 against a finite difference of a rigid motion; the internal
projector of K 17; the object regressor (K 7, K 14) against Newton–Euler by
hand and against Drake's inverse dynamics of a free body; Ṁ_o − 2C_o skew
(K P2); the pose error of K 13; the conversion to Drake's angular-first
vectors; the planar instance by hand and as the spatial instance restricted
to the x–z plane; what each instance owns beyond the equations: its sizes and
entry names, the object-state layout, the batched pose errors of the reports
and the guard, the world poses, the fast W_iᵀ products of the control tick.
"""

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces, RotationalInertia, SpatialInertia

from coopmanip.diagrams.station.station import X_planar
from coopmanip.systems.common import grasp
from coopmanip.systems.common.rotations import hat, rotation_vector
from coopmanip.systems.common.task_space import PLANAR, SPATIAL
from coopmanip.systems.hardware.wrist_sensor import planar_wrench

G = 9.81


def expm_so3(w):
    """exp(ŵ) by Rodrigues' formula (independent of the module's log map)."""
    theta = np.linalg.norm(w)
    if theta == 0:
        return np.eye(3)
    K = hat(w / theta)
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


def random_rotation(rng):
    return expm_so3(rng.uniform(-2.5, 2.5, 3))


def random_sigma(rng):
    """σ_o of a physically valid body: mass and an inertia with the triangle inequalities."""
    principal = rng.uniform(0.01, 0.05, 3)
    principal[2] = min(principal[2], principal[0] + principal[1] - 1e-3)
    Q = random_rotation(rng)
    I = Q @ np.diag(principal) @ Q.T
    return np.array([rng.uniform(0.5, 3), I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


# --- The planar instance is today's planar code --------------------------------


def test_planar_by_hand():
    rng = np.random.default_rng(1)
    for _ in range(10):
        ps = rng.uniform(-0.05, 0.05, (3, 2))
        (p_x, p_z) = ps[0]
        np.testing.assert_array_equal(PLANAR.grasp_block(ps[0]), [[1, 0, 0], [0, 1, 0], [-p_z, p_x, 1]])
        np.testing.assert_array_equal(PLANAR.grasp_matrix(ps), np.hstack([PLANAR.grasp_block(p) for p in ps]))
        theta = rng.uniform(-3, 3)
        np.testing.assert_allclose(PLANAR.grasp_vector(theta, ps[0]),
                                   [np.cos(theta) * p_x - np.sin(theta) * p_z,
                                    np.sin(theta) * p_x + np.cos(theta) * p_z], atol=1e-15)
        sigma = rng.uniform(0.01, 1, 2)
        rd_r, rdd_r = rng.normal(size=3), rng.normal(size=3)
        # Y_o σ = M_o r̈ + g_o: (m a_x, m (a_z + g), I a_θ).
        np.testing.assert_allclose(PLANAR.object_regressor(theta, rd_r[2], rd_r, rdd_r) @ sigma,
                                   [sigma[0] * rdd_r[0], sigma[0] * (rdd_r[1] + G), sigma[1] * rdd_r[2]],
                                   rtol=1e-14)
        np.testing.assert_array_equal(PLANAR.object_mass_matrix(sigma, theta), np.diag([*sigma[[0, 0]], sigma[1]]))
    with pytest.raises(ValueError, match="2 entries"):
        PLANAR.grasp_block([0.1, 0.0, 0.2])


def test_planar_is_spatial_in_the_xz_plane():
    """With S (3 × 6) of the planar instance composed with the spatial one's
    Drake map: planar quantities are the spatial ones of an in-plane motion
    (rotation about −y, p_y = 0, an object whose y axis is principal)."""
    rng = np.random.default_rng(2)
    # planar twist t3 -> spatial twist (v, ω) in the plane.
    E = SPATIAL.selection @ PLANAR.selection.T  # 6 x 3
    for _ in range(5):
        p2 = rng.uniform(-0.05, 0.05, 2)
        p3 = np.array([p2[0], 0.0, p2[1]])
        np.testing.assert_allclose(E.T @ SPATIAL.grasp_block(p3) @ E, PLANAR.grasp_block(p2), atol=1e-15)
        theta, w = rng.uniform(-3, 3), rng.normal()
        np.testing.assert_allclose(
            E.T @ SPATIAL.grasp_block_dot(p3, (E @ [0, 0, w])[3:]) @ E, PLANAR.grasp_block_dot(p2, w),
            atol=1e-15)
        m, Iyy, Ixx, Izz, Ixz = 1.3, 0.02, 0.011, 0.013, 0.001
        sigma6 = np.array([m, Ixx, Iyy, Izz, 0.0, Ixz, 0.0])
        rd_r, rdd_r = rng.normal(size=3), rng.normal(size=3)
        R = PLANAR.to_drake_pose([0, 0, theta]).rotation()
        Y6 = SPATIAL.object_regressor(R, E[3:] @ [0, 0, w], E @ rd_r, E @ rdd_r)
        np.testing.assert_allclose(
            E.T @ Y6 @ sigma6, PLANAR.object_regressor(theta, w, rd_r, rdd_r) @ [m, Iyy], atol=1e-13)


# --- Grasp duality and the internal projector (K 4, K 17, K 20) -------------------


@pytest.mark.parametrize("seed", range(5))
def test_spatial_grasp_duality_against_rigid_motion(seed):
    """W_iᵀ ṙ_o is the twist of the grasp point moving with the object (K 20),
    by a central difference of p_o + R_o(t) p^O; d/dt(W_iᵀ) likewise."""
    rng = np.random.default_rng(seed)
    h = 1e-5  # central difference: O(h²) ≈ 1e-10 truncation, ≈ 1e-11 round-off
    p_o, R_o = rng.normal(size=3), random_rotation(rng)
    p_object = rng.uniform(-0.2, 0.2, 3)
    twist = rng.normal(size=6)
    v, w = twist[:3], twist[3:]

    def grasp_point(t):
        return p_o + v * t + expm_so3(w * t) @ R_o @ p_object

    c_dot = (grasp_point(h) - grasp_point(-h)) / (2 * h)
    p_oc = SPATIAL.grasp_vector(R_o, p_object)
    np.testing.assert_allclose(SPATIAL.grasp_block(p_oc).T @ twist, np.concatenate([c_dot, w]), atol=1e-8)

    def W(t):
        return SPATIAL.grasp_block(expm_so3(w * t) @ R_o @ p_object)

    np.testing.assert_allclose(SPATIAL.grasp_block_dot(p_oc, w), (W(h) - W(-h)) / (2 * h), atol=1e-8)
    # Power: a wrench F_i at the grasp point does on the object what W_i F_i does at its centre.
    F_i = rng.normal(size=6)
    assert F_i @ (SPATIAL.grasp_block(p_oc).T @ twist) == pytest.approx(
        (SPATIAL.grasp_block(p_oc) @ F_i) @ twist, abs=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_planar_grasp_duality_against_rigid_motion(seed):
    rng = np.random.default_rng(seed)
    h = 1e-5
    r_o, twist = rng.normal(size=3), rng.normal(size=3)
    p_object = rng.uniform(-0.2, 0.2, 2)

    def grasp_point(t):
        return r_o[:2] + twist[:2] * t + grasp.rotate_planar(r_o[2] + twist[2] * t, p_object)

    c_dot = (grasp_point(h) - grasp_point(-h)) / (2 * h)
    p_oc = PLANAR.grasp_vector(r_o[2], p_object)
    np.testing.assert_allclose(PLANAR.grasp_block(p_oc).T @ twist, [*c_dot, twist[2]], atol=1e-8)

    def W(t):
        return PLANAR.grasp_block(grasp.rotate_planar(r_o[2] + twist[2] * t, p_object))

    np.testing.assert_allclose(PLANAR.grasp_block_dot(p_oc, twist[2]), (W(h) - W(-h)) / (2 * h), atol=1e-8)


@pytest.mark.parametrize("space", [PLANAR, SPATIAL], ids=repr)
@pytest.mark.parametrize("k", [2, 3])
def test_internal_projector_makes_no_net_wrench(space, k):
    rng = np.random.default_rng(k)
    dim = 2 if space is PLANAR else 3
    W = space.grasp_matrix(rng.uniform(-0.2, 0.2, (k, dim)))
    assert W.shape == (space.m, space.m * k)
    projector = grasp.internal_force_projector(W)
    np.testing.assert_allclose(W @ projector, 0, atol=1e-12)
    # ... and is not trivial: an internal subspace of dimension m (k − 1).
    assert np.linalg.matrix_rank(projector, tol=1e-9) == space.m * (k - 1)


def test_spatial_grasp_matrix_sums_forces_and_moments():
    rng = np.random.default_rng(5)
    ps, Fs = rng.normal(size=(3, 3)), rng.normal(size=(3, 6))
    F_o = SPATIAL.grasp_matrix(ps) @ Fs.ravel()
    np.testing.assert_allclose(F_o[:3], Fs[:, :3].sum(axis=0), atol=1e-12)
    moments = sum(np.cross(p, F[:3]) + F[3:] for p, F in zip(ps, Fs))
    np.testing.assert_allclose(F_o[3:], moments, atol=1e-12)


# --- The object model (K 6-7) -----------------------------------------------------


def test_object_regressor_is_newton_euler():
    rng = np.random.default_rng(6)
    for _ in range(10):
        R, sigma = random_rotation(rng), random_sigma(rng)
        m = sigma[0]
        I_w = R @ SPATIAL.inertia_tensor(sigma) @ R.T
        twist, accel = rng.normal(size=6), rng.normal(size=6)
        w = twist[3:]
        expected = np.concatenate([m * accel[:3] + [0, 0, m * G], I_w @ accel[3:] + np.cross(w, I_w @ w)])
        Y = SPATIAL.object_regressor(R, w, twist, accel)
        np.testing.assert_allclose(Y @ sigma, expected, atol=1e-12)
        # Slotine–Li form at a reference ṙ_r ≠ ṙ: M_o r̈_r + C_o(ω) ṙ_r + g_o, linear in σ_o.
        rd_r = rng.normal(size=6)
        np.testing.assert_allclose(
            SPATIAL.object_regressor(R, w, rd_r, accel) @ sigma,
            SPATIAL.object_mass_matrix(sigma, R) @ accel + SPATIAL.object_coriolis(sigma, R, w) @ rd_r
            + SPATIAL.object_gravity(sigma),
            atol=1e-12)


def test_object_regressor_against_drake_free_body():
    """Drake's inverse dynamics of a free body with the same inertia, at the
    centre of mass: generalized forces (torque, force) in the world."""
    rng = np.random.default_rng(7)
    plant = MultibodyPlant(0.0)
    sigma = random_sigma(rng)
    _, xx, yy, zz, xy, xz, yz = sigma
    body = plant.AddRigidBody("box", SpatialInertia.MakeFromCentralInertia(
        sigma[0], np.zeros(3), RotationalInertia(xx, yy, zz, xy, xz, yz)))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    forces = MultibodyForces(plant)
    for _ in range(5):
        R, twist, accel = random_rotation(rng), rng.normal(size=6), rng.normal(size=6)
        plant.SetFreeBodyPose(context, body, RigidTransform(RotationMatrix(R), rng.normal(size=3)))
        plant.SetFreeBodySpatialVelocity(context, body, SPATIAL.to_drake_spatial_velocity(twist))
        # The free body's generalized velocities are Drake's (ω, v) in the world.
        vdot = SPATIAL.to_drake_spatial_velocity(accel).get_coeffs()
        tau = plant.CalcInverseDynamics(context, vdot, forces) - plant.CalcGravityGeneralizedForces(context)
        Y = SPATIAL.object_regressor(R, twist[3:], twist, accel)
        np.testing.assert_allclose(Y @ sigma, SPATIAL.from_drake_spatial_force(tau), atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_object_Mdot_minus_2C_is_skew(seed):
    rng = np.random.default_rng(seed)
    h = 1e-6
    R, sigma, w = random_rotation(rng), random_sigma(rng), rng.normal(size=3)

    def M(t):
        return SPATIAL.object_mass_matrix(sigma, expm_so3(w * t) @ R)

    N = (M(h) - M(-h)) / (2 * h) - 2 * SPATIAL.object_coriolis(sigma, R, w)
    np.testing.assert_allclose(N + N.T, 0, atol=1e-9)  # central difference, O(h²)
    # ... and not because N vanishes.
    assert np.abs(N).max() > 1e-3


# --- Pose error (K 13) -------------------------------------------------------------


def test_pose_error():
    rng = np.random.default_rng(9)
    R, p = random_rotation(rng), rng.normal(size=3)
    np.testing.assert_array_equal(SPATIAL.pose_error((p, R), (p, R)), np.zeros(6))
    R_d = RotationMatrix.MakeZRotation(0.3) @ RotationMatrix(R)
    e = SPATIAL.pose_error(RigidTransform(R_d, p + [0.1, 0, -0.2]), (p, RotationMatrix(R)))
    np.testing.assert_allclose(e, [0.1, 0, -0.2, 0, 0, 0.3], atol=1e-14)
    np.testing.assert_allclose(PLANAR.pose_error([1, 2, 0.1 + 2 * np.pi], [0.5, 2, 0.0]), [0.5, 0, 0.1],
                               atol=1e-14)
    np.testing.assert_allclose(PLANAR.pose_error([0, 0, 3.0], [0, 0, -3.0]), [0, 0, 6.0 - 2 * np.pi],
                               atol=1e-14)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, 0.7, 3.0, np.pi - 1e-5, np.pi - 1e-9, np.pi])
def test_rotation_vector_inverts_exp(angle):
    rng = np.random.default_rng(10)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = RotationMatrix(AngleAxis(angle, axis))
    np.testing.assert_allclose(expm_so3(angle * axis), R.matrix(), atol=1e-15)
    e = rotation_vector(R)
    # At π the axis and its opposite are the same rotation.
    if angle == np.pi and e @ axis < 0:
        e = -e
    np.testing.assert_allclose(e, angle * axis, atol=1e-12, rtol=0)


# --- Drake conversions ----------------------------------------------------------


def test_drake_conversion_round_trip():
    rng = np.random.default_rng(11)
    for space in (PLANAR, SPATIAL):
        twist, wrench = rng.normal(size=space.m), rng.normal(size=space.m)
        V, F = space.to_drake_spatial_velocity(twist), space.to_drake_spatial_force(wrench)
        assert isinstance(V, SpatialVelocity) and isinstance(F, SpatialForce)
        np.testing.assert_allclose(space.from_drake_spatial_velocity(V), twist, atol=1e-15)
        np.testing.assert_allclose(space.from_drake_spatial_force(F), wrench, atol=1e-15)
        # Power is the same in both layouts.
        assert wrench @ twist == pytest.approx(F.dot(V), abs=1e-14)
        J6, qd = rng.normal(size=(6, 4)), rng.normal(size=4)
        np.testing.assert_allclose(space.select(J6) @ qd, space.from_drake_spatial_velocity(J6 @ qd), atol=1e-14)
    # Spatial: linear first.
    V = SpatialVelocity(w=[1, 2, 3], v=[4, 5, 6])
    np.testing.assert_array_equal(SPATIAL.from_drake_spatial_velocity(V), [4, 5, 6, 1, 2, 3])
    # Planar: ω = −ω_y, n = −τ_y, the same as the wrist sensor's reading.
    np.testing.assert_array_equal(PLANAR.from_drake_spatial_velocity(V), [4, 6, -2])
    F_coeffs = rng.normal(size=6)
    np.testing.assert_allclose(PLANAR.from_drake_spatial_force(F_coeffs), planar_wrench(np.eye(3), F_coeffs))
    # Poses.
    r = np.array([0.1, -0.3, 2.0])
    X = PLANAR.to_drake_pose(r)
    assert X.IsExactlyEqualTo(X_planar(*r))
    np.testing.assert_allclose(PLANAR.from_drake_pose(X), r, atol=1e-15)
    R, p = random_rotation(rng), rng.normal(size=3)
    p2, R2 = SPATIAL.from_drake_pose(SPATIAL.to_drake_pose((p, R)))
    np.testing.assert_allclose(p2, p, atol=0)
    np.testing.assert_allclose(R2, R, atol=1e-15)


# --- What each instance owns: sizes, names, layout, batched errors -------------


@pytest.mark.parametrize("space", [PLANAR, SPATIAL], ids=["planar", "spatial"])
def test_sizes_and_names_agree(space):
    assert space.object_state_size == space.pose_size + space.m
    assert space.pose_size == space.position_size + space.orientation_size
    assert len(space.pose_names) == space.pose_size and len(space.position_names) == space.position_size
    assert len(space.twist_names) == len(space.wrench_names) == space.m
    assert len(space.object_parameter_names) == space.sigma_o_size
    assert space.selection.shape == (space.m, 6)
    assert {PLANAR: (3, 2, 2, 2), SPATIAL: (6, 3, 3, 6)}[space] == (
        space.m, space.position_size, space.grasp_point_size, space.base_size)


def test_object_state_layouts():
    x = np.array([0.1, 0.2, 0.3, 1.0, 2.0, 3.0])
    motion = PLANAR.split_object_state(x)
    assert motion.R == 0.3 and motion.omega == 3.0
    np.testing.assert_array_equal(PLANAR.object_state(motion.pose, motion.twist), x)
    rng = np.random.default_rng(7)
    R = random_rotation(rng)
    p, twist = rng.normal(size=3), rng.normal(size=6)
    x = SPATIAL.object_state((p, R), twist)
    motion = SPATIAL.split_object_state(x)
    np.testing.assert_allclose(motion.R, R, atol=1e-14)
    np.testing.assert_array_equal(motion.omega, twist[3:])
    np.testing.assert_allclose(SPATIAL.object_state(motion.pose, motion.twist), x, atol=1e-14)
    for space in (PLANAR, SPATIAL):
        with pytest.raises(ValueError, match=f"{space.object_state_size} entries"):
            space.split_object_state(np.zeros(space.object_state_size + 1))


@pytest.mark.parametrize("space", [PLANAR, SPATIAL], ids=["planar", "spatial"])
def test_world_poses_are_drakes(space):
    """world_pose / world_positions / world_rotations of a pose vector are the
    RigidTransform the station's plant has (planar: θ about −y at y = 0)."""
    rng = np.random.default_rng(8)
    poses = rng.uniform(-1, 1, (20, space.pose_size))
    P, R = space.world_positions(poses), space.world_rotations(poses)
    for j, pose in enumerate(poses):
        X = space.world_pose(pose)
        if space is PLANAR:
            X_drake = PLANAR.to_drake_pose(pose)
        else:
            X_drake = RigidTransform(RotationMatrix(RollPitchYaw(pose[3:])), pose[:3])
        np.testing.assert_allclose(X.GetAsMatrix4(), X_drake.GetAsMatrix4(), atol=1e-15)
        np.testing.assert_allclose(P[j], X_drake.translation(), atol=1e-15)
        np.testing.assert_allclose(R[j], X_drake.rotation().matrix(), atol=1e-15)


@pytest.mark.parametrize("space", [PLANAR, SPATIAL], ids=["planar", "spatial"])
def test_batched_pose_errors_are_the_norms_of_the_pose_error(space):
    """pose_errors (a whole log at once, the reports' and the guard's) is the
    norm of K 13's position part and the rotation angle of its orientation
    part, sample by sample; angles wrapped (a turn of 2π is no error)."""
    rng = np.random.default_rng(9)
    desired = rng.uniform(-2, 2, (30, space.pose_size))
    actual = desired + rng.normal(0, 0.3, desired.shape)
    distance, angle = space.pose_errors(desired, actual)
    for j in range(len(desired)):
        if space is PLANAR:
            e = PLANAR.pose_error(desired[j], actual[j])
        else:
            e = SPATIAL.pose_error(*(SPATIAL.split_object_state(np.r_[pose, np.zeros(6)]).pose
                                     for pose in (desired[j], actual[j])))
        p = space.position_size
        np.testing.assert_allclose(distance[j], np.linalg.norm(e[:p]), rtol=1e-13)
        np.testing.assert_allclose(angle[j], np.linalg.norm(e[p:]), rtol=1e-9, atol=1e-14)
    turned = desired.copy()
    turned[:, space.position_size] += 2 * np.pi
    np.testing.assert_allclose(space.pose_errors(desired, turned)[1], 0.0, atol=1e-12)
    # A z offset and a yaw: what the spatial guard has to see (issue 17).
    if space is SPATIAL:
        off = desired[0].copy()
        off[2] += 0.1
        off[5] += 1.0
        d, a = SPATIAL.pose_errors(desired[0], off)
        assert d == pytest.approx(0.1) and a == pytest.approx(1.0)


@pytest.mark.parametrize("space", [PLANAR, SPATIAL], ids=["planar", "spatial"])
def test_fast_grasp_products_are_the_matrices(space):
    """grasp_twist and grasp_twist_rate (K 20, K 23's rate, on the control
    tick) are W_iᵀ and d/dt(W_iᵀ) applied to a twist."""
    rng = np.random.default_rng(10)
    for _ in range(20):
        p, twist = rng.normal(size=space.grasp_point_size), rng.normal(size=space.m)
        omega = rng.normal() if space is PLANAR else rng.normal(size=3)
        np.testing.assert_allclose(space.grasp_twist(p, twist), space.grasp_block(p).T @ twist, atol=1e-15)
        np.testing.assert_allclose(space.grasp_twist_rate(p, omega, twist),
                                   space.grasp_block_dot(p, omega).T @ twist, atol=1e-14)


@pytest.mark.parametrize("space", [PLANAR, SPATIAL], ids=["planar", "spatial"])
def test_wrench_rotation_turns_the_grasp_matrix(space):
    """W(R) = Q W^O B^T (the distributor's object frame), single and batched."""
    rng = np.random.default_rng(11)
    grasps = rng.uniform(-0.1, 0.1, (3, space.grasp_point_size))
    poses = rng.uniform(-1, 1, (10, space.pose_size))
    Q_all = space.wrench_rotations(poses)
    W_O = space.grasp_matrix(grasps)
    for pose, Q in zip(poses, Q_all):
        R = space.orientation(pose)
        np.testing.assert_allclose(Q, space.wrench_rotation(R), atol=1e-15)
        B = np.kron(np.eye(3), Q)
        np.testing.assert_allclose(space.grasp_matrix_at(R, grasps), Q @ W_O @ B.T, atol=1e-14)


def test_object_parameters_and_inertias():
    I_body = np.array([[0.02, 0.001, 0.0], [0.001, 0.03, -0.002], [0.0, -0.002, 0.04]])
    np.testing.assert_array_equal(PLANAR.object_parameters(2.0, I_body), [2.0, 0.03])
    sigma = SPATIAL.object_parameters(2.0, I_body)
    np.testing.assert_array_equal(SPATIAL.inertia_tensor(sigma), I_body)
    assert set(PLANAR.object_parameter_entries([2.0, 0.03])) == {"mass_kg", "inertia_kg_m2"}
    rng = np.random.default_rng(12)
    poses = rng.uniform(-1, 1, (5, 6))
    for pose, M in zip(poses, SPATIAL.object_mass_matrices(sigma, poses)):
        np.testing.assert_allclose(M, SPATIAL.object_mass_matrix(sigma, SPATIAL.orientation(pose)), atol=1e-15)
    np.testing.assert_array_equal(PLANAR.object_mass_matrices([2.0, 0.03], np.zeros((4, 3)))[3],
                                  PLANAR.object_mass_matrix([2.0, 0.03]))


def test_planar_reference_motion_on_floats_is_the_spatial_one_in_the_plane():
    """The planar K 13 fast path (Python floats) equals the spatial one's
    exact form restricted to the plane (e_R about −y; J_l⁻¹ acts as 1 on a
    rotation vector parallel to the rate)."""
    rng = np.random.default_rng(13)
    E = SPATIAL.selection @ PLANAR.selection.T  # planar twist -> spatial twist
    for _ in range(20):
        r, r_d = rng.uniform(-1, 1, (2, 3))
        v, v_d, a_d = rng.normal(size=(3, 3))
        planar = PLANAR.object_reference_motion(PLANAR.split_object_state(np.r_[r, v]),
                                                PLANAR.split_object_state(np.r_[r_d, v_d]), a_d, 100.0)

        def spatial_state(pose, twist):
            X = PLANAR.to_drake_pose(pose)
            return SPATIAL.split_object_state(SPATIAL.object_state(X, E @ twist))

        spatial = SPATIAL.object_reference_motion(spatial_state(r, v), spatial_state(r_d, v_d), E @ a_d, 100.0)
        for a, b in zip(planar, spatial):
            np.testing.assert_allclose(E @ a, b, atol=1e-12)


@pytest.mark.parametrize("angle", [3e-7, 1e-3, 0.5, 2.0, 3.0], ids=lambda a: f"error {a} rad")
def test_compiled_spatial_reference_motion_is_the_numpy_one(angle):
    """systems/common/spatial_reference_kernel.py against the numpy form, with
    orientation errors in each branch of the logarithm (series below 1e-6,
    w θ / sin θ, the symmetric part past 3π/4) and of J_l⁻¹ (series below
    1e-2)."""
    rng = np.random.default_rng(int(angle * 1e7) % 2**32)
    for _ in range(20):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = RotationMatrix(RollPitchYaw(rng.uniform(-1, 1, 3)))
        R_d = RotationMatrix(AngleAxis(angle, axis)) @ R
        measured = SPATIAL.split_object_state(SPATIAL.object_state(RigidTransform(R, rng.normal(size=3)),
                                                                   rng.normal(size=6)))
        desired = SPATIAL.split_object_state(SPATIAL.object_state(RigidTransform(R_d, rng.normal(size=3)),
                                                                  rng.normal(size=6)))
        a_d = rng.normal(size=6)
        compiled = SPATIAL.object_reference_motion(measured, desired, a_d, 100.0)
        plain = SPATIAL.numpy_object_reference_motion(measured, desired, a_d, 100.0)
        np.testing.assert_allclose(np.linalg.norm(compiled[0][3:]), angle, rtol=1e-6)
        for a, b in zip(compiled, plain):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())
