"""Kinematics of two arms holding one object through their grasps, planar or spatial (C 3-4, docs/choi.md).

For Choi's coordinates x = (q_1, q_2, x_0) (``systems.closed_chain``), the
task space of the layout (systems/common/task_space.py: planar m = 3, spatial m = 6)
deciding what x_0 is: planar (x, z, theta); spatial the configuration
(p, roll, pitch, yaw), its velocity coordinates the twist (v, w) in the world,
linear first (6 numbers, docs/conventions.md). Per arm: the grasp-frame
Jacobians J_i and J_i' (planar: closed forms, those of ``PlanarArm``;
spatial: the station's kinematics object for float, the product of
exponentials of systems/choi/spatial_chain_kinematics.py for AutoDiffXd), the
grasp vectors p_oci = R_i p_oci^O, taken through arm i's own kinematics (R_i
the object orientation implied by the wrist) so that the identities below
hold everywhere, not only on alpha = 0; the constraint of C 3-4,

    alpha(x) = (r_1(q_1) - x_0, r_2(q_2) - x_0),

r_i(q_i) the object pose seen through arm i's grasp (spatial: the difference
is (p_i - p_0, log(R_i R_0^T)), whose rate at alpha = 0 is the difference of
the twists), its Jacobian in velocity coordinates
alpha_x = [[A_1, 0, -I], [0, A_2, -I]] with A_i = W_i^{-T} J_i and alpha_x';
the grasp map G = [[J_1^T, 0], [0, J_2^T], [-W_1, -W_2]] of C 2, for which
alpha_x = blockdiag(L_1^{-1}, L_2^{-1}) G^T; and N = [A_1^{-1}; A_2^{-1}; I],
a basis of null(alpha_x).

Every function accepts float or AutoDiffXd arrays (numpy ``object`` arrays)
and, float, stacks of states x of shape (..., 2n + m): the stability
analysis evaluates a grid of configurations in one pass. ``layout`` is a
``closed_chain.ChainLayout``.
"""

import numpy as np
import pydrake.math as drake_math

from coopmanip.systems.choi import spatial_chain_kinematics as sk
from coopmanip.systems.common import rotations
from coopmanip.systems.common.task_space import PLANAR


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
    """Per arm, its joints' entries of x (..., 2n + m or 2n)."""
    n = layout.n
    return [x[..., i * n : (i + 1) * n] for i in range(len(layout.arm_names))]


def object_part(layout, x):
    """x_0, the object's entries of x (..., 2n + m)."""
    return x[..., 2 * layout.n : 2 * layout.n + layout.m]


def wrist_pose(kin, q):
    """(x, z, phi) of planar arm ``kin``'s wrist sensor frame (T-generic)."""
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
    """J (3 x n) of a planar arm's wrist sensor frame, and J' if ``v`` is given.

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


def _spatial_arm(layout, i, q, v=None):
    """(R_WG, p_WG, J) of spatial arm i's grasp frame at q, and J' with ``v``.

    Float: the station's kinematics object (Pinocchio; a stack one state at a
    time); AutoDiffXd: the arm's product of exponentials (the same numbers to
    rounding, tests/test_spatial_choi.py).
    """
    if not _is_float(q) or (v is not None and not _is_float(v)):
        chain = layout.chains[i]
        R, p = chain.pose(q)
        J = chain.pose_and_jacobian(q)[2] if v is None else chain.jacobian_and_dot(q, v)
        return (R, p, J) if v is None else (R, p, *J)
    kin = layout.kinematics[i]
    q = np.asarray(q, dtype=float)
    if q.ndim > 1:
        qs = q.reshape(-1, q.shape[-1])
        vs = [None] * len(qs) if v is None else np.asarray(v, dtype=float).reshape(qs.shape)
        parts = [_spatial_arm(layout, i, qk, vk) for qk, vk in zip(qs, vs)]
        return tuple(np.stack(c).reshape(q.shape[:-1] + c[0].shape) for c in zip(*parts))
    X = kin.pose(q)
    out = (X.rotation().matrix(), X.translation(), kin.jacobian(q))
    return out if v is None else out + (kin.jacobian_dot(q, v),)


def _spatial_object_through_arm(layout, i, q):
    """(R_i, p_i, p_oci): the object orientation and position implied by arm
    i's grasp frame, R_i = R_WG R_OC^T, p_oci = R_i p_oci^O, p_i = p_WG - p_oci."""
    R_WG, p_WG, _ = _spatial_arm(layout, i, q)
    R = R_WG @ layout.grasp_rotations[i].T
    p_oc = R @ layout.grasp_positions[i]
    return R, p_WG - p_oc, p_oc


def grasp_vectors(layout, x):
    """p_oci = R_i p_oci^O per arm, R_i through arm i's kinematics."""
    qs = split_arms(layout, x)
    if layout.task_space is not PLANAR:
        return [_spatial_object_through_arm(layout, i, q)[2] for i, q in enumerate(qs)]
    return [
        _rotate(q.sum(axis=-1) - a, p)
        for q, a, p in zip(qs, layout.grasp_angles, layout.grasp_positions)
    ]


def object_pose_through_arm(layout, i, q):
    """r_i(q_i) of C 3: the object pose implied by arm i's joint angles;
    planar (x, z, theta), spatial (p_i, R_i)."""
    if layout.task_space is not PLANAR:
        R, p, _ = _spatial_object_through_arm(layout, i, q)
        return p, R
    kin, a, p_O = layout.kinematics[i], layout.grasp_angles[i], layout.grasp_positions[i]
    r_w = wrist_pose(kin, q)
    theta = r_w[..., 2] - a
    p = _rotate(theta, p_O)
    return _last_axis([r_w[..., 0] - p[..., 0], r_w[..., 1] - p[..., 1], theta])


def arm_jacobians(layout, x):
    """J_i (m x n) of every arm's grasp frame."""
    qs = split_arms(layout, x)
    if layout.task_space is not PLANAR:
        return [_spatial_arm(layout, i, q)[2] for i, q in enumerate(qs)]
    return [arm_jacobian(kin, q) for kin, q in zip(layout.kinematics, qs)]


def arm_jacobians_and_dots(layout, x, xdot):
    """([J_i], [J_i']) of every arm."""
    qs, vs = split_arms(layout, x), split_arms(layout, xdot)
    if layout.task_space is not PLANAR:
        pairs = [_spatial_arm(layout, i, q, v)[2:] for i, (q, v) in enumerate(zip(qs, vs))]
    else:
        pairs = [arm_jacobian(kin, q, v) for kin, q, v in zip(layout.kinematics, qs, vs)]
    J, Jdot = zip(*pairs)
    return list(J), list(Jdot)


def arm_jacobian_dots(layout, x, xdot):
    """J_i' (m x n) of every arm."""
    return arm_jacobians_and_dots(layout, x, xdot)[1]


def grasp_constraint_block(J, p):
    """Planar A_i = W_i^{-T} J_i, W_i^{-T} = [[1, 0, p_z], [0, 1, -p_x], [0, 0, 1]]
    (C 4): the object twist seen through arm i is A_i q_i'. (The last row of
    a planar arm's J_i is ones.)"""
    A = J.copy()
    A[..., 0, :] += p[..., 1, None]
    A[..., 1, :] -= p[..., 0, None]
    return A


def _grasp_constraint_block_dot(Jdot, p, w):
    """Planar A_i' = (W_i^{-T})' J_i + W_i^{-T} J_i' with p' = w (-p_z, p_x); the
    last row of J_i is ones, that of J_i' zero."""
    Ad = Jdot.copy()
    Ad[..., 0, :] += np.asarray(w * p[..., 0])[..., None]
    Ad[..., 1, :] += np.asarray(w * p[..., 1])[..., None]
    return Ad


def constraint_block(layout, J, p):
    """A_i = W_i^{-T} J_i (C 4) in the layout's task space (spatial:
    W_i^{-T} = [[I, p^], [0, I]], so A_i = (J_v + p x J_w, J_w))."""
    if layout.task_space is PLANAR:
        return grasp_constraint_block(J, p)
    return sk.grasp_constraint_block(J, p)


def grasp_block(layout, p):
    """W_i = L_i^T (K 4) of the grasp vector p (T-generic, stacks)."""
    return _W(p) if layout.task_space is PLANAR else sk.grasp_block(p)


def _W(p):
    """W_i = L_i^T (K 4, planar), T-generic form of ``systems.grasp.grasp_block``."""
    W = np.zeros(np.shape(p)[:-1] + (3, 3), dtype=_dtype(p))
    W[..., 0, 0] = W[..., 1, 1] = W[..., 2, 2] = 1.0
    W[..., 2, 0], W[..., 2, 1] = -p[..., 1], p[..., 0]
    return W


# --- C 3-4: the constraint ------------------------------------------------------


def alpha(layout, x):
    """alpha(x) = (r_1(q_1) - x_0, r_2(q_2) - x_0) (C 4); planar angles
    wrapped, spatial (p_i - p_0, log(R_i R_0^T))."""
    qs = split_arms(layout, x)
    x0 = object_part(layout, x)
    parts = []
    if layout.task_space is not PLANAR:
        R0_T = matrix_transpose(rotations.rpy_matrix(x0[..., 3:6]))
        for i, q in enumerate(qs[:2]):
            p, R = object_pose_through_arm(layout, i, q)
            parts.append(np.concatenate([p - x0[..., :3], rotations.rotation_log(R @ R0_T)], axis=-1))
        return np.concatenate(parts, axis=-1)
    for i, q in enumerate(qs[:2]):
        d = object_pose_through_arm(layout, i, q) - x0
        # The angle residual is defined modulo 2 pi (the joint angles are).
        if _is_float(d):
            d[..., 2] = np.angle(np.exp(1j * d[..., 2]))
        parts.append(d)
    return np.concatenate(parts, axis=-1)


def _assemble_alpha_x(blocks, n, m, dtype, eye):
    out = np.zeros(blocks[0].shape[:-2] + (2 * m, 2 * n + m), dtype=dtype)
    for i, A in enumerate(blocks):
        out[..., i * m : (i + 1) * m, i * n : (i + 1) * n] = A
        if eye:
            out[..., i * m : (i + 1) * m, 2 * n :] = -np.eye(m)
    return out


def constraint_jacobian(layout, x, *, J=None, p=None):
    """alpha_x = [[A_1, 0, -I], [0, A_2, -I]], A_i = W_i^{-T} J_i (C 4), 2m x (2n + m)."""
    J = arm_jacobians(layout, x) if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    blocks = [constraint_block(layout, J[i], p[i]) for i in range(2)]
    return _assemble_alpha_x(blocks, layout.n, layout.m, _dtype(x, *J), True)


def constraint_jacobian_dot(layout, x, xdot, *, Jdot=None, p=None, J=None):
    """alpha_x' = [[A_1', 0, 0], [0, A_2', 0]] with
    A_i' = (W_i^{-T})' J_i + W_i^{-T} J_i', p_oci' = w_i x p_oci (planar
    phi_i' (-p_z, p_x)), w_i arm i's grasp-frame angular velocity."""
    if Jdot is None:
        J_, Jdot = arm_jacobians_and_dots(layout, x, xdot)
        J = J_ if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    vs = split_arms(layout, xdot)[:2]
    if layout.task_space is PLANAR:
        w = [v.sum(axis=-1) for v in vs]
        blocks = [_grasp_constraint_block_dot(Jdot[i], p[i], w[i]) for i in range(2)]
    else:
        J = arm_jacobians(layout, x) if J is None else J
        blocks = [sk.grasp_constraint_block_dot(J[i], Jdot[i], p[i], vs[i]) for i in range(2)]
    return _assemble_alpha_x(blocks, layout.n, layout.m, _dtype(x, xdot, *Jdot), False)


def grasp_map(layout, x, *, J=None, p=None):
    """G = [[J_1^T, 0], [0, J_2^T], [-W_1, -W_2]] (C 2), (2n + m) x 2m."""
    n, m = layout.n, layout.m
    J = arm_jacobians(layout, x) if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    out = np.zeros(J[0].shape[:-2] + (2 * n + m, 2 * m), dtype=_dtype(x, *J))
    for i in range(2):
        out[..., i * n : (i + 1) * n, i * m : (i + 1) * m] = matrix_transpose(J[i])
        out[..., 2 * n :, i * m : (i + 1) * m] = -grasp_block(layout, p[i])
    return out


def manifold_basis(layout, x, *, J=None, p=None):
    """N = [A_1^{-1}; A_2^{-1}; I] ((2n + m) x m): alpha_x N = 0, and x' = N z'
    with z the object pose error (the reduced coordinates of docs/choi.md)."""
    n, m = layout.n, layout.m
    Ax = constraint_jacobian(layout, x, J=J, p=p)
    eye = np.broadcast_to(np.eye(m), Ax.shape[:-2] + (m, m))
    return np.concatenate([matrix_inverse(Ax[..., :m, :n]), matrix_inverse(Ax[..., m:, n : 2 * n]), eye],
                          axis=-2)
