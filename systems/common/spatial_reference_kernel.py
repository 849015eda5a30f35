"""The spatial object reference motion of K 13 compiled (numba).

``SpatialTaskSpace.object_reference_motion`` runs six times a control tick
with two arms (each arm's reference and the object model's, at the output
and at the update), and in numpy it is some forty calls on 3-vectors and
3 × 3 matrices: the orientation error e_R = log(R_d R_oᵀ)
(rotations.py ``rotation_vector``), the inverse left Jacobian J_l⁻¹(e_R)
(``left_jacobian_inverse``) and the sums of K 13. This is the same arithmetic,
branch for branch, in one compiled call; ``tests/test_task_space.py`` checks
it against the numpy form (``numpy_object_reference_motion``) to 1e-12,
across the small-angle, the middle and the large-angle branches of the
logarithm. Compiled once per installation (``cache=True``).
"""

import math

import numba
import numpy as np

from coopmanip.systems.common.arrays import contiguous
from coopmanip.systems.common.rotations import LARGE_ANGLE, SERIES_ANGLE, SMALL_ANGLE


@numba.njit(cache=True)
def _times_transpose(A, B):
    # A Bᵀ of 3 × 3 matrices (numba's ``@`` calls BLAS through scipy).
    C = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for k in range(3):
                C[i, j] += A[i, k] * B[j, k]
    return C


@numba.njit(cache=True)
def _times(A, x):
    y = np.zeros(3)
    for i in range(3):
        for k in range(3):
            y[i] += A[i, k] * x[k]
    return y


@numba.njit(cache=True)
def _rotation_vector(E):
    w = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    s = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    theta = math.atan2(s, c)
    if theta < SMALL_ANGLE:
        return w * (1.0 + theta * theta / 6.0)
    if theta < LARGE_ANGLE:
        return w * (theta / s)
    B = 0.5 * (E + E.T) - c * np.eye(3)
    j = 0
    for k in range(1, 3):
        if B[k, k] > B[j, j]:
            j = k
    axis = B[:, j] / math.sqrt(B[j, j] * (1.0 - c))
    axis = axis / math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    if axis[0] * w[0] + axis[1] * w[1] + axis[2] * w[2] < 0:
        axis = -axis
    return theta * axis


@numba.njit(cache=True)
def _left_jacobian_inverse_times(phi, x):
    theta = math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    if theta < SERIES_ANGLE:
        t2 = theta * theta
        c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    else:
        half = 0.5 * theta
        c = (1.0 - half / math.tan(half)) / (theta * theta)
    # (I − ½ S(φ) + c S(φ)²) x, S(φ) x = φ × x.
    Px = np.array([phi[1] * x[2] - phi[2] * x[1], phi[2] * x[0] - phi[0] * x[2], phi[0] * x[1] - phi[1] * x[0]])
    PPx = np.array([phi[1] * Px[2] - phi[2] * Px[1], phi[2] * Px[0] - phi[0] * Px[2],
                    phi[0] * Px[1] - phi[1] * Px[0]])
    return x - 0.5 * Px + c * PPx


@numba.njit(cache=True)
def _reference_motion(p, R, twist, p_d, R_d, twist_d, acceleration_d, rho):
    E = _times_transpose(R_d, R)
    e_o = np.empty(6)
    e_o[:3] = p_d - p
    e_o[3:] = _rotation_vector(E)
    rate = twist_d - twist
    rate[3:] = _left_jacobian_inverse_times(e_o[3:], twist_d[3:] - _times(E, twist[3:]))
    return e_o, twist_d + rho * e_o, acceleration_d + rho * rate


def reference_motion(p, R, twist, p_d, R_d, twist_d, acceleration_d, rho):
    """(e_o, ṙ_or, r̈_or) of K 13 from the measured (p, R, twist) and the
    desired (p_d, R_d, twist_d, r̈^d) object motion: what
    ``SpatialTaskSpace.object_reference_motion`` returns."""
    return _reference_motion(contiguous(p), contiguous(R), contiguous(twist), contiguous(p_d), contiguous(R_d), contiguous(twist_d),
                             contiguous(acceleration_d), float(rho))
