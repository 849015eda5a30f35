"""Two planar arms and one object as a closed kinematic chain (C 1-7, docs/choi.md).

Pure functions over a ``MultibodyPlant`` at a context (double or AutoDiffXd)
and over Choi's coordinates

    x = (q_1, q_2, x_0)  (3n = 9),  x' = (q_1', q_2', x_0'),

x_0 = (x, z, theta) the object pose (docs/conventions.md). They give the terms of C 2

    M(x) x'' = u - C(x, x') + G(x) F,

with M = blockdiag(H_1, H_2, M_0), C the bias (Coriolis, gravity and joint
damping: everything but actuation and grasp forces), F = (F_1, F_2) the
grasp wrenches **on the arms** (Choi's sign, opposite of Kawasaki's), and

    G = [[J_1^T, 0], [0, J_2^T], [-L_1^T, -L_2^T]],  L_i^T = W_i (K 4);

the constraint of C 3-4, alpha(x) = (r_1(q_1) - x_0, r_2(q_2) - x_0) with
r_i(q_i) the object pose seen through arm i's grasp, its Jacobian
alpha_x = [[A_1, 0, -I], [0, A_2, -I]] with A_i = W_i^{-T} J_i, and alpha_x'
(needs J_i' as a matrix); and the constrained dynamics of C 6-7 as
corrected by docs/choi.md,

    x'' = P (u - C) - R x',
    P = M^{-1} [I - G (alpha_x M^{-1} G)^{-1} alpha_x M^{-1}],
    R = M^{-1} G (alpha_x M^{-1} G)^{-1} alpha_x'.

The grasp vector p_oci = R(theta_i) p_oci^O is taken through arm i's own
kinematics (theta_i = phi_i - grasp angle), so that alpha_x =
blockdiag(L_1^{-1}, L_2^{-1}) G^T holds everywhere, not only on the manifold
alpha = 0; then P G = 0 identically, P is symmetric and P = N (N^T M N)^{-1}
N^T with N = [A_1^{-1}; A_2^{-1}; I] a basis of null(alpha_x).

The open chain (two free arms, no object) has x = (q_1, q_2), P = M^{-1} and
R = 0 (docs/choi.md).

Every function here accepts float or AutoDiffXd arrays (numpy ``object``
arrays), and the kinematic and algebraic ones (everything after
``chain_terms_from``'s inputs: Jacobians, G, alpha_x, P, R, N) also stacks
of states, x of shape (..., 3n), float only: the stability analysis
evaluates a grid of configurations in one pass. Nothing is cached and
nothing is mutated except the context given to ``set_choi_state`` or
``mass_matrices``.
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


def _dtype(*arrays):
    """object if any of the arrays holds AutoDiffXd, else float (a loop,
    not ``np.asarray`` on each: this runs a dozen times a control tick)."""
    for a in arrays:
        if getattr(a, "dtype", None) == object:
            return object
    return float


def _is_float(*arrays):
    return _dtype(*arrays) is float


def _transpose(A):
    return A.T if A.ndim == 2 else np.swapaxes(A, -1, -2)


def _last_axis(parts):
    """np.stack(parts, axis=-1), faster for scalars (the per-tick case)."""
    out = np.array(parts)
    return out if out.ndim == 1 else np.moveaxis(out, 0, -1)


def matrix_inverse(A):
    """A^{-1} of a float matrix (or a stack of them) or of an AutoDiffXd
    matrix (Drake's ``inv``, which carries the gradient)."""
    A = np.asarray(A)
    return np.linalg.inv(A) if A.dtype != object else drake_math.inv(A)


# --- arm kinematics through the grasp ----------------------------------------


def _split(layout, x):
    n = layout.n
    return [x[..., i * n : (i + 1) * n] for i in range(len(layout.arm_names))]


def wrist_pose(kin, q):
    """(x, z, phi) of arm ``kin``'s wrist sensor frame (T-generic)."""
    phi = np.asarray(q).cumsum(axis=-1)
    L = np.asarray(kin.lengths, dtype=float)
    return _last_axis([kin.base[0] + np.cos(phi) @ L, kin.base[1] + np.sin(phi) @ L, phi[..., -1]])


def _rotate(theta, p):
    c, s = np.cos(theta), np.sin(theta)
    return _last_axis([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]])


# tail.T for n joints: tail[j, k] = 1 for k >= j, so that column j of J
# sums the links j..n-1 (made once per n: this runs every control tick).
_TAIL_T = {}


def _tail_transpose(n):
    if n not in _TAIL_T:
        _TAIL_T[n] = np.tril(np.ones((n, n)))
    return _TAIL_T[n]


def arm_jacobian(kin, q, v=None):
    """J (3 x n) of the wrist sensor frame, and J' if ``v`` is given.

    The same closed forms as ``PlanarArm.jacobian`` / ``jacobian_dot``
    (column j is (-(z_t - z_j), x_t - x_j, 1)), written once for both and
    for float or AutoDiffXd.
    """
    n = len(kin.lengths)
    phi = np.asarray(q).cumsum(axis=-1)
    L = np.asarray(kin.lengths, dtype=float)
    lx, lz = L * np.cos(phi), L * np.sin(phi)
    tail_T = _tail_transpose(n)
    dtype = _dtype(q) if v is None else _dtype(q, v)
    J = np.empty(np.shape(q)[:-1] + (3, n), dtype=dtype)
    J[..., 0, :], J[..., 1, :], J[..., 2, :] = -(lz @ tail_T), lx @ tail_T, 1.0
    if v is None:
        return J
    w = np.asarray(v).cumsum(axis=-1)
    Jdot = np.empty(J.shape, dtype=dtype)
    Jdot[..., 0, :], Jdot[..., 1, :], Jdot[..., 2, :] = -((lx * w) @ tail_T), -((lz * w) @ tail_T), 0.0
    return J, Jdot


def grasp_vectors(layout, x):
    """p_oci = R(theta_i) p_oci^O per arm, theta_i through arm i's kinematics."""
    return [
        _rotate(q.sum(axis=-1) - a, p)
        for q, a, p in zip(_split(layout, x), layout.grasp_angles, layout.grasp_positions)
    ]


def object_pose_through_arm(layout, i, q):
    """r_i(q_i) of C 3: the object pose implied by arm i's joint angles."""
    kin, a, p_O = layout.kinematics[i], layout.grasp_angles[i], layout.grasp_positions[i]
    r_w = wrist_pose(kin, q)
    theta = r_w[..., 2] - a
    p = _rotate(theta, p_O)
    return _last_axis([r_w[..., 0] - p[..., 0], r_w[..., 1] - p[..., 1], theta])


def arm_jacobians(layout, x):
    """J_i (3 x n) of every arm's wrist sensor frame."""
    return [arm_jacobian(kin, q) for kin, q in zip(layout.kinematics, _split(layout, x))]


def arm_jacobian_dots(layout, x, xdot):
    """J_i' (3 x n) of every arm."""
    return [arm_jacobian(kin, q, v)[1]
            for kin, q, v in zip(layout.kinematics, _split(layout, x), _split(layout, xdot))]


def grasp_constraint_block(J, p):
    """A_i = W_i^{-T} J_i, W_i^{-T} = [[1, 0, p_z], [0, 1, -p_x], [0, 0, 1]]
    (C 4): the object twist seen through arm i is A_i q_i'. (The last row of
    a planar arm's J_i is ones.)"""
    A = J.copy()
    A[..., 0, :] += p[..., 1, None]
    A[..., 1, :] -= p[..., 0, None]
    return A


def _grasp_constraint_block_dot(Jdot, p, w):
    """A_i' = (W_i^{-T})' J_i + W_i^{-T} J_i' with p' = w (-p_z, p_x); the
    last row of J_i is ones, that of J_i' zero."""
    Ad = Jdot.copy()
    Ad[..., 0, :] += np.asarray(w * p[..., 0])[..., None]
    Ad[..., 1, :] += np.asarray(w * p[..., 1])[..., None]
    return Ad


def _W(p):
    """W_i = L_i^T (K 4, planar), T-generic form of ``systems.grasp.grasp_block``."""
    W = np.zeros(np.shape(p)[:-1] + (3, 3), dtype=_dtype(p))
    W[..., 0, 0] = W[..., 1, 1] = W[..., 2, 2] = 1.0
    W[..., 2, 0], W[..., 2, 1] = -p[..., 1], p[..., 0]
    return W


# --- C 3-4: the constraint ------------------------------------------------------


def alpha(layout, x):
    """alpha(x) = (r_1(q_1) - x_0, r_2(q_2) - x_0) (C 4), angles wrapped."""
    qs = _split(layout, x)
    x0 = x[..., 2 * layout.n : 3 * layout.n]
    parts = []
    for i, q in enumerate(qs[:2]):
        d = object_pose_through_arm(layout, i, q) - x0
        # The angle residual is defined modulo 2 pi (the joint angles are).
        if _is_float(d):
            d[..., 2] = np.angle(np.exp(1j * d[..., 2]))
        parts.append(d)
    return np.concatenate(parts, axis=-1)


def _assemble_alpha_x(blocks, n, dtype, eye):
    out = np.zeros(blocks[0].shape[:-2] + (2 * n, 3 * n), dtype=dtype)
    for i, A in enumerate(blocks):
        out[..., i * n : (i + 1) * n, i * n : (i + 1) * n] = A
        if eye:
            out[..., i * n : (i + 1) * n, 2 * n :] = -np.eye(n)
    return out


def constraint_jacobian(layout, x, *, J=None, p=None):
    """alpha_x = [[A_1, 0, -I], [0, A_2, -I]], A_i = W_i^{-T} J_i (C 4), 2n x 3n."""
    J = arm_jacobians(layout, x) if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    blocks = [grasp_constraint_block(J[i], p[i]) for i in range(2)]
    return _assemble_alpha_x(blocks, layout.n, _dtype(x, *J), True)


def constraint_jacobian_dot(layout, x, xdot, *, Jdot=None, p=None):
    """alpha_x' = [[A_1', 0, 0], [0, A_2', 0]] with
    A_i' = (W_i^{-T})' J_i + W_i^{-T} J_i', p_oci' = phi_i' (-p_z, p_x)."""
    Jdot = arm_jacobian_dots(layout, x, xdot) if Jdot is None else Jdot
    p = grasp_vectors(layout, x) if p is None else p
    w = [v.sum(axis=-1) for v in _split(layout, xdot)[:2]]
    blocks = [_grasp_constraint_block_dot(Jdot[i], p[i], w[i]) for i in range(2)]
    return _assemble_alpha_x(blocks, layout.n, _dtype(x, xdot, *Jdot), False)


def grasp_map(layout, x, *, J=None, p=None):
    """G = [[J_1^T, 0], [0, J_2^T], [-W_1, -W_2]] (C 2), 3n x 2n."""
    n = layout.n
    J = arm_jacobians(layout, x) if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    out = np.zeros(J[0].shape[:-2] + (3 * n, 2 * n), dtype=_dtype(x, *J))
    for i in range(2):
        out[..., i * n : (i + 1) * n, i * n : (i + 1) * n] = _transpose(J[i])
        out[..., 2 * n :, i * n : (i + 1) * n] = -_W(p[i])
    return out


def manifold_basis(layout, x, *, J=None, p=None):
    """N = [A_1^{-1}; A_2^{-1}; I] (3n x n): alpha_x N = 0, and x = N z with
    z the object pose error (the reduced coordinates of docs/choi.md)."""
    n = layout.n
    Ax = constraint_jacobian(layout, x, J=J, p=p)
    eye = np.broadcast_to(np.eye(n), Ax.shape[:-2] + (n, n))
    return np.concatenate([matrix_inverse(Ax[..., :n, :n]), matrix_inverse(Ax[..., n:, n : 2 * n]), eye],
                          axis=-2)


# --- C 1-2 and C 6-7: the dynamics ---------------------------------------------


def mass_matrix(plant, context, layout, *, closed=True):
    """M = blockdiag(H_1, H_2, M_0) (C 2) in Choi's order (rotor inertia included)."""
    idx = _indices(layout, closed, "v")
    M = plant.CalcMassMatrix(context)
    return M[np.ix_(idx, idx)]


def mass_matrices(plant, context, layout, X, *, closed=True):
    """M (C 2) at every configuration of the stack X (..., 3n) (float): the
    positions are written into ``context`` one after the other."""
    X = np.asarray(X, dtype=float)
    idx_q, idx_v = _indices(layout, closed, "q"), _indices(layout, closed, "v")
    q = np.array(plant.GetPositions(context))
    flat = X.reshape(-1, X.shape[-1])
    out = np.empty((len(flat), plant.num_velocities(), plant.num_velocities()))
    for k, x in enumerate(flat):
        q[idx_q] = x
        plant.SetPositions(context, q)
        out[k] = plant.CalcMassMatrix(context)
    return out[:, idx_v[:, None], idx_v[None, :]].reshape(X.shape[:-1] + (len(idx_v), len(idx_v)))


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


@dc.dataclass
class ChainTerms:
    """Every term of C 1-7 at one state, or at a stack of states (float or
    AutoDiffXd arrays, leading dimensions the stack's).

    For the open chain G, alpha_x, alpha_x_dot and W_pinv are None,
    P = M^{-1}, R = 0. ``W_pinv`` is W^+ = W^T (W W^T)^{-1} (K 18) of
    W = [W_1 W_2], with the same grasp vectors as G. ``C`` is None where the
    caller did not need the bias (the linearization at rest).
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
        """x'' = P (u - C) - R x' (C 7) at one state; ``u`` has 3n (closed)
        or 2n entries, or 2n for the arms only (the object row is then zero)."""
        u = np.asarray(u)
        if u.shape[0] < self.C.shape[0]:
            u = np.concatenate([u, np.zeros(self.C.shape[0] - u.shape[0])])
        return self.P @ (u - self.C) - self.R @ self.xdot


def chain_terms_from(layout, x, xdot, M, C=None, *, closed=True):
    """C 1-7 from the state (x, x') and the plant's M and C in Choi's order
    (one state, or stacks with M of shape (..., 3n, 3n)); returns ChainTerms."""
    J, Jdot = zip(*[arm_jacobian(kin, q, v) for kin, q, v in
                    zip(layout.kinematics, _split(layout, x), _split(layout, xdot))])
    J, Jdot = list(J), list(Jdot)
    Minv = matrix_inverse(M)
    if not closed:
        return ChainTerms(False, x, xdot, M, C, J, Jdot, None, None, None, None, Minv, np.zeros_like(Minv))
    p = grasp_vectors(layout, x)
    G = grasp_map(layout, x, J=J, p=p)
    Ax = constraint_jacobian(layout, x, J=J, p=p)
    Axd = constraint_jacobian_dot(layout, x, xdot, Jdot=Jdot, p=p)
    # C 7, corrected (docs/choi.md), with the shared factors computed once:
    # P = M^{-1} [I - G S alpha_x M^{-1}], R = M^{-1} G S alpha_x',
    # S = (alpha_x M^{-1} G)^{-1}.
    MinvG = Minv @ G
    S = matrix_inverse(Ax @ MinvG)
    P = Minv - MinvG @ S @ (Ax @ Minv)
    R = MinvG @ S @ Axd
    W = -G[..., 2 * layout.n :, :]
    W_pinv = _transpose(W) @ matrix_inverse(W @ _transpose(W))
    return ChainTerms(True, x, xdot, M, C, J, Jdot, p, G, Ax, Axd, P, R, W_pinv)


def chain_terms(plant, context, layout, *, closed=True):
    """Evaluates C 1-7 at the state in ``context``; returns ChainTerms."""
    q, v = plant.GetPositions(context), plant.GetVelocities(context)
    x, xdot = choi_state(layout, q, v, closed=closed)
    M = mass_matrix(plant, context, layout, closed=closed)
    C = bias(plant, context, layout, closed=closed)
    return chain_terms_from(layout, x, xdot, M, C, closed=closed)
