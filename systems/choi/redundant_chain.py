"""What redundant arms (n_i > m) add to Choi's chain: the self-motion gains and the modes' labels (docs/redundant_arms.md).

The chain itself is written for any block sizes (systems/choi/closed_chain.py:
P and R; systems/choi/chain_kinematics.py: the manifold basis
N = [[A_1^+, Z_1, 0], [A_2^+, 0, Z_2], [I, 0, 0]] of dimension
d = m + sum_i (n_i - m), z = (z_o, zeta_1, zeta_2)). Here:

- the arm gains of C 8 for n_i > m (``arm_gain``): the scenario's joint-space
  gain restricted to the row space of J_i, (J_i^+ J_i)^T diag(k) (J_i^+ J_i)
  (= diag(k) for n_i = m), plus the self-motion gain N_i^T diag(k_s) N_i,
  N_i = I - J_i^+ J_i: a joint-space stiffness or damping that acts on the
  self-motion only (N_i Z_i = Z_i, N_i A_i^+ = 0, so in N^T K N it meets zeta_i
  alone). With k_s = 0 the zeta_i columns of K_2 N and K_1 N vanish: zeta is
  free, a double zero eigenvalue per self-motion coordinate, marginal (the
  mechanism of the zero-object-gain finding, docs/choi.md). J^+ = J^T (J J^T)^-1
  by the normal equations, for float and AutoDiffXd alike (the controller
  is converted for Drake's ``Linearize``; cond(J J^T) = cond(J)^2, about 30
  for the Panda pair).
- the labels of the reduced loop's modes (``labelled_modes``): participation
  factors (Perez-Arriaga, Verghese & Schweppe, 1982) of the state matrix
  A = [[0, I], [-K_r, -D_r]] in the coordinates (z, z'): with right
  eigenvectors V and left ones L = V^-1, mode k's participation in the
  self-motion coordinates (zeta and zeta') is sum_{j in zeta, zeta'} Re(L_kj V_jk);
  they sum to 1 over all coordinates. A mode is "self_motion" if that is more
  than 1/2, else "object". With the arm_arm decoupling the object rows of K_r
  and D_r do not involve zeta (to rounding, tests/test_redundant_choi.py), so
  A is block triangular and the participations are 0 or 1. The
  eigenvectors' kinetic-energy share in the self-motion subspace is no
  label: an object mode drags the self-motion along (measured: an object
  mode of the Panda pair with 65 % of its energy there).
"""

import functools
from typing import NamedTuple

import numpy as np
import pydrake.math as drake_math


def _mm(A, B):
    if A.dtype == object and A.ndim == 2 and B.ndim == 2:
        return drake_math.matmul(A, B)
    return A @ B


def _swap(A):
    return np.swapaxes(A, -1, -2)


def row_space_projector(J):
    """J^+ J (n x n) of a full-row-rank J (m x n, or stacks), J^+ = J^T (J J^T)^-1."""
    J_T = _swap(J)
    JJ_T = _mm(J, J_T)
    inverse = drake_math.inv(JJ_T) if JJ_T.dtype == object else np.linalg.inv(JJ_T)
    return _mm(J_T, _mm(inverse, J))


def arm_gain(J, gain, self_motion_gain=()):
    """An arm's diagonal block of K_1 or K_2 (module docstring): diag(gain) for a
    square J; for n > m, (J^+ J)^T diag(gain) (J^+ J) + N^T diag(k_s) N,
    N = I - J^+ J (k_s = ``self_motion_gain``, n entries, or none: zero)."""
    n = J.shape[-1]
    if n == J.shape[-2]:
        return _diagonal(tuple(gain))
    k = np.asarray(gain, dtype=float)
    T = row_space_projector(J)
    out = _mm(_swap(T) * k, T)
    if len(self_motion_gain):
        N = np.eye(n) - T
        out = out + _mm(_swap(N) * np.asarray(self_motion_gain, dtype=float), N)
    return out


@functools.lru_cache(maxsize=64)
def _diagonal(gain):
    """diag(gain), read-only, made once per gain (the control tick asks four times)."""
    D = np.diag(np.asarray(gain, dtype=float))
    D.setflags(write=False)
    return D


class LabelledModes(NamedTuple):
    """The reduced loop's eigenvalues with their self-motion participations and labels."""

    eigenvalues: np.ndarray  # 2d, sorted by real part, then imaginary part
    self_motion_participation: np.ndarray  # sum over zeta, zeta' of Re(L_kj V_jk)
    labels: np.ndarray  # "object" or "self_motion"

    def of(self, label):
        """The eigenvalues labelled ``label``."""
        return self.eigenvalues[self.labels == label]


def second_order_state_matrix(K, D):
    """[[0, I], [-K, -D]] of z'' + D z' + K z = 0 (or a stack of them)."""
    d = K.shape[-1]
    A = np.zeros(K.shape[:-2] + (2 * d, 2 * d))
    A[..., :d, d:] = np.eye(d)
    A[..., d:, :d], A[..., d:, d:] = -K, -D
    return A


def labelled_modes(K_r, D_r, self_motion_columns):
    """Eigenvalues of [[0, I], [-K_r, -D_r]] (one reduced loop) with each mode's
    participation in the self-motion coordinates (the entries
    ``self_motion_columns`` of z) and its label (module docstring)."""
    d = K_r.shape[0]
    eigenvalues, V = np.linalg.eig(second_order_state_matrix(K_r, D_r))
    order = np.lexsort((eigenvalues.imag, eigenvalues.real))
    eigenvalues, V = eigenvalues[order], V[:, order]
    S = np.asarray(self_motion_columns, dtype=int)
    if len(S) == 0:
        participation = np.zeros(2 * d)
    else:
        rows = np.concatenate([S, d + S])
        # Rows of V^-1 are the left eigenvectors scaled so that L V = I. At a
        # double zero (zero self-motion gains) V is near-singular (cond 1e8
        # measured for two Pandas), yet the block-triangular structure keeps
        # the sums 0 or 1 to 1e-9 (measured).
        L = np.linalg.inv(V)
        participation = np.einsum("kj,jk->k", L[:, rows], V[rows, :]).real
    labels = np.where(participation > 0.5, "self_motion", "object")
    return LabelledModes(eigenvalues=eigenvalues, self_motion_participation=participation, labels=labels)


def stack_modes(K_r, D_r, self_motion_columns):
    """(eigenvalues, labels) of a stack of reduced loops (…, d, d): sorted by real part, then
    imaginary part, and labelled as ``labelled_modes`` does; without self-motion coordinates
    (square arms) every mode is an object mode and the eigenvalues come from one batched call."""
    if len(self_motion_columns) == 0:
        # numpy orders complex numbers by real part, then imaginary part.
        eigenvalues = np.sort(np.linalg.eigvals(second_order_state_matrix(K_r, D_r)), axis=-1)
        return eigenvalues, np.full(eigenvalues.shape, "object")
    flat_K, flat_D = K_r.reshape((-1,) + K_r.shape[-2:]), D_r.reshape((-1,) + D_r.shape[-2:])
    modes = [labelled_modes(k, d, self_motion_columns) for k, d in zip(flat_K, flat_D)]
    shape = K_r.shape[:-2] + (2 * K_r.shape[-1],)
    return (np.array([mode.eigenvalues for mode in modes]).reshape(shape),
            np.array([mode.labels for mode in modes]).reshape(shape))
