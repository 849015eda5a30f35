"""The planar fast paths of one arm's control tick (K 23, K 25-29, m = 3).

The hand-unrolled forms the planar AdaptiveArmController runs
(systems/kawasaki/arm_controller.py): K 23 and its rate on Python floats, the
3 x 3 inverse in closed form and the adaptive law with it. They are kept
because they measurably pay at the planar control rate (benchmarks/README.md);
the same terms for either task space are systems/kawasaki/terms.py's
``arm_reference_terms`` and ``adaptive_law_terms``, and
tests/test_kawasaki_spatial_systems.py (like tests/test_fast_paths.py for the
textbook twins) checks the two agree to 1e-12 on planar inputs.
"""

import math

import numpy as np

from coopmanip.systems.kawasaki.terms import MIN_RECIPROCAL_CONDITION, AdaptiveLaw, ArmReference


def _floats(a):
    return a.tolist() if isinstance(a, np.ndarray) else [float(x) for x in a]


def arm_reference(r_o, rd_o, r_d, rd_d, rdd_d, p_oc_object, *, rho, force_term=None, force_term_rate=None):
    """r'_ir and r''_ir of K 23 and its derivative.

    W_i^T (K 20) maps the object twist to the grasp point's:
    W_i^T (v_x, v_z, w) = (v_x, v_z, w) + w (-p_z, p_x, 0) with p = p_oci, and
    p turns with the object (p' = theta_o' (-p_z, p_x)), so
    d/dt(W_i^T) (v_x, v_z, w) = w theta_o' (-p_x, -p_z, 0).

    Args:
        r_o, rd_o: measured object pose and velocity.
        r_d, rd_d, rdd_d: desired object pose, velocity, acceleration.
        p_oc_object: p_oci^O, the grasp point in the object frame.
        rho: the scalar of K 13.
        force_term: Omega dF + Psi eta (None for the force-sensorless variant).
        force_term_rate: its time derivative, Omega dF' + Psi dF.
    """
    # Component by component on Python floats: it runs on the control tick,
    # where numpy's per-call cost on 3-vectors dominates (benchmarks/README.md;
    # its numpy twin is in tests/test_fast_paths.py).
    r_o, rd_o, r_d, rd_d, rdd_d = _floats(r_o), _floats(rd_o), _floats(r_d), _floats(rd_d), _floats(rdd_d)
    c, s = math.cos(r_o[2]), math.sin(r_o[2])
    p_x = c * p_oc_object[0] - s * p_oc_object[1]  # p_oci = R(theta_o) p_oci^O
    p_z = s * p_oc_object[0] + c * p_oc_object[1]
    # The object's reference velocity r'_o^d + rho e_o (K 13) and its rate
    # along the measured motion.
    v = [rd_d[k] + rho * (r_d[k] - r_o[k]) for k in range(3)]
    a = [rdd_d[k] + rho * (rd_d[k] - rd_o[k]) for k in range(3)]
    w = rd_o[2]
    rd_r = np.array([v[0] - v[2] * p_z, v[1] + v[2] * p_x, v[2]])
    rdd_r = np.array([a[0] - a[2] * p_z - v[2] * w * p_x, a[1] + a[2] * p_x - v[2] * w * p_z, a[2]])
    if force_term is not None:
        rd_r = rd_r + force_term
        rdd_r = rdd_r + force_term_rate
    return ArmReference(rd_r=rd_r, rdd_r=rdd_r)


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


def adaptive_law(kinematics, regressor, q, v, reference, F_d, sigma, *, K, Gamma, torque_limit=None):
    """K 25-29 in joint space, for one arm at one instant.

    With q'_r = J^-1 r'_ir, q''_r = J^-1 (r''_ir - J' q'_r) and
    Y_i = J^-T Y_q(q, q', q'_r, q''_r) (docs/kawasaki.md):
    tau_i = J^T (Y_i sigma_i^ + F_i^d - K_i s_i) = Y_q sigma_i^ + J^T (F_i^d - K_i s_i)
    and Y_i^T s_i = Y_q^T J^-1 s_i.

    Args:
        kinematics: the arm's PlanarArm; regressor: its ArmRegressor.
        q, v: joint positions and velocities.
        reference: ArmReference (r'_ir, r''_ir).
        F_d: F_i^d.  sigma: sigma_i^.
        K: diagonal of K_i.  Gamma: the scalar of Gamma_i.
        torque_limit: the joints' limits (inf: none), or None. When tau
            is clipped, the adaptation rate is that of the error the
            delivered torque answers, s~ = s + K^-1 J^-T (tau - sat(tau))
            (systems/hardware/fault_handling.py).
    """
    J, J_dot = kinematics.jacobian_and_derivative(q, v)
    # One inverse serves the three solves; J is square and invertible (K A1).
    J_inv = inverse_3x3(J)
    s = J @ v - reference.rd_r
    qd_r = J_inv @ reference.rd_r
    qdd_r = J_inv @ (reference.rdd_r - J_dot @ qd_r)
    Y_q = regressor.joint_regressor(q, v, qd_r, qdd_r)
    tau = Y_q @ sigma + J.T @ (F_d - K * s)
    if torque_limit is not None:
        excess = tau - np.clip(tau, -torque_limit, torque_limit)
        if excess.any():
            undelivered = J_inv.T @ excess
            s_delivered = s + undelivered / K
            return AdaptiveLaw(s=s, tau=tau, adaptation_rate=-Gamma * (Y_q.T @ (J_inv @ s_delivered)),
                               undelivered=undelivered)
    return AdaptiveLaw(s=s, tau=tau, adaptation_rate=-Gamma * (Y_q.T @ (J_inv @ s)))
