"""Inverses that check their conditioning (K A1: a Jacobian is inverted only away from singularities).

``checked_inverse`` for any square matrix (numpy's inverse, refused when the
reciprocal condition number is below ``MIN_RECIPROCAL_CONDITION``), and
``inverse_3x3``, the same in closed form for the 3 x 3 Jacobian of a planar
arm, where numpy's per-call cost dominates (benchmarks/README.md); an arm's
kinematics object offers the one that suits it as its ``inverse``.
"""

import math

import numpy as np

# Below this reciprocal condition number (Frobenius) an inverse keeps fewer
# than about four correct digits (relative error ~ cond · eps); for a
# Jacobian it means the arm is at a singularity, which K A1 excludes.
MIN_RECIPROCAL_CONDITION = 1e-12


def checked_inverse(A):
    """A⁻¹ of a square matrix, refused when it is singular to working precision.

    Raises:
        ValueError: A is not square.
        numpy.linalg.LinAlgError: an entry is not finite, or the reciprocal
            condition number 1 / (|A|_F |A⁻¹|_F) is below
            MIN_RECIPROCAL_CONDITION (a relative test: scaling A does not
            change the verdict).
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"checked_inverse needs a square matrix, not shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise np.linalg.LinAlgError(f"{A.shape[0]} x {A.shape[0]} matrix with entries that are not finite: {A}")
    try:
        A_inv = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        A_inv = None
    rcond = 0.0 if A_inv is None else 1.0 / (np.linalg.norm(A) * np.linalg.norm(A_inv))
    if not rcond >= MIN_RECIPROCAL_CONDITION:
        raise np.linalg.LinAlgError(
            f"{A.shape[0]} x {A.shape[0]} matrix singular to working precision: reciprocal condition number "
            f"{rcond:.3g} < {MIN_RECIPROCAL_CONDITION:g} (|A|_F {np.linalg.norm(A):.3g})")
    return A_inv


def inverse_3x3(A):
    """A^-1 of a 3 x 3 matrix (the Jacobian of a planar arm), in closed form
    from its cofactors, A^-1 = adj(A) / det(A).

    Raises:
        ValueError: A is not 3 x 3.
        numpy.linalg.LinAlgError: A is singular to working precision: its
            reciprocal condition number 1 / (|A|_F |A^-1|_F) =
            |det A| / (|A|_F |adj A|_F) is below MIN_RECIPROCAL_CONDITION,
            or an entry is not finite.
    """
    if np.shape(A) != (3, 3):
        raise ValueError(f"inverse_3x3 needs a 3 x 3 matrix, not shape {np.shape(A)}")
    (a, b, c), (d, e, f), (g, h, i) = A.tolist() if isinstance(A, np.ndarray) else A
    A00, A01, A02 = e * i - f * h, c * h - b * i, b * f - c * e
    A10, A11, A12 = f * g - d * i, a * i - c * g, c * d - a * f
    A20, A21, A22 = d * h - e * g, b * g - a * h, a * e - b * d
    det = a * A00 + b * A10 + c * A20
    norm2 = a * a + b * b + c * c + d * d + e * e + f * f + g * g + h * h + i * i
    adj_norm2 = (A00 * A00 + A01 * A01 + A02 * A02 + A10 * A10 + A11 * A11 + A12 * A12
                 + A20 * A20 + A21 * A21 + A22 * A22)
    if not math.isfinite(det):
        raise np.linalg.LinAlgError(f"3 x 3 matrix with entries that are not finite: {np.asarray(A)}")
    # Squared, to stay in float multiplications.
    if det == 0.0 or det * det < MIN_RECIPROCAL_CONDITION**2 * norm2 * adj_norm2:
        rcond = abs(det) / math.sqrt(norm2 * adj_norm2) if det != 0.0 else 0.0
        raise np.linalg.LinAlgError(
            f"3 x 3 matrix singular to working precision: reciprocal condition number "
            f"{rcond:.3g} < {MIN_RECIPROCAL_CONDITION:g} (det {det:.3g}, |A|_F {math.sqrt(norm2):.3g})"
        )
    return np.array([[A00, A01, A02], [A10, A11, A12], [A20, A21, A22]]) / det
