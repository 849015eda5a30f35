"""The Lyapunov function of Theorem 1 (K 35), and of K 39 and K 41.

V = 1/2 (s_o^T M_o s_o + ds_o^T Gamma_o^-1 ds_o
         + sum_i [s_i^T M_i s_i + ds_i^T Gamma_i^-1 ds_i + eta_i^T Psi_i eta_i])

with ds = sigma^ - sigma. Terms of parameters that are not adapted (K §4,
§5) are zero. Along the closed loop, V' = -s_o^T K_o s_o - s^T K s -
dF^T Omega dF <= 0 (K 36).
"""

import numpy as np


def quadratic(x, M):
    """x^T M x per sample: x (N, n), M (n, n) or (N, n, n)."""
    if M.ndim == 2:
        return np.einsum("ni,ij,nj->n", x, M, x)
    return np.einsum("ni,nij,nj->n", x, M, x)


def kawasaki_lyapunov(*, s_o, M_o, dsigma_o, Gamma_o, arms):
    """V of K 35 at every sample.

    Args:
        s_o: (N, 3) object residuals.
        M_o: (3, 3) true object inertia.
        dsigma_o: (N, 2) object estimate errors, or None if not adapted.
        Gamma_o: (2,) diagonal of Gamma_o.
        arms: list of dicts with keys s (N, 3), M (N, 3, 3) task-space inertia,
            dsigma (N, p) or None, Gamma (scalar), eta (N, 3) or None, Psi (3,).
    Returns:
        (N,) values of V.
    """
    V = quadratic(s_o, M_o)
    if dsigma_o is not None:
        V = V + np.sum(dsigma_o**2 / np.asarray(Gamma_o), axis=1)
    for arm in arms:
        V = V + quadratic(arm["s"], arm["M"])
        if arm["dsigma"] is not None:
            V = V + np.sum(arm["dsigma"] ** 2, axis=1) / arm["Gamma"]
        if arm["eta"] is not None:
            V = V + np.sum(arm["eta"] ** 2 * np.asarray(arm["Psi"]), axis=1)
    return 0.5 * V
