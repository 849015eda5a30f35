"""Stability of Choi's closed loop at rest (C 9, C 13-23, docs/choi.md): pure algebra.

At a configuration on the constraint manifold, at rest (x' = 0), R = 0 and
the r_ij terms of k_12, k_21 vanish, and P (C_hat - C) = 0 at every state
(``systems.choi_controller``), so the loop of C 9 linearized there is

    x'' = -P K_1 x' - P K_2 x.

With x = N z, N the basis of null(alpha_x) of
``systems.choi.chain_kinematics.manifold_basis`` (N = [A_1^{-1}; A_2^{-1}; I]
for n_i = m; z the object pose error in velocity coordinates, and a
redundant arm's self-motion) and range(P) in range(N)
(``systems.choi.closed_chain``):

    z'' + D_r z' + K_r z = 0,   K_r = N^+ P K_2 N,   D_r = N^+ P K_1 N,

whose eigenvalues are those of [[0, I], [-K_r, -D_r]] (2d, d = m +
sum_i (n_i - m): 6 planar, 12 spatial, 16 for two 7-joint arms). Open chain:
x = (q_1, q_2), K_r = M^{-1} K_2, D_r = M^{-1} K_1 (2 (n_1 + n_2)).

The Lyapunov condition is C 13-23 as corrected by docs/choi.md, on that reduced
loop: K_d = diag(D_r), K_p = diag(K_r) (the diagonal entries), Q the rest,
so ||Q|| <= lambda_2 (||z|| + ||z'||) with
lambda_2 = max(||K_r - K_p||_2, ||D_r - K_d||_2); lambda_d, lambda_p the
least diagonal entries of K_d, K_p, lambda_3 = max(2, max diag K_d),
Lambda_2 = lambda_d min(lambda_p, 1) / (2 lambda_3), certified iff
lambda_d > 0, lambda_p > 0 and lambda_2 < Lambda_2. The units are SI (m and
rad in z), and the split is coordinate dependent: the condition is a
sufficient one in these coordinates.

The verdict from eigenvalues: "asymptotically_stable" (every real part
< 0), "marginally_stable" (none > 0, some = 0: |Re| below
``MARGINAL_FLOOR``, so the error does not decay; with repeated zeros it can
drift), "unstable".

Every function takes one configuration or a stack of them (leading axes).
"""

import numpy as np

from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi.decoupling import closed_loop_matrices

# |Re(lambda)| below max(MARGINAL_FLOOR, MARGINAL_TOLERANCE * max |lambda|)
# counts as zero. The floor (1/s: a time constant over 100 s, longer than any
# run here) covers the square-root sensitivity of repeated zero eigenvalues:
# with the object gains zero, K_r is ~1e-12 (rounding) and its eigenvalues
# ~1e-6; Drake's, with the compliant welds, ~1e-3.
MARGINAL_TOLERANCE = 1e-6
MARGINAL_FLOOR = 1e-2

# The residuals (``choi_controller.decoupling_residuals``) each decoupling
# makes vanish; on the open chain all of them.
IMPOSED_RESIDUALS = {
    "arm_arm": ("K1_12", "K1_21", "K2_12", "K2_21"),
    "arm_object": ("K1_13", "K1_31", "K2_13", "K2_31"),
}


def reduced_closed_loop(terms, K1, K2, layout=None):
    """(K_r, D_r, leak) of the loop linearized at rest (module docstring).

    ``leak`` is ||(I - N N^+) P K N|| / ||P K N||: how far the closed-loop
    matrices leave the manifold (rounding level if range(P) is in
    null(alpha_x)); 0 on the open chain.
    """
    A1, A2 = closed_loop_matrices(terms, K1, K2)
    if not terms.closed:
        return A2, A1, np.zeros(A1.shape[:-2]) if A1.ndim > 2 else 0.0
    N = ck.manifold_basis(layout, terms.x, J=terms.J, p=terms.p_oc)
    # N^+ = (N^T N)^{-1} N^T: N has full column rank (its last block is I).
    N_T = np.swapaxes(N, -1, -2)
    N_pinv = np.linalg.solve(N_T @ N, N_T)
    KN, DN = A2 @ N, A1 @ N

    def relative_leak(AN):
        off = np.linalg.norm(AN - N @ (N_pinv @ AN), axis=(-2, -1))
        return off / np.maximum(np.linalg.norm(AN, axis=(-2, -1)), 1e-300)

    leak = np.maximum(relative_leak(KN), relative_leak(DN))
    return N_pinv @ KN, N_pinv @ DN, float(leak) if leak.ndim == 0 else leak


def lyapunov_condition(K, D):
    """docs/choi.md's corrected C 13-23 sufficient condition for z'' + D z' + K z = 0.

    Returns:
        {"lambda_d", "lambda_p", "lambda_3", "lambda_2", "Lambda_2",
        "certified"}: floats and a bool for one (K, D), arrays for stacks.
    """
    kd = np.diagonal(D, axis1=-2, axis2=-1).real
    kp = np.diagonal(K, axis1=-2, axis2=-1).real
    lam_d, lam_p = kd.min(axis=-1), kp.min(axis=-1)
    lam_3 = np.maximum(2.0, kd.max(axis=-1))

    def off_diagonal_norm(A, diagonal):
        # ||Q||_2 = sqrt(largest eigenvalue of Q^T Q) (eigvalsh: faster than
        # the SVD on stacks, equal to rounding).
        Q = A.real - diagonal[..., None] * np.eye(A.shape[-1])
        return np.sqrt(np.maximum(np.linalg.eigvalsh(np.swapaxes(Q, -1, -2) @ Q)[..., -1], 0.0))

    lam_2 = np.maximum(off_diagonal_norm(K, kp), off_diagonal_norm(D, kd))
    Lambda_2 = lam_d * np.minimum(lam_p, 1.0) / (2.0 * lam_3)
    certified = (lam_d > 0) & (lam_p > 0) & (lam_2 < Lambda_2)
    out = {"lambda_d": lam_d, "lambda_p": lam_p, "lambda_3": lam_3, "lambda_2": lam_2,
           "Lambda_2": Lambda_2, "certified": certified}
    if np.ndim(lam_d) == 0:
        out = {k: (bool(v) if k == "certified" else float(v)) for k, v in out.items()}
    return out


def verdicts_of(eigenvalues):
    """(verdicts, max_real_parts) of continuous-time eigenvalues along the
    last axis: arrays of strings and floats over the leading axes."""
    eigenvalues = np.asarray(eigenvalues)
    max_real = eigenvalues.real.max(axis=-1)
    tol = np.maximum(MARGINAL_FLOOR, MARGINAL_TOLERANCE * np.abs(eigenvalues).max(axis=-1))
    verdicts = np.where(max_real > tol, "unstable",
                        np.where(max_real < -tol, "asymptotically_stable", "marginally_stable"))
    return verdicts, max_real


def verdict_of(eigenvalues):
    """(verdict, max_real_part) of one set of continuous-time eigenvalues."""
    verdict, max_real = verdicts_of(eigenvalues)
    return str(verdict), float(max_real)


def max_imposed_residual(residuals, *, closed, decoupling):
    """The largest residual the gains make vanish (``IMPOSED_RESIDUALS``; on
    the open chain every one), absolute (divide by ``residuals["scale"]``
    for the relative one)."""
    keys = [k for k in residuals if k != "scale" and (not closed or k in IMPOSED_RESIDUALS[decoupling])]
    return np.max([residuals[k] for k in keys], axis=0)
