"""Choi's dynamic decoupling by full-state feedback (C 8-12, docs/choi.md): the law as pure functions.

    u = -K_1(x) x' - K_2(x) x + C_hat                                   (C 8)

with x the error from a desired configuration that satisfies alpha = 0, the
bottom block row of K_1 and K_2 zero (the object has no actuator), and the
closed loop (C 9, with the corrected x'' = P (u - C) - R x' of docs/choi.md)

    x'' + (P K_1 + R) x' + P K_2 x = 0.

The gains are recomputed from P and R at every evaluation.

Blocks, their sizes from the chain (systems/choi/closed_chain.py: n_i joints of
arm i, m task dimensions, n_i >= m), x and x' in velocity coordinates (the
object's twist; its pose error the task space's, systems/choi/task_terms.py):

- Diagonal blocks, the user's ``arm_damping`` and ``arm_stiffness``, one
  per joint: k_11 = k_22 = diag(arm_damping), g_11 = g_22 = diag(arm_stiffness)
  for n_i = m; for a redundant arm (n_i > m) the same restricted to the row
  space of J_i plus the self-motion gains N_i^T diag(``self_motion_damping``)
  N_i and N_i^T diag(``self_motion_stiffness``) N_i, N_i = I - J_i^+ J_i
  (systems/choi/redundant_chain.py, docs/redundant_arms.md); on the open
  chain the free arms keep diag(arm_damping), diag(arm_stiffness).
- Object-column blocks, from the user's ``object_damping`` D_o and
  ``object_stiffness`` K_o (m each, the task space's ``object_gain``), a
  task-space spring-damper on the object pose error: the object wrench
  -K_o e_o - D_o e_o' is distributed to the grasps by W^+ (K 17-18) and
  mapped to joint torques by J_i^T, g_i3 = J_i^T (W^+)_i K_o and
  k_i3 = J_i^T (W^+)_i D_o ((W^+)_i the m x m block row of arm i).
- ``decoupling: arm_arm`` (C 10), off-diagonal arm blocks from C 11 as
  corrected by docs/choi.md:
  k_12 = -p_11^{-1}(p_12 k_22 + r_12), k_21 = -p_22^{-1}(p_21 k_11 + r_21),
  g_12 = -p_11^{-1} p_12 g_22,       g_21 = -p_22^{-1} p_21 g_11.
- ``decoupling: arm_object`` (C 12), zeroing (P K_1 + R)_13, (P K_1 + R)_31,
  (P K_2)_13 and (P K_2)_31 instead: the 13 blocks through arm 1's object
  column, k_13 = -p_11^{-1}(p_12 k_23 + r_13), g_13 = -p_11^{-1} p_12 g_23
  (k_23, g_23 from D_o, K_o as above); the 31 blocks do not involve the
  object column at all, (P K_1 + R)_31 = p_31 k_11 + p_32 k_21 + r_31, so they
  take k_21 = -p_32^{-1}(p_31 k_11 + r_31), g_21 = -p_32^{-1} p_31 g_11. This
  is why C 10 and C 12 cannot both hold: both need k_21. C 10 is not
  imposed in this mode (k_12 = g_12 = 0). For a redundant arm 2, p_32 is
  m x n_2 and k_21 is not determined: the mode needs square arms.
- Open chain (no object): x = (q_1, q_2), every off-diagonal block zero.

C_hat: the paper's C_hat = (c_1, c_2, 0) cannot cancel the object's own bias
C_0 (its weight), which then acts as a constant disturbance. Here the arms
also carry it through the grasp: C_hat = (C_1 + J_1^T F'_1, C_2 + J_2^T F'_2, 0)
with F' = W^+ C_0 (so W F' = C_0). Then C_hat - C = G F' lies in
range(G) = null(P), so P (C_hat - C) = 0 at every state and C 9 holds
exactly (with the exact model the controller has of the plant).

The functions are pure and T-generic (float or AutoDiffXd; the matrix ones
also take stacks of states, for the stability analysis); the user's numbers
are a ``ChoiGains`` and ``ChoiDecouplingController`` the ``TemplateSystem``
around them (systems/choi/controller.py).
"""

import numpy as np

from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi.redundant_chain import arm_gain
from coopmanip.systems.choi.task_terms import configuration_error, object_gain

# A @ B for float, AutoDiffXd (in C++) and stacks of matrices.
mm = ck.matmul


def _block(A, i, j, offsets):
    return A[..., offsets[i] : offsets[i + 1], offsets[j] : offsets[j + 1]]


def _set_block(A, i, j, value, offsets):
    A[..., offsets[i] : offsets[i + 1], offsets[j] : offsets[j + 1]] = value


def _grasp_pinv_rows(terms):
    """(W^+)_i, i = 1, 2: the m x m block rows of W^+ = W^T (W W^T)^{-1} (K 18),
    W = [W_1 W_2] with the grasp vectors the chain terms use."""
    m = terms.m
    return [terms.W_pinv[..., :m, :], terms.W_pinv[..., m:, :]]


def object_column(terms, task_gain):
    """[J_i^T (W^+)_i K] for both arms, K = ``object_gain(terms, task_gain)``:
    a task-space gain on the object pose error made into object-column joint
    blocks."""
    D = object_gain(terms, task_gain)
    return [mm(mm(ck.matrix_transpose(J), Wp), D) for J, Wp in zip(terms.J, _grasp_pinv_rows(terms))]


def gain_matrices(terms, gains):
    """K_1, K_2 of C 8 at the state of ``terms`` (size squared: n_1 + n_2 + m
    closed, n_1 + n_2 open; stacks of states give stacks).

    Returns:
        (K_1, K_2), the last block row zero on the closed chain.

    Raises:
        GainError: the gains do not fit the chain (``ChoiGains.check_chain``).
    """
    gains.check_chain(terms.arm_sizes, terms.m)
    o = terms.offsets()
    shape = terms.P.shape[:-2] + (o[-1], o[-1])
    K1 = np.zeros(shape, dtype=terms.P.dtype)
    K2 = np.zeros(shape, dtype=terms.P.dtype)
    if not terms.closed:
        # The free arms: a joint-space spring-damper, with no task to split
        # a redundant arm's joints into row space and self-motion.
        for i in range(2):
            _set_block(K1, i, i, np.diag(np.asarray(gains.arm_damping, dtype=float)), o)
            _set_block(K2, i, i, np.diag(np.asarray(gains.arm_stiffness, dtype=float)), o)
        return K1, K2
    kd = [arm_gain(J, gains.arm_damping, gains.self_motion_damping) for J in terms.J]
    kp = [arm_gain(J, gains.arm_stiffness, gains.self_motion_stiffness) for J in terms.J]
    for i in range(2):
        _set_block(K1, i, i, kd[i], o)
        _set_block(K2, i, i, kp[i], o)
    P, R = terms.P, terms.R
    p = lambda i, j: _block(P, i - 1, j - 1, o)
    r = lambda i, j: _block(R, i - 1, j - 1, o)
    k_obj = object_column(terms, gains.object_damping)
    g_obj = object_column(terms, gains.object_stiffness)
    if gains.decoupling == "arm_arm":
        # C 11 (corrected, docs/choi.md), any block sizes.
        p11_inv, p22_inv = ck.matrix_inverse(p(1, 1)), ck.matrix_inverse(p(2, 2))
        _set_block(K1, 0, 1, -mm(p11_inv, mm(p(1, 2), kd[1]) + r(1, 2)), o)
        _set_block(K1, 1, 0, -mm(p22_inv, mm(p(2, 1), kd[0]) + r(2, 1)), o)
        _set_block(K2, 0, 1, -mm(mm(p11_inv, p(1, 2)), kp[1]), o)
        _set_block(K2, 1, 0, -mm(mm(p22_inv, p(2, 1)), kp[0]), o)
        for i in range(2):
            _set_block(K1, i, 2, k_obj[i], o)
            _set_block(K2, i, 2, g_obj[i], o)
    else:
        # C 12: zero the 13 blocks through arm 1's object column ...
        p11_inv = ck.matrix_inverse(p(1, 1))
        _set_block(K1, 1, 2, k_obj[1], o)
        _set_block(K2, 1, 2, g_obj[1], o)
        _set_block(K1, 0, 2, -mm(p11_inv, mm(p(1, 2), k_obj[1]) + r(1, 3)), o)
        _set_block(K2, 0, 2, -mm(mm(p11_inv, p(1, 2)), g_obj[1]), o)
        # ... and the 31 blocks through k_21, g_21.
        p32_inv = ck.matrix_inverse(p(3, 2))
        _set_block(K1, 1, 0, -mm(p32_inv, mm(p(3, 1), kd[0]) + r(3, 1)), o)
        _set_block(K2, 1, 0, -mm(mm(p32_inv, p(3, 1)), kp[0]), o)
    return K1, K2


def feedforward(terms):
    """C_hat (module docstring) at one state: the arms' bias plus, on the
    closed chain, the torques J_i^T F'_i that carry the object's bias C_0
    through the grasp."""
    o = terms.offsets()
    C = terms.C
    if not terms.closed:
        return C.copy()
    C0 = C[o[2] :]
    rows = _grasp_pinv_rows(terms)
    out = np.zeros_like(C)
    for i in range(2):
        out[o[i] : o[i + 1]] = C[o[i] : o[i + 1]] + mm(terms.J[i].T, mm(rows[i], C0))
    return out


def closed_loop_matrices(terms, K1, K2):
    """(P K_1 + R, P K_2) of C 9."""
    return mm(terms.P, K1) + terms.R, mm(terms.P, K2)


def decoupling_residuals(terms, K1, K2):
    """Frobenius norms of the blocks C 10 and C 12 ask to vanish.

    Returns:
        {"K1_12": ||(P K_1 + R)_12||, "K1_21", "K2_12", "K2_21", "K1_13",
        "K1_31", "K2_13", "K2_31", and "scale": ||P K_1 + R|| + ||P K_2||}
        (floats, or arrays over a stack; the 13 and 31 entries only on the
        closed chain).
    """
    A1, A2 = closed_loop_matrices(terms, K1, K2)
    o = terms.offsets()
    pairs = [(0, 1), (1, 0)] + ([(0, 2), (2, 0)] if terms.closed else [])
    out = {}
    for name, A in (("K1", A1), ("K2", A2)):
        for i, j in pairs:
            out[f"{name}_{i + 1}{j + 1}"] = np.linalg.norm(_block(A, i, j, o), axis=(-2, -1))
    out["scale"] = np.linalg.norm(A1, axis=(-2, -1)) + np.linalg.norm(A2, axis=(-2, -1))
    if A1.ndim == 2:
        out = {k: float(v) for k, v in out.items()}
    return out


def control(terms, gains, x_desired, xdot_desired):
    """u of C 8 for the arms (n_1 + n_2 torques) at the state of ``terms``.

    Args:
        terms: ChainTerms at the measured state.
        gains: ChoiGains.
        x_desired, xdot_desired: the desired configuration and velocity in
            Choi's order, of the same length as terms.x.
    """
    K1, K2 = gain_matrices(terms, gains)
    e = configuration_error(terms, x_desired)
    edot = terms.xdot - xdot_desired
    u = -mm(K1, edot) - mm(K2, e) + feedforward(terms)
    return u[: terms.offsets()[2]]
