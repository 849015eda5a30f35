"""The Lyapunov function of Theorem 1 (K 35), and of K 39 and K 41.

V = 1/2 (s_o^T M_o s_o + ds_o^T Gamma_o^-1 ds_o
         + sum_i [s_i^T M_i s_i + ds_i^T Gamma_i^-1 ds_i + eta_i^T Psi_i eta_i])

with ds = sigma^ - sigma. Terms of parameters that are not adapted (K §4,
§5) are zero. Along the closed loop, V' = -s_o^T K_o s_o - s^T K s -
dF^T Omega dF <= 0 (K 36): ``kawasaki_dissipation`` is that right-hand side
without its sign.

For either task space: M_o at every sample is the task space's
(systems/common/task_space.py ``object_mass_matrices``: planar the constant
diag(m, m, I), spatial blockdiag(m I_3, R I_b R^T)); the arms' task-space
inertias are M_i = J^-T H J^-1 (K 8, ``task_space_inertias``).
"""

import numpy as np


def quadratic(x, M):
    """x^T M x per sample: x (N, n), M (n, n) or (N, n, n)."""
    if M.ndim == 2:
        return np.einsum("ni,ij,nj->n", x, M, x)
    return np.einsum("ni,nij,nj->n", x, M, x)


def task_space_inertias(H, J):
    """M_i = J^-T H J^-1 (K 8) at every sample: H (N, n, n), J (N, n, n)."""
    J_inv = np.linalg.inv(J)
    return np.einsum("nji,njk,nkl->nil", J_inv, H, J_inv)


def kawasaki_lyapunov(*, s_o, M_o, dsigma_o, Gamma_o, arms):
    """V of K 35 at every sample.

    Args:
        s_o: (N, m) object residuals.
        M_o: (m, m) true object inertia, or (N, m, m) at every sample.
        dsigma_o: (N, p_o) object estimate errors, or None if not adapted.
        Gamma_o: (p_o,) diagonal of Gamma_o.
        arms: list of dicts with keys s (N, m), M (N, m, m) task-space
            inertia, dsigma (N, p) or None, Gamma (scalar), eta (N, m) or
            None, Psi (m,).
    Returns:
        (N,) values of V.
    """
    V = quadratic(s_o, np.asarray(M_o))
    if dsigma_o is not None:
        V = V + np.sum(dsigma_o**2 / np.asarray(Gamma_o), axis=1)
    for arm in arms:
        V = V + quadratic(arm["s"], arm["M"])
        if arm["dsigma"] is not None:
            V = V + np.sum(arm["dsigma"] ** 2, axis=1) / arm["Gamma"]
        if arm["eta"] is not None:
            V = V + np.sum(arm["eta"] ** 2 * np.asarray(arm["Psi"]), axis=1)
    return 0.5 * V


def kawasaki_dissipation(*, s_o, K_o, arms):
    """-V' of K 36, s_o^T K_o s_o + sum_i [s_i^T K_i s_i + dF_i^T Omega_i dF_i],
    at every sample (0 for K_o if the variant has no K_o s_o term: pass zeros).

    Args:
        s_o: (N, m).  K_o: (m,) diagonal.
        arms: list of dicts with keys s (N, m), K (m,), dF (N, m) or None
            (sensorless), Omega (m,).
    """
    D = np.sum(s_o**2 * np.asarray(K_o), axis=1)
    for arm in arms:
        D = D + np.sum(arm["s"] ** 2 * np.asarray(arm["K"]), axis=1)
        if arm["dF"] is not None:
            D = D + np.sum(arm["dF"] ** 2 * np.asarray(arm["Omega"]), axis=1)
    return D
