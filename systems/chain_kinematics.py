"""Kinematics of two planar arms holding one object through their grasps (C 3-4, docs/choi.md).

For Choi's coordinates x = (q_1, q_2, x_0) (``systems.closed_chain``): the
arms' wrist Jacobians J_i and J_i' (closed forms, those of ``PlanarArm``),
the grasp vectors p_oci = R(theta_i) p_oci^O, taken through arm i's own
kinematics (theta_i = phi_i - grasp angle) so that the identities below hold
everywhere, not only on alpha = 0; the constraint of C 3-4,

    alpha(x) = (r_1(q_1) - x_0, r_2(q_2) - x_0),

r_i(q_i) the object pose seen through arm i's grasp, its Jacobian
alpha_x = [[A_1, 0, -I], [0, A_2, -I]] with A_i = W_i^{-T} J_i and alpha_x';
the grasp map G = [[J_1^T, 0], [0, J_2^T], [-W_1, -W_2]] of C 2, for which
alpha_x = blockdiag(L_1^{-1}, L_2^{-1}) G^T; and N = [A_1^{-1}; A_2^{-1}; I],
a basis of null(alpha_x).

Every function accepts float or AutoDiffXd arrays (numpy ``object`` arrays)
and, float, stacks of states x of shape (..., 3n): the stability analysis
evaluates a grid of configurations in one pass. ``layout`` is a
``closed_chain.ChainLayout``.
"""

import numpy as np
import pydrake.math as drake_math


def _dtype(*arrays):
    """object if any of the arrays holds AutoDiffXd, else float (a loop,
    not ``np.asarray`` on each: this runs a dozen times a control tick)."""
    for a in arrays:
        if getattr(a, "dtype", None) == object:
            return object
    return float


def _is_float(*arrays):
    return _dtype(*arrays) is float


def matrix_transpose(A):
    """A^T of a matrix or of each matrix of a stack."""
    return A.T if A.ndim == 2 else np.swapaxes(A, -1, -2)


def _last_axis(parts):
    """np.stack(parts, axis=-1), faster for scalars (the per-tick case)."""
    out = np.array(parts)
    return out if out.ndim == 1 else np.moveaxis(out, 0, -1)


def matmul(A, B):
    """A @ B. For AutoDiffXd matrices (numpy ``object`` arrays) Drake's
    ``matmul``, which multiplies in C++: numpy's loop over Python objects is
    about 4 times slower on a 9 x 9 product (the linearization's cost)."""
    if (A.dtype == object or B.dtype == object) and A.ndim == 2 and B.ndim <= 2:
        return drake_math.matmul(A, B) if B.ndim == 2 else drake_math.matmul(A, B[:, None])[:, 0]
    return A @ B


def matrix_inverse(A):
    """A^{-1} of a float matrix (or a stack of them) or of an AutoDiffXd
    matrix (Drake's ``inv``, which carries the gradient)."""
    A = np.asarray(A)
    return np.linalg.inv(A) if A.dtype != object else drake_math.inv(A)


# --- arm kinematics through the grasp ----------------------------------------


def split_arms(layout, x):
    """Per arm, its joints' entries of x (..., 3n or 2n)."""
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
        for q, a, p in zip(split_arms(layout, x), layout.grasp_angles, layout.grasp_positions)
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
    return [arm_jacobian(kin, q) for kin, q in zip(layout.kinematics, split_arms(layout, x))]


def arm_jacobian_dots(layout, x, xdot):
    """J_i' (3 x n) of every arm."""
    return [arm_jacobian(kin, q, v)[1]
            for kin, q, v in zip(layout.kinematics, split_arms(layout, x), split_arms(layout, xdot))]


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
    qs = split_arms(layout, x)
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
    w = [v.sum(axis=-1) for v in split_arms(layout, xdot)[:2]]
    blocks = [_grasp_constraint_block_dot(Jdot[i], p[i], w[i]) for i in range(2)]
    return _assemble_alpha_x(blocks, layout.n, _dtype(x, xdot, *Jdot), False)


def grasp_map(layout, x, *, J=None, p=None):
    """G = [[J_1^T, 0], [0, J_2^T], [-W_1, -W_2]] (C 2), 3n x 2n."""
    n = layout.n
    J = arm_jacobians(layout, x) if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    out = np.zeros(J[0].shape[:-2] + (3 * n, 2 * n), dtype=_dtype(x, *J))
    for i in range(2):
        out[..., i * n : (i + 1) * n, i * n : (i + 1) * n] = matrix_transpose(J[i])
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
