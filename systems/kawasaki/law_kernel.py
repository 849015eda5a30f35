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

``square_step`` is the same law with K 23 inside the call: the task space's
compiled arm reference (``TaskSpace.arm_reference_kernel``; the planar one,
systems/common/planar_reference_kernel.py) and the force terms of K 23 formed
in it from their parts (``FORCE_TERMS``), where terms.py ``arm_law`` would
take them through arm_reference_terms and adaptive_law_terms: fewer calls
from Python on the control tick (benchmarks/README.md). It is that path's
arithmetic in that order (tests/test_fast_paths.py: equal bit for bit).
"""

import numba
import numpy as np

from coopmanip.systems.arms import regressor_kernel
from coopmanip.systems.arms.regressor_kernel import evaluate_regressor
from coopmanip.systems.common import planar_reference_kernel
from coopmanip.systems.common.arrays import contiguous
from coopmanip.systems.common.kernel_cache import follow_dependencies
from coopmanip.systems.common.planar_reference_kernel import arm_reference as planar_arm_reference

# How K 23 takes the force loop this tick (the arm controller's fault
# handling decides): no force terms; Omega dF + Psi eta with its rate
# Omega dF' + Psi dF; the correction held, Psi eta with rate 0; or terms
# formed outside (the return ramp's blend).
NO_FORCE_TERMS, FORCE_TERMS, HELD_FORCE_TERMS, GIVEN_FORCE_TERMS = range(4)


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


@numba.njit(cache=True)
def _planar_square_step(entry, config, rate, coefficient, config_factors, rate_factors, num_inertial, q, v, J,
                        J_dot, J_inv, r, r_dot, r_d, r_d_dot, a_d, rho, p_object, force_mode, Omega, Psi, dF,
                        dF_rate, eta, given_term, given_rate, F_d, sigma, K, Gamma):
    rd_r, rdd_r = planar_arm_reference(r, r_dot, r_d, r_d_dot, a_d, rho, p_object)
    if force_mode == FORCE_TERMS:
        rd_r = rd_r + (Omega * dF + Psi * eta)
        rdd_r = rdd_r + (Omega * dF_rate + Psi * dF)
    elif force_mode == HELD_FORCE_TERMS:
        rd_r = rd_r + Psi * eta
        rdd_r = rdd_r + np.zeros(rdd_r.shape[0])
    elif force_mode == GIVEN_FORCE_TERMS:
        rd_r = rd_r + given_term
        rdd_r = rdd_r + given_rate
    s, tau, adaptation_rate, _ = _square_law(entry, config, rate, coefficient, config_factors, rate_factors,
                                             num_inertial, q, v, J, J_dot, J_inv, rd_r, rdd_r, F_d, sigma, K, Gamma)
    return s, tau, adaptation_rate


# Both compile in the kernels of these modules (kernel_cache.py says why this is needed).
follow_dependencies([_square_law, _planar_square_step], [regressor_kernel, planar_reference_kernel])

# The one-call laws, by the compiled arm reference they take inside.
_STEPS = {planar_arm_reference: _planar_square_step}


def has_square_step(reference_kernel):
    """Whether ``square_step`` takes this compiled arm reference inside."""
    return reference_kernel in _STEPS


def square_step(compiled, reference_kernel, q, v, jacobians, measured, desired, desired_acceleration, p_object,
                rho, force_mode, Omega, Psi, dF, dF_rate, eta, given_term, given_rate, F_d, sigma, K, Gamma):
    """(s, tau, adaptation rate) of K 23 and K 25-29 in one compiled call:
    the reference ``reference_kernel`` (has_square_step) of the measured and
    desired ObjectMotion, the force terms by ``force_mode`` (given_term and
    given_rate read for GIVEN_FORCE_TERMS only), then
    ``square_law``'s arithmetic. The arrays are float64 (the controller's own;
    another layout compiles another signature once)."""
    p = compiled.polynomial
    J, J_dot, J_inv = jacobians
    return _STEPS[reference_kernel](
        p.entry, p.config, p.rate, p.coefficient, p.config_factors, p.rate_factors, compiled.num_inertial, q, v, J,
        J_dot, J_inv, measured.pose, measured.twist, desired.pose, desired.twist, desired_acceleration, float(rho),
        p_object, force_mode, Omega, Psi, dF, dF_rate, eta, given_term, given_rate, F_d, sigma, K, float(Gamma))
