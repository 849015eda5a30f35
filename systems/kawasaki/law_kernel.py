"""K 25-29 for one square arm compiled (numba), for arms whose regressor has a
compiled form (systems/arms/regressor_kernel.py: the symbolic regressor).

The numpy form in terms.py ``adaptive_law_terms`` is a dozen small matrix
products and the regressor; each numpy call on a 3-vector costs about a
microsecond, more inside a running diagram than in a loop of its own. This
is the same arithmetic in one compiled call:

    s     = J q' - r'_ir                                 (K 26)
    q'_r  = J^-1 r'_ir,  q''_r = J^-1 (r''_ir - J' q'_r)
    Y_q   = Y_q(q, q', q'_r, q''_r)
    tau   = Y_q sigma^ + J^T (F_i^d - K_i s)               (K 26, K 29)
    rate  = -Gamma_i Y_q^T J^-1 s                         (K 28)

``tests/test_law_kernel.py`` checks it against the numpy form to 1e-12 of
each term's scale. Compiled once per installation (``cache=True``, see
regressor_kernel.py).
"""

import numba
import numpy as np

from coopmanip.systems.arms.regressor_kernel import evaluate_regressor
from coopmanip.systems.common.arrays import contiguous


# A x as a loop: numba's own ``@`` calls BLAS through scipy, which the
# project does not depend on. Aᵀ x is the same loop on the transposed view,
# summed in the same order as numpy's.
@numba.njit(cache=True)
def _product(A, x):
    y = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            y[i] += A[i, j] * x[j]
    return y


@numba.njit(cache=True)
def _square_law(entry, config, rate, coefficient, config_factors, rate_factors, num_inertial, q, v, J, J_dot, J_inv,
                rd_r, rdd_r, F_d, sigma, K, Gamma):
    s = _product(J, v) - rd_r
    qd_r = _product(J_inv, rd_r)
    qdd_r = _product(J_inv, rdd_r - _product(J_dot, qd_r))
    Y = evaluate_regressor(entry, config, rate, coefficient, config_factors, rate_factors, num_inertial, q, v, qd_r,
                         qdd_r)
    tau = _product(Y, sigma) + _product(J.T, F_d - K * s)
    adaptation_rate = -Gamma * _product(Y.T, _product(J_inv, s))
    return s, tau, adaptation_rate, Y


def square_law(compiled, q, v, jacobians, rd_r, rdd_r, F_d, sigma, K, Gamma):
    """(s, tau, adaptation rate, Y_q) of K 25-29 (module docstring) for the
    arm of ``compiled`` (a regressor_kernel.CompiledRegressor), with
    ``jacobians`` = (J, J', J^-1) at (q, v)."""
    p = compiled.polynomial
    J, J_dot, J_inv = jacobians
    return _square_law(p.entry, p.config, p.rate, p.coefficient, p.config_factors, p.rate_factors,
                       compiled.num_inertial, contiguous(q), contiguous(v), contiguous(J), contiguous(J_dot),
                       contiguous(J_inv), contiguous(rd_r), contiguous(rdd_r), contiguous(F_d), contiguous(sigma),
                       contiguous(K), float(Gamma))
