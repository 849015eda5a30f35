"""The symbolic regressor's evaluation compiled (numba): Y_q(q, v, v_r, a_r)
of ``ArmRegressor`` in one call, for the control tick.

``ArmRegressor.joint_regressor`` evaluates its ``PolynomialMatrix`` with
numpy: some twenty calls on arrays of a few entries, each about a
microsecond, so the 3-joint arm's Y_q costs 20-40 µs although it is 161
products. Here the polynomial is kept as its non-zero coefficients
(entry, configuration monomial, rate monomial, coefficient) and summed in one
compiled loop; the friction columns (diag v_r, diag sign v) are written as the
numpy form writes them. ``tests/test_regressor_kernel.py`` checks it against
the numpy form (``PolynomialMatrix.__call__``) to 1e-14 of the entries' scale.

numba compiles the loop on its first call and keeps the machine code in its
cache (``cache=True``: beside this file, or in the user's cache directory when
that is not writable), so a run pays the compile once per installation, not
once per process.
"""

from typing import NamedTuple

import numba
import numpy as np

from coopmanip.systems.common.arrays import contiguous


class SparsePolynomial:
    """A ``PolynomialMatrix``'s entries as non-zero coefficients, with the
    monomials' factor tables (regressor_derivation.py ``factor_indices``)."""

    def __init__(self, T, num_config_monomials, config_factors, rate_factors):
        T = np.asarray(T, dtype=float).reshape(T.shape[0], num_config_monomials, -1)
        entry, config, rate = np.nonzero(T)
        self.entry = entry.astype(np.intp)
        self.config = config.astype(np.intp)
        self.rate = rate.astype(np.intp)
        self.coefficient = np.ascontiguousarray(T[entry, config, rate])
        self.config_factors = np.ascontiguousarray(config_factors, dtype=np.intp)
        self.rate_factors = np.ascontiguousarray(rate_factors, dtype=np.intp)
        self.num_entries = T.shape[0]


@numba.njit(cache=True)
def _monomials(atoms, factors):
    values = np.empty(factors.shape[0])
    for i in range(factors.shape[0]):
        product = 1.0
        for k in range(factors.shape[1]):
            product *= atoms[factors[i, k]]
        values[i] = product
    return values


@numba.njit(cache=True)
def evaluate_regressor(entry, config, rate, coefficient, config_factors, rate_factors, num_inertial, q, v, v_r,
                     a_r):
    n = q.shape[0]
    # The atoms of regressor_derivation.py: (sin q, cos q, q, 1) and (v, v_r, a_r, 1).
    config_atoms = np.empty(3 * n + 1)
    rate_atoms = np.empty(3 * n + 1)
    for j in range(n):
        config_atoms[j] = np.sin(q[j])
        config_atoms[n + j] = np.cos(q[j])
        config_atoms[2 * n + j] = q[j]
        rate_atoms[j] = v[j]
        rate_atoms[n + j] = v_r[j]
        rate_atoms[2 * n + j] = a_r[j]
    config_atoms[3 * n] = 1.0
    rate_atoms[3 * n] = 1.0
    phi = _monomials(config_atoms, config_factors)
    psi = _monomials(rate_atoms, rate_factors)
    Y = np.zeros((n, num_inertial + 2 * n))
    for k in range(entry.shape[0]):
        e = entry[k]
        Y[e // num_inertial, e % num_inertial] += coefficient[k] * (phi[config[k]] * psi[rate[k]])
    for j in range(n):
        Y[j, num_inertial + j] = v_r[j]
        Y[j, num_inertial + n + j] = np.sign(v[j])
    return Y


class CompiledRegressor(NamedTuple):
    """What the compiled Y_q needs: the inertial part of n × num_inertial
    entries as a SparsePolynomial (the friction columns follow it)."""

    polynomial: SparsePolynomial
    num_inertial: int


def joint_regressor(compiled, q, v, v_r, a_r):
    """Y_q (n × p) of a CompiledRegressor: what ``ArmRegressor.joint_regressor``
    returns."""
    p = compiled.polynomial
    return evaluate_regressor(p.entry, p.config, p.rate, p.coefficient, p.config_factors, p.rate_factors,
                            compiled.num_inertial, contiguous(q), contiguous(v), contiguous(v_r), contiguous(a_r))
