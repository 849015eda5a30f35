"""Two planar arms and one object as a closed kinematic chain (C 1-7, SPEC §5).

Pure functions over a ``MultibodyPlant`` at a context (double or AutoDiffXd)
and over Choi's coordinates

    x = (q_1, q_2, x_0)  (3n = 9),  x' = (q_1', q_2', x_0'),

x_0 = (x, z, theta) the object pose (SPEC §2). They give the terms of C 2

    M(x) x'' = u - C(x, x') + G(x) F,

with M = blockdiag(H_1, H_2, M_0), C the bias (Coriolis, gravity and joint
damping: everything but actuation and grasp forces), F = (F_1, F_2) the
grasp wrenches **on the arms** (Choi's sign, opposite of Kawasaki's), and

    G = [[J_1^T, 0], [0, J_2^T], [-L_1^T, -L_2^T]],  L_i^T = W_i (K 4);

the constraint of C 3-4, alpha(x) = (r_1(q_1) - x_0, r_2(q_2) - x_0) with
r_i(q_i) the object pose seen through arm i's grasp, its Jacobian
alpha_x = [[A_1, 0, -I], [0, A_2, -I]] with A_i = W_i^{-T} J_i, and alpha_x'
(needs J_i' as a matrix); and the constrained dynamics of C 6-7 as
corrected by SPEC §5,

    x'' = P (u - C) - R x',
    P = M^{-1} [I - G (alpha_x M^{-1} G)^{-1} alpha_x M^{-1}],
    R = M^{-1} G (alpha_x M^{-1} G)^{-1} alpha_x'.

The grasp vector p_oci = R(theta_i) p_oci^O is taken through arm i's own
kinematics (theta_i = phi_i - grasp angle), so that alpha_x =
blockdiag(L_1^{-1}, L_2^{-1}) G^T holds everywhere, not only on the manifold
alpha = 0; then P G = 0 identically, P is symmetric and P = N (N^T M N)^{-1}
N^T with N = [A_1^{-1}; A_2^{-1}; I] a basis of null(alpha_x).

The open chain (two free arms, no object) has x = (q_1, q_2), P = M^{-1} and
R = 0 (SPEC §5).

Every function here accepts float or AutoDiffXd arrays (numpy ``object``
arrays); nothing is cached and nothing is mutated except the context given
to ``set_choi_state``.
"""

import dataclasses as dc

import numpy as np
import pydrake.math as drake_math


@dc.dataclass(frozen=True)
class ChainLayout:
    """Where two arms and the object sit in a plant, and their kinematics.

    Attributes:
        arm_names: the arms, in Choi's order (arm 1, arm 2).
        arm_q: per arm, the plant position indices of its joints.
        arm_v: per arm, the plant velocity indices of its joints.
        object_q: plant position indices of the object's (x, z, theta).
        object_v: plant velocity indices of the object's (x', z', theta').
        kinematics: per arm, its ``PlanarArm`` (closed-form kinematics).
        grasp_positions: per arm, p_oci^O (x, z) in the object frame (m).
        grasp_angles: per arm, the wrist frame's angle in the object frame.
        joint_damping: per arm, the viscous damping of its joints (N m s/rad).
        num_positions: the plant's number of positions.
        num_velocities: the plant's number of velocities.
    """

    arm_names: tuple
    arm_q: tuple
    arm_v: tuple
    object_q: np.ndarray
    object_v: np.ndarray
    kinematics: tuple
    grasp_positions: tuple
    grasp_angles: tuple
    joint_damping: tuple
    num_positions: int
    num_velocities: int

    @property
    def n(self):
        """Task dimension n (3 in the plane) = joints per arm."""
        return 3

    def size(self, closed=True):
        """Length of x: 3n closed, 2n open."""
        return 3 * self.n if closed else 2 * self.n


def chain_layout(plant, *, arm_names, arm_instances, object_instance, kinematics, grasps):
    """Builds the ChainLayout of two arms and an object in ``plant``.

    Args:
        plant: a finalized MultibodyPlant (any scalar type).
        arm_names: the two arms' names, in Choi's order.
        arm_instances: {name: ModelInstanceIndex}.
        object_instance: the object's ModelInstanceIndex (a planar joint).
        kinematics: {name: PlanarArm}.
        grasps: {name: (p_oci^O, angle)}.
    """
    if len(arm_names) != 2:
        raise ValueError(f"Choi's closed chain has two arms, not {len(arm_names)}")
    arm_q, arm_v, damping = [], [], []
    for name in arm_names:
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(arm_instances[name])]
        joints = [j for j in joints if j.num_velocities() == 1]
        arm_q.append(np.array([j.position_start() for j in joints]))
        arm_v.append(np.array([j.velocity_start() for j in joints]))
        damping.append(np.array([float(j.default_damping()) for j in joints]))
        if len(joints) != 3:
            raise ValueError(f"arm {name} has {len(joints)} joints; the planar chain needs 3")
    (obj,) = [plant.get_joint(j) for j in plant.GetJointIndices(object_instance)
              if plant.get_joint(j).num_velocities() == 3]
    start_q, start_v = obj.position_start(), obj.velocity_start()
    return ChainLayout(
        arm_names=tuple(arm_names),
        arm_q=tuple(arm_q),
        arm_v=tuple(arm_v),
        object_q=np.arange(start_q, start_q + 3),
        object_v=np.arange(start_v, start_v + 3),
        kinematics=tuple(kinematics[name] for name in arm_names),
        grasp_positions=tuple(np.asarray(grasps[name][0], dtype=float) for name in arm_names),
        grasp_angles=tuple(float(grasps[name][1]) for name in arm_names),
        joint_damping=tuple(damping),
        num_positions=plant.num_positions(),
        num_velocities=plant.num_velocities(),
    )


def _indices(layout, closed, which):
    if which == "q":
        parts = list(layout.arm_q) + ([layout.object_q] if closed else [])
    else:
        parts = list(layout.arm_v) + ([layout.object_v] if closed else [])
    return np.concatenate(parts)


def choi_state(layout, q, v, *, closed=True):
    """(x, x') in Choi's order from plant positions q and velocities v."""
    q, v = np.asarray(q), np.asarray(v)
    return q[_indices(layout, closed, "q")], v[_indices(layout, closed, "v")]


def set_choi_state(plant, context, layout, x, xdot, *, closed=True):
    """Writes Choi's (x, x') into a plant context (the other coordinates stay)."""
    q = np.array(plant.GetPositions(context))
    v = np.array(plant.GetVelocities(context))
    q[_indices(layout, closed, "q")] = x
    v[_indices(layout, closed, "v")] = xdot
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)


def _is_float(*arrays):
    return all(np.asarray(a).dtype != object for a in arrays)


def _dtype(*arrays):
    return float if _is_float(*arrays) else object


def inv(A):
    """Matrix inverse for float or AutoDiffXd matrices."""
    A = np.asarray(A)
    return np.linalg.inv(A) if A.dtype != object else drake_math.inv(A)


# --- arm kinematics through the grasp ----------------------------------------


def _split(layout, x):
    n = layout.n
    return [x[i * n : (i + 1) * n] for i in range(len(layout.arm_names))]


def wrist_pose(kin, q):
    """(x, z, phi) of arm ``kin``'s wrist sensor frame (T-generic)."""
    phi = np.cumsum(q)
    L = np.asarray(kin.lengths, dtype=float)
    return np.array([kin.base[0] + np.cos(phi) @ L, kin.base[1] + np.sin(phi) @ L, phi[-1]])


def _rotate(theta, p):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([c * p[0] - s * p[1], s * p[0] + c * p[1]])


_TAIL = {3: np.triu(np.ones((3, 3)))}


def arm_jacobian(kin, q, v=None):
    """J (3 x n) of the wrist sensor frame, and J' if ``v`` is given.

    The same closed forms as ``PlanarArm.jacobian`` / ``jacobian_dot``
    (column j is (-(z_t - z_j), x_t - x_j, 1)), written once for both and
    for float or AutoDiffXd.
    """
    n = len(kin.lengths)
    phi = np.cumsum(q)
    L = np.asarray(kin.lengths, dtype=float)
    lx, lz = L * np.cos(phi), L * np.sin(phi)
    tail = _TAIL[n] if n in _TAIL else np.triu(np.ones((n, n)))  # row j sums links j..n-1
    dtype = _dtype(q) if v is None else _dtype(q, v)
    J = np.empty((3, n), dtype=dtype)
    J[0], J[1], J[2] = -(tail @ lz), tail @ lx, 1.0
    if v is None:
        return J
    w = np.cumsum(v)
    Jdot = np.empty((3, n), dtype=dtype)
    Jdot[0], Jdot[1], Jdot[2] = -(tail @ (lx * w)), -(tail @ (lz * w)), 0.0
    return J, Jdot


def grasp_vectors(layout, x):
    """p_oci = R(theta_i) p_oci^O per arm, theta_i through arm i's kinematics."""
    return [
        _rotate(np.sum(q) - a, p)
        for q, a, p in zip(_split(layout, x), layout.grasp_angles, layout.grasp_positions)
    ]


def object_pose_through_arm(layout, i, q):
    """r_i(q_i) of C 3: the object pose implied by arm i's joint angles."""
    kin, a, p_O = layout.kinematics[i], layout.grasp_angles[i], layout.grasp_positions[i]
    r_w = wrist_pose(kin, q)
    theta = r_w[2] - a
    p = _rotate(theta, p_O)
    return np.array([r_w[0] - p[0], r_w[1] - p[1], theta])


def arm_jacobians(layout, x):
    """J_i (3 x n) of every arm's wrist sensor frame."""
    return [arm_jacobian(kin, q) for kin, q in zip(layout.kinematics, _split(layout, x))]


def arm_jacobian_dots(layout, x, xdot):
    """J_i' (3 x n) of every arm."""
    return [arm_jacobian(kin, q, v)[1]
            for kin, q, v in zip(layout.kinematics, _split(layout, x), _split(layout, xdot))]


def _A(J, p):
    """A_i = W_i^{-T} J_i, W_i^{-T} = [[1, 0, p_z], [0, 1, -p_x], [0, 0, 1]] (C 4)."""
    A = J.copy()
    A[0] = J[0] + p[1] * J[2]
    A[1] = J[1] - p[0] * J[2]
    return A


def _A_dot(J, Jdot, p, w):
    """A_i' = (W_i^{-T})' J_i + W_i^{-T} J_i', p' = w (-p_z, p_x); the last
    row of J_i' is zero."""
    pdot = (-w * p[1], w * p[0])
    Ad = Jdot.copy()
    Ad[0] = Jdot[0] + pdot[1] * J[2] + p[1] * Jdot[2]
    Ad[1] = Jdot[1] - pdot[0] * J[2] - p[0] * Jdot[2]
    return Ad


def _W(p):
    """W_i = L_i^T (K 4, planar), T-generic form of ``systems.grasp.grasp_block``."""
    W = np.zeros((3, 3), dtype=_dtype(p))
    W[0, 0] = W[1, 1] = W[2, 2] = 1.0
    W[2, 0], W[2, 1] = -p[1], p[0]
    return W


# --- C 3-4: the constraint ------------------------------------------------------


def alpha(layout, x):
    """alpha(x) = (r_1(q_1) - x_0, r_2(q_2) - x_0) (C 4), angles wrapped."""
    qs = _split(layout, x)
    x0 = x[2 * layout.n : 3 * layout.n]
    parts = []
    for i, q in enumerate(qs[:2]):
        d = object_pose_through_arm(layout, i, q) - x0
        # The angle residual is defined modulo 2 pi (the joint angles are).
        if _is_float(d):
            d[2] = np.angle(np.exp(1j * d[2]))
        parts.append(d)
    return np.concatenate(parts)


def _assemble_alpha_x(blocks, n, dtype, eye):
    out = np.zeros((2 * n, 3 * n), dtype=dtype)
    for i, A in enumerate(blocks):
        out[i * n : (i + 1) * n, i * n : (i + 1) * n] = A
        if eye:
            out[i * n : (i + 1) * n, 2 * n :] = -np.eye(n)
    return out


def constraint_jacobian(layout, x, *, J=None, p=None):
    """alpha_x = [[A_1, 0, -I], [0, A_2, -I]], A_i = W_i^{-T} J_i (C 4), 2n x 3n."""
    J = arm_jacobians(layout, x) if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    return _assemble_alpha_x([_A(J[i], p[i]) for i in range(2)], layout.n, _dtype(x, *J), True)


def constraint_jacobian_dot(layout, x, xdot, *, J=None, Jdot=None, p=None):
    """alpha_x' = [[A_1', 0, 0], [0, A_2', 0]] with
    A_i' = (W_i^{-T})' J_i + W_i^{-T} J_i', p_oci' = phi_i' (-p_z, p_x)."""
    J = arm_jacobians(layout, x) if J is None else J
    Jdot = arm_jacobian_dots(layout, x, xdot) if Jdot is None else Jdot
    p = grasp_vectors(layout, x) if p is None else p
    w = [np.sum(v) for v in _split(layout, xdot)[:2]]
    blocks = [_A_dot(J[i], Jdot[i], p[i], w[i]) for i in range(2)]
    return _assemble_alpha_x(blocks, layout.n, _dtype(x, xdot, *J), False)


def grasp_map(layout, x, *, J=None, p=None):
    """G = [[J_1^T, 0], [0, J_2^T], [-W_1, -W_2]] (C 2), 3n x 2n."""
    n = layout.n
    J = arm_jacobians(layout, x) if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    out = np.zeros((3 * n, 2 * n), dtype=_dtype(x, *J))
    for i in range(2):
        out[i * n : (i + 1) * n, i * n : (i + 1) * n] = J[i].T
        out[2 * n :, i * n : (i + 1) * n] = -_W(p[i])
    return out


def manifold_basis(layout, x, *, J=None, p=None):
    """N = [A_1^{-1}; A_2^{-1}; I] (3n x n): alpha_x N = 0, and x = N z with
    z the object pose error (the reduced coordinates of SPEC §5)."""
    n = layout.n
    Ax = constraint_jacobian(layout, x, J=J, p=p)
    return np.vstack([inv(Ax[:n, :n]), inv(Ax[n:, n : 2 * n]), np.eye(n)])


# --- C 1-2 and C 6-7: the dynamics ---------------------------------------------


def mass_matrix(plant, context, layout, *, closed=True):
    """M = blockdiag(H_1, H_2, M_0) (C 2) in Choi's order (rotor inertia included)."""
    idx = _indices(layout, closed, "v")
    M = plant.CalcMassMatrix(context)
    return M[np.ix_(idx, idx)]


def bias(plant, context, layout, *, closed=True):
    """C = C(q, v) v - tau_g(q) + D v (C 2): every generalized force on the
    chain except actuation and the grasp wrenches."""
    idx = _indices(layout, closed, "v")
    v = plant.GetVelocities(context)
    full = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
    damping = np.zeros(layout.num_velocities)
    for vi, d in zip(layout.arm_v, layout.joint_damping):
        damping[vi] = d
    return (full + damping * v)[idx]


def projector(M, G, alpha_x):
    """P = M^{-1} [I - G (alpha_x M^{-1} G)^{-1} alpha_x M^{-1}] (C 7)."""
    Minv = inv(M)
    MinvG = Minv @ G
    S = inv(alpha_x @ MinvG)
    return Minv - MinvG @ S @ (alpha_x @ Minv)


def velocity_coupling(M, G, alpha_x, alpha_x_dot):
    """R = M^{-1} G (alpha_x M^{-1} G)^{-1} alpha_x' (C 7 corrected, SPEC §5)."""
    MinvG = inv(M) @ G
    return MinvG @ inv(alpha_x @ MinvG) @ alpha_x_dot


@dc.dataclass
class ChainTerms:
    """Every term of C 1-7 at one state (float or AutoDiffXd arrays).

    For the open chain G, alpha_x, alpha_x_dot and W_pinv are None,
    P = M^{-1}, R = 0. ``W_pinv`` is W^+ = W^T (W W^T)^{-1} (K 18) of
    W = [W_1 W_2], with the same grasp vectors as G.
    """

    closed: bool
    x: np.ndarray
    xdot: np.ndarray
    M: np.ndarray
    C: np.ndarray
    J: list
    Jdot: list
    p_oc: list
    G: np.ndarray
    alpha_x: np.ndarray
    alpha_x_dot: np.ndarray
    P: np.ndarray
    R: np.ndarray
    W_pinv: np.ndarray = None

    def accelerations(self, u):
        """x'' = P (u - C) - R x' (C 7); ``u`` has 3n (closed) or 2n entries,
        or 2n for the arms only (the object row is then zero)."""
        u = np.asarray(u)
        if u.shape[0] < self.C.shape[0]:
            u = np.concatenate([u, np.zeros(self.C.shape[0] - u.shape[0])])
        return self.P @ (u - self.C) - self.R @ self.xdot


def chain_terms(plant, context, layout, *, closed=True):
    """Evaluates C 1-7 at the state in ``context``; returns ChainTerms."""
    q, v = plant.GetPositions(context), plant.GetVelocities(context)
    x, xdot = choi_state(layout, q, v, closed=closed)
    M = mass_matrix(plant, context, layout, closed=closed)
    C = bias(plant, context, layout, closed=closed)
    J, Jdot = zip(*[arm_jacobian(kin, q, v) for kin, q, v in
                    zip(layout.kinematics, _split(layout, x), _split(layout, xdot))])
    J, Jdot = list(J), list(Jdot)
    if not closed:
        P = inv(M)
        R = np.zeros_like(P)
        return ChainTerms(False, x, xdot, M, C, J, Jdot, None, None, None, None, P, R)
    p = grasp_vectors(layout, x)
    G = grasp_map(layout, x, J=J, p=p)
    Ax = constraint_jacobian(layout, x, J=J, p=p)
    Axd = constraint_jacobian_dot(layout, x, xdot, J=J, Jdot=Jdot, p=p)
    # Shared factors of P and R (C 7).
    Minv = inv(M)
    MinvG = Minv @ G
    S = inv(Ax @ MinvG)
    P = Minv - MinvG @ S @ (Ax @ Minv)
    R = MinvG @ S @ Axd
    W = -G[2 * layout.n :]
    W_pinv = W.T @ inv(W @ W.T)
    return ChainTerms(True, x, xdot, M, C, J, Jdot, p, G, Ax, Axd, P, R, W_pinv)
