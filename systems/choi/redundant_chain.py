"""Choi's closed chain with redundant arms, n_i ≥ m (C 1–11 extended; docs/redundant_arms.md): pure algebra.

x = (q_1, q_2, x_0) has n_1 + n_2 + m velocity coordinates; the constraint
Jacobian (C 3–4) α_x = [[A_1, 0, −I], [0, A_2, −I]], A_i = W_i⁻ᵀ J_i (m × n_i),
has rank 2m, so the manifold α = 0 has dimension d = m + Σ_i (n_i − m): the
object's motion plus each arm's self-motion.

Basis of null(α_x) (``manifold_basis``), in blocks of columns
(object, self-motion of arm 1, self-motion of arm 2):

    N = [[A_1⁺, Z_1, 0],
         [A_2⁺, 0,  Z_2],
         [I,    0,  0 ]],

A_i⁺ = A_iᵀ (A_i A_iᵀ)⁻¹ the Moore–Penrose inverse (= J_i⁺ W_iᵀ) and Z_i an
orthonormal basis of null(A_i) = null(J_i) (SVD). α_x N = 0 block by block,
and N has full column rank (its object block is I, the Z_i are orthonormal).
This structured form is chosen over an orthonormal basis of ker α_x because
(a) for n_i = m it is today's N = [A_1⁻¹; A_2⁻¹; I] exactly (Z_i empty), so
the reduced coordinates z = (z_o, ζ_1, ζ_2) keep their meaning (z_o the object
pose error), and (b) the ζ_i are each arm's self-motion by construction,
which is what labels the modes. The eigenvalues do not depend on the basis
(another basis N T gives K_r and D_r similar through T).

P and R are C 6–7 as corrected by docs/choi.md, for any block sizes:

    P = M⁻¹ [I − G (α_x M⁻¹ G)⁻¹ α_x M⁻¹],   R = M⁻¹ G (α_x M⁻¹ G)⁻¹ α̇_x,

and P = N (Nᵀ M N)⁻¹ Nᵀ for any basis N of null(α_x) (α_x = blockdiag(W_i⁻ᵀ) Gᵀ).

Gains (C 8), arm_arm decoupling (C 10–11 as corrected, block sizes n_1, n_2):

- arm diagonal blocks: the scenario's joint-space gains restricted to the
  row space of J_i, (J_i⁺J_i)ᵀ diag(k) (J_i⁺J_i) (= diag(k) for n_i = m),
  plus the self-motion gains N_iᵀ diag(k_s) N_i, N_i = I − J_i⁺J_i: a
  joint-space stiffness or damping that acts on the self-motion only
  (N_i Z_i = Z_i, N_i A_i⁺ = 0, so in Nᵀ K N it meets ζ_i alone);
- object columns k_i3 = J_iᵀ (W⁺)_i D_o, g_i3 = J_iᵀ (W⁺)_i K_o (as today);
- k_12 = −p_11⁻¹(p_12 k_22 + r_12), k_21 = −p_22⁻¹(p_21 k_11 + r_21),
  g_12 = −p_11⁻¹ p_12 g_22, g_21 = −p_22⁻¹ p_21 g_11. p_ii = N_i M_r⁻¹ N_iᵀ
  (N_i arm i's rows of N, full row rank) is positive definite for n_i ≥ m.

Reduced loop at rest (R = 0 there; systems/choi/stability.py's argument):
x = N z, z̈ + D_r ż + K_r z = 0 with K_r = N⁺ P K_2 N, D_r = N⁺ P K_1 N, and,
since P = N M_r⁻¹ Nᵀ (M_r = Nᵀ M N), M_r z̈ + Nᵀ K_1 N ż + Nᵀ K_2 N z = 0.
With k_s = 0 the ζ_i columns of K_2 N and K_1 N vanish (g_ii Z_i = 0, and
g_21 Z_1 = −p_22⁻¹ p_21 g_11 Z_1 = 0): ζ is free, a double zero eigenvalue
per self-motion coordinate, marginal (the mechanism of the zero-object-gain
finding, docs/choi.md).

Labels (``labelled_modes``): participation factors (Pérez-Arriaga, Verghese &
Schweppe, 1982) of the state matrix A = [[0, I], [−K_r, −D_r]] in the
coordinates (z, ż): with right eigenvectors V and left ones L = V⁻¹, mode k's
participation in the self-motion coordinates (ζ and ζ̇) is
Σ_{j ∈ ζ, ζ̇} Re(L_kj V_jk); they sum to 1 over all coordinates. A mode is
"self_motion" if that is more than ½, else "object". With the arm_arm
decoupling the object rows of K_r and D_r do not involve ζ (to rounding,
tests/test_redundant_choi.py), so A is block triangular and the
participations are 0 or 1: the object modes' left eigenvectors have no ζ part,
the self-motion modes' right eigenvectors no object part (the object stays
still). The eigenvectors' kinetic-energy share in the self-motion subspace is
no label: an object mode drags the self-motion along (measured: an object
mode of the Panda pair with 65 % of its energy there).

Every function takes one configuration (float numpy).
"""

from typing import NamedTuple

import numpy as np

from coopmanip.systems.arms import null_space as ns


class ManifoldBasis(NamedTuple):
    """N of null(α_x) and what its columns are (module docstring)."""

    N: np.ndarray  # (n_1 + n_2 + m) × d
    A_pinv: tuple  # A_i⁺ (n_i × m)
    Z: tuple  # Z_i (n_i × (n_i − m)), orthonormal
    m: int

    @property
    def arm_sizes(self):
        return tuple(A.shape[0] for A in self.A_pinv)

    @property
    def dimension(self):
        """d = m + Σ (n_i − m)."""
        return self.N.shape[1]

    @property
    def self_motion_columns(self):
        """The columns of N (entries of z) that are self-motion coordinates ζ."""
        return np.arange(self.m, self.dimension)

    def arm_self_motion_columns(self, i):
        """The entries of z that are arm i's ζ_i."""
        start = self.m + sum(Z.shape[1] for Z in self.Z[:i])
        return np.arange(start, start + self.Z[i].shape[1])


def _offsets(arm_sizes, m):
    n1, n2 = arm_sizes
    return (0, n1, n1 + n2, n1 + n2 + m)


def constraint_jacobian(A_blocks):
    """α_x = [[A_1, 0, −I], [0, A_2, −I]] (C 4), 2m × (n_1 + n_2 + m)."""
    A1, A2 = (np.asarray(A, dtype=float) for A in A_blocks)
    m = A1.shape[0]
    o = _offsets((A1.shape[1], A2.shape[1]), m)
    out = np.zeros((2 * m, o[3]))
    out[:m, o[0] : o[1]] = A1
    out[m:, o[1] : o[2]] = A2
    out[:m, o[2] :] = out[m:, o[2] :] = -np.eye(m)
    return out


def grasp_map(J_blocks, W_blocks):
    """G = [[J_1ᵀ, 0], [0, J_2ᵀ], [−W_1, −W_2]] (C 2), (n_1 + n_2 + m) × 2m."""
    J1, J2 = (np.asarray(J, dtype=float) for J in J_blocks)
    m = J1.shape[0]
    o = _offsets((J1.shape[1], J2.shape[1]), m)
    out = np.zeros((o[3], 2 * m))
    out[o[0] : o[1], :m] = J1.T
    out[o[1] : o[2], m:] = J2.T
    out[o[2] :, :m], out[o[2] :, m:] = -np.asarray(W_blocks[0]), -np.asarray(W_blocks[1])
    return out


def manifold_basis(A_blocks):
    """The structured basis N of null(α_x) (module docstring); returns ManifoldBasis.

    Raises:
        numpy.linalg.LinAlgError: an A_i has less than full row rank (a
            singular arm: the manifold's dimension changes there).
    """
    A_blocks = [np.asarray(A, dtype=float) for A in A_blocks]
    m = A_blocks[0].shape[0]
    A_pinv = tuple(ns.pseudo_inverse(A) for A in A_blocks)
    Z = tuple(ns.null_space_basis(A) for A in A_blocks)
    sizes = tuple(A.shape[1] for A in A_blocks)
    o = _offsets(sizes, m)
    d = m + sum(z.shape[1] for z in Z)
    N = np.zeros((o[3], d))
    column = m
    for i in range(2):
        N[o[i] : o[i + 1], :m] = A_pinv[i]
        N[o[i] : o[i + 1], column : column + Z[i].shape[1]] = Z[i]
        column += Z[i].shape[1]
    N[o[2] :, :m] = np.eye(m)
    return ManifoldBasis(N=N, A_pinv=A_pinv, Z=Z, m=m)


def constrained_dynamics(M, G, alpha_x, alpha_x_dot):
    """(P, R) of C 7 as corrected (module docstring), for any block sizes."""
    M_inv = np.linalg.inv(np.asarray(M, dtype=float))
    M_inv_G = M_inv @ G
    S = np.linalg.inv(alpha_x @ M_inv_G)
    return M_inv - M_inv_G @ S @ (alpha_x @ M_inv), M_inv_G @ S @ alpha_x_dot


def task_projected_gain(J, gains):
    """(J⁺J)ᵀ diag(k) (J⁺J): a joint-space gain restricted to J's row space
    (= diag(k) for a square J)."""
    J = np.asarray(J, dtype=float)
    rows = ns.pseudo_inverse(J) @ J
    return rows.T @ (np.asarray(gains, dtype=float)[:, None] * rows)


def self_motion_gain(J, gains):
    """N_iᵀ diag(k_s) N_i, N_i = I − J⁺J: a joint-space gain on the self-motion
    only (zero for a square J)."""
    J = np.asarray(J, dtype=float)
    N = ns.null_space_projector(J, ns.pseudo_inverse(J))
    return N.T @ (np.asarray(gains, dtype=float)[:, None] * N)


def object_columns(J_blocks, W_blocks, task_gain):
    """[J_i^T (W⁺)_i K] for both arms: a task-space gain K (m × m) on the object
    pose error shared by W⁺ = Wᵀ(W Wᵀ)⁻¹ (K 17–18) and mapped by J_iᵀ."""
    W = np.hstack([np.asarray(Wi, dtype=float) for Wi in W_blocks])
    m = W.shape[0]
    W_pinv = W.T @ np.linalg.inv(W @ W.T)
    return [np.asarray(J_blocks[i], dtype=float).T @ W_pinv[i * m : (i + 1) * m] @ task_gain for i in range(2)]


def arm_arm_gains(P, R, arm_sizes, m, *, damping, stiffness, object_damping, object_stiffness):
    """K_1, K_2 of C 8 with the arm_arm decoupling (C 11 corrected), any block sizes.

    Args:
        P, R: C 7's matrices (n_1 + n_2 + m square).
        arm_sizes: (n_1, n_2).  m: the task dimension.
        damping, stiffness: per arm, its diagonal block (n_i × n_i): k_ii, g_ii.
        object_damping, object_stiffness: per arm, its object-column block
            (n_i × m): k_i3, g_i3 (``object_columns``).

    Returns:
        (K_1, K_2), the object's block row zero.
    """
    o = _offsets(arm_sizes, m)

    def block(A, i, j):
        return A[o[i] : o[i + 1], o[j] : o[j + 1]]

    K1, K2 = np.zeros((o[3], o[3])), np.zeros((o[3], o[3]))
    for i in range(2):
        K1[o[i] : o[i + 1], o[i] : o[i + 1]] = damping[i]
        K2[o[i] : o[i + 1], o[i] : o[i + 1]] = stiffness[i]
        K1[o[i] : o[i + 1], o[2] :] = object_damping[i]
        K2[o[i] : o[i + 1], o[2] :] = object_stiffness[i]
    for i, j in ((0, 1), (1, 0)):
        p_ii_inv = np.linalg.inv(block(P, i, i))
        K1[o[i] : o[i + 1], o[j] : o[j + 1]] = -p_ii_inv @ (block(P, i, j) @ damping[j] + block(R, i, j))
        K2[o[i] : o[i + 1], o[j] : o[j + 1]] = -p_ii_inv @ block(P, i, j) @ stiffness[j]
    return K1, K2


def reduced_closed_loop(P, K1, K2, R, N):
    """(K_r, D_r, leak) of the loop at rest: K_r = N⁺ P K_2 N, D_r = N⁺ (P K_1 + R) N
    (R = 0 at rest), leak = ||(I − N N⁺) P K N|| / ||P K N|| (rounding when
    range(P) ⊂ null(α_x))."""
    N_pinv = np.linalg.solve(N.T @ N, N.T)
    KN, DN = P @ K2 @ N, (P @ K1 + R) @ N

    def leak(AN):
        return np.linalg.norm(AN - N @ (N_pinv @ AN)) / max(np.linalg.norm(AN), 1e-300)

    return N_pinv @ KN, N_pinv @ DN, max(leak(KN), leak(DN))


class LabelledModes(NamedTuple):
    """The reduced loop's eigenvalues with their self-motion participations and labels."""

    eigenvalues: np.ndarray  # 2d, sorted by real part, then imaginary part
    self_motion_participation: np.ndarray  # Σ over ζ, ζ̇ of Re(L_kj V_jk)
    labels: np.ndarray  # "object" or "self_motion"

    def of(self, label):
        """The eigenvalues labelled ``label``."""
        return self.eigenvalues[self.labels == label]


def second_order_state_matrix(K, D):
    """[[0, I], [−K, −D]] of z̈ + D ż + K z = 0."""
    d = K.shape[0]
    A = np.zeros((2 * d, 2 * d))
    A[:d, d:] = np.eye(d)
    A[d:, :d], A[d:, d:] = -K, -D
    return A


def labelled_modes(K_r, D_r, basis):
    """Eigenvalues of [[0, I], [−K_r, −D_r]] with each mode's participation in the
    self-motion coordinates and its label (module docstring)."""
    d = K_r.shape[0]
    eigenvalues, V = np.linalg.eig(second_order_state_matrix(K_r, D_r))
    order = np.lexsort((eigenvalues.imag, eigenvalues.real))
    eigenvalues, V = eigenvalues[order], V[:, order]
    S = basis.self_motion_columns
    if len(S) == 0:
        participation = np.zeros(2 * d)
    else:
        rows = np.concatenate([S, d + S])
        # Rows of V⁻¹ are the left eigenvectors scaled so that L V = I. At a
        # double zero (zero self-motion gains) V is near-singular (cond 1e8
        # measured for two Pandas), yet the block-triangular structure keeps
        # the sums 0 or 1 to 1e-9 (measured).
        L = np.linalg.inv(V)
        participation = np.einsum("kj,jk->k", L[:, rows], V[rows, :]).real
    labels = np.where(participation > 0.5, "self_motion", "object")
    return LabelledModes(eigenvalues=eigenvalues, self_motion_participation=participation, labels=labels)
