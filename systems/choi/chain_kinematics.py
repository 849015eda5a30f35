"""Kinematics of two arms holding one object through their grasps (C 3-4, docs/choi.md).

For Choi's coordinates x = (q_1, q_2, x_0) (``systems.choi.closed_chain``),
x_0 the object's pose vector in the layout's task space
(systems/common/task_space.py), its velocity coordinates the object's twist
(linear first, docs/conventions.md). Per arm, its grasp frame's orientation
R_WG, position p_WG, Jacobian J_i and J_i' from the arm's own kinematics
(``layout.chains``, systems/choi/arm_chains.py); from them the object pose
implied by the arm, R_i = R_WG R_OC^T, p_oci = R_i p_oci^O,
p_i = p_WG - p_oci, so that the identities below hold everywhere, not only
on alpha = 0; the constraint of C 3-4,

    alpha(x) = (r_1(q_1) - x_0, r_2(q_2) - x_0),

the difference taken by the task space (``pose_residual``: planar the angle
wrapped; spatial (p_i - p_0, log(R_i R_0^T)), whose rate at alpha = 0 is the
difference of the twists), its Jacobian in velocity coordinates
alpha_x = [[A_1, 0, -I], [0, A_2, -I]] with A_i = W_i^{-T} J_i (m x n_i) and
alpha_x'; the grasp map G = [[J_1^T, 0], [0, J_2^T], [-W_1, -W_2]] of C 2,
for which alpha_x = blockdiag(L_1^{-1}, L_2^{-1}) G^T; and a basis N of
null(alpha_x) (``manifold_basis``).

Every function accepts float or AutoDiffXd arrays (numpy ``object`` arrays)
and, float, stacks of states x of shape (..., n_1 + n_2 + m): the stability
analysis evaluates a grid of configurations in one pass. ``layout`` is a
``closed_chain.ChainLayout``.
"""

import numpy as np
import pydrake.math as drake_math

from coopmanip.systems.arms import null_space as ns
from coopmanip.systems.common.arrays import element_type


def matrix_transpose(A):
    """A^T of a matrix or of each matrix of a stack."""
    return A.T if A.ndim == 2 else np.swapaxes(A, -1, -2)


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
    """Per arm, its joints' entries of x (..., n_1 + n_2 [+ m])."""
    o = layout.offsets(closed=False)
    return [x[..., o[i] : o[i + 1]] for i in range(2)]


def object_part(layout, x):
    """x_0, the object's entries of x (..., n_1 + n_2 + m)."""
    return x[..., layout.num_arm_joints : layout.size()]


def arm_frames(layout, x, xdot=None):
    """Per arm, (R_WG, p_WG, J_i) of its grasp frame, and J_i' with ``xdot``."""
    qs = split_arms(layout, x)
    if xdot is None:
        return [chain.grasp_pose_and_jacobian(q) for chain, q in zip(layout.chains, qs)]
    vs = split_arms(layout, xdot)
    return [chain.grasp_pose_and_jacobian(q, v) for chain, q, v in zip(layout.chains, qs, vs)]


def _object_through_arm(layout, i, R_WG, p_WG):
    """(R_i, p_i, p_oci): the object orientation and position implied by arm
    i's grasp frame, R_i = R_WG R_OC^T, p_oci = R_i p_oci^O, p_i = p_WG - p_oci."""
    ts = layout.task_space
    R = ts.orientation_from_grasp(R_WG, layout.grasp_orientations[i])
    p_oc = ts.rotate(R, layout.grasp_positions[i])
    return R, p_WG - p_oc, p_oc


def grasp_vectors(layout, x, *, frames=None):
    """p_oci = R_i p_oci^O per arm, R_i through arm i's kinematics."""
    frames = arm_frames(layout, x) if frames is None else frames
    return [_object_through_arm(layout, i, f[0], f[1])[2] for i, f in enumerate(frames)]


def object_pose_through_arm(layout, i, q):
    """r_i(q_i) of C 3, (p_i, R_i): the object pose implied by arm i's joint
    angles (R_i in the task space's terms: planar the angle)."""
    R_WG, p_WG, _ = layout.chains[i].grasp_pose_and_jacobian(q)
    R, p, _ = _object_through_arm(layout, i, R_WG, p_WG)
    return p, R


def arm_jacobians(layout, x):
    """J_i (m x n_i) of every arm's grasp frame."""
    return [f[2] for f in arm_frames(layout, x)]


def arm_jacobians_and_dots(layout, x, xdot):
    """([J_i], [J_i']) of every arm."""
    frames = arm_frames(layout, x, xdot)
    return [f[2] for f in frames], [f[3] for f in frames]


def constraint_block(layout, J, p):
    """A_i = W_i^{-T} J_i (C 4): the object twist seen through arm i is A_i q_i'."""
    return layout.task_space.constraint_block(J, p)


def grasp_block(layout, p):
    """W_i = L_i^T (K 4) of the grasp vector p (T-generic, stacks)."""
    return layout.task_space.grasp_blocks(p)


# --- C 3-4: the constraint ------------------------------------------------------


def alpha(layout, x):
    """alpha(x) = (r_1(q_1) - x_0, r_2(q_2) - x_0) (C 4), the differences the
    task space's (``pose_residual``)."""
    x0 = object_part(layout, x)
    parts = []
    for i, f in enumerate(arm_frames(layout, x)):
        R, p, _ = _object_through_arm(layout, i, f[0], f[1])
        parts.append(layout.task_space.pose_residual(p, R, x0))
    return np.concatenate(parts, axis=-1)


def _assemble_alpha_x(blocks, offsets, m, dtype, eye):
    out = np.zeros(blocks[0].shape[:-2] + (2 * m, offsets[-1]), dtype=dtype)
    for i, A in enumerate(blocks):
        out[..., i * m : (i + 1) * m, offsets[i] : offsets[i + 1]] = A
        if eye:
            out[..., i * m : (i + 1) * m, offsets[2] :] = -np.eye(m)
    return out


def constraint_jacobian(layout, x, *, J=None, p=None):
    """alpha_x = [[A_1, 0, -I], [0, A_2, -I]], A_i = W_i^{-T} J_i (C 4), 2m x (n_1 + n_2 + m)."""
    J = arm_jacobians(layout, x) if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    blocks = [constraint_block(layout, J[i], p[i]) for i in range(2)]
    return _assemble_alpha_x(blocks, layout.offsets(), layout.m, element_type(x, *J), True)


def constraint_jacobian_dot(layout, x, xdot, *, Jdot=None, p=None, J=None):
    """alpha_x' = [[A_1', 0, 0], [0, A_2', 0]] with
    A_i' = (W_i^{-T})' J_i + W_i^{-T} J_i', p_oci' = w_i x p_oci, w_i arm i's
    grasp-frame angular velocity (the task space's ``constraint_block_dot``)."""
    if Jdot is None:
        J_, Jdot = arm_jacobians_and_dots(layout, x, xdot)
        J = J_ if J is None else J
    J = arm_jacobians(layout, x) if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    vs = split_arms(layout, xdot)
    blocks = [layout.task_space.constraint_block_dot(J[i], Jdot[i], p[i], vs[i]) for i in range(2)]
    return _assemble_alpha_x(blocks, layout.offsets(), layout.m, element_type(x, xdot, *Jdot), False)


def grasp_map(layout, x, *, J=None, p=None):
    """G = [[J_1^T, 0], [0, J_2^T], [-W_1, -W_2]] (C 2), (n_1 + n_2 + m) x 2m."""
    o, m = layout.offsets(), layout.m
    J = arm_jacobians(layout, x) if J is None else J
    p = grasp_vectors(layout, x) if p is None else p
    out = np.zeros(J[0].shape[:-2] + (o[3], 2 * m), dtype=element_type(x, *J))
    for i in range(2):
        out[..., o[i] : o[i + 1], i * m : (i + 1) * m] = matrix_transpose(J[i])
        out[..., o[2] :, i * m : (i + 1) * m] = -grasp_block(layout, p[i])
    return out


def manifold_basis(layout, x, *, J=None, p=None):
    """N of null(alpha_x), (n_1 + n_2 + m) x d, d = m + sum_i (n_i - m), in
    blocks of columns (object, self-motion of arm 1, of arm 2):

        N = [[A_1^+, Z_1, 0], [A_2^+, 0, Z_2], [I, 0, 0]],

    A_i^+ the Moore-Penrose inverse (A_i^{-1} for a square A_i: then
    N = [A_1^{-1}; A_2^{-1}; I]) and Z_i an orthonormal basis of null(A_i) =
    null(J_i) (docs/redundant_arms.md). alpha_x N = 0 block by block, N has
    full column rank (its object block is I, the Z_i are orthonormal), and
    x' = N z' with z = (z_o, zeta_1, zeta_2): z_o the object pose error, zeta_i
    arm i's self-motion (the reduced coordinates of docs/choi.md; for n_i = m
    there is none). Square arms: float or AutoDiffXd, stacks; a redundant
    arm's Z_i is an SVD's: float, a stack one state at a time.

    Raises:
        numpy.linalg.LinAlgError: an A_i of a redundant arm has less than
            full row rank (a singular arm: the manifold's dimension changes).
    """
    o, m = layout.offsets(), layout.m
    Ax = constraint_jacobian(layout, x, J=J, p=p)
    A = [Ax[..., :m, o[0] : o[1]], Ax[..., m:, o[1] : o[2]]]
    if layout.arm_sizes == (m, m):
        eye = np.broadcast_to(np.eye(m), Ax.shape[:-2] + (m, m))
        return np.concatenate([matrix_inverse(A[0]), matrix_inverse(A[1]), eye], axis=-2)
    if Ax.ndim > 2:
        flat = [a.reshape((-1,) + a.shape[-2:]) for a in A]
        bases = [_structured_basis([a1, a2], o, m) for a1, a2 in zip(*flat)]
        return np.stack(bases).reshape(Ax.shape[:-2] + bases[0].shape)
    return _structured_basis(A, o, m)


def _structured_basis(A, offsets, m):
    """``manifold_basis`` at one state from the blocks A_i (float)."""
    Z = [ns.null_space_basis(a) for a in A]
    N = np.zeros((offsets[3], m + sum(z.shape[1] for z in Z)))
    column = m
    for i in range(2):
        N[offsets[i] : offsets[i + 1], :m] = ns.pseudo_inverse(A[i])
        N[offsets[i] : offsets[i + 1], column : column + Z[i].shape[1]] = Z[i]
        column += Z[i].shape[1]
    N[offsets[2] :, :m] = np.eye(m)
    return N


def self_motion_columns(layout):
    """Per arm, the columns of ``manifold_basis`` (entries of z) that are its
    self-motion zeta_i (none for a square arm)."""
    m = layout.m
    out, start = [], m
    for n in layout.arm_sizes:
        out.append(np.arange(start, start + n - m))
        start += n - m
    return out
