"""Grasp matrix, its pseudo-inverse and the internal-force projector (K 3-5, 17-19).

Generic in the task dimension: n = 3 for the planar case of docs/conventions.md
(F = (f_x, f_z, n), p = (p_x, p_z)) and n = 6 for the spatial case of K 4
(F = (f, n), p in R^3). Wrenches are those applied by the arms to the object,
at the grasp points, in the task frame.
"""

import numpy as np


def grasp_block(p_oc):
    """W_i (K 4) for the vector p_oc from the object centre to grasp point i.

    A 2-vector gives the planar 3 x 3 block [[1, 0, 0], [0, 1, 0], [-p_z, p_x, 1]]
    (the moment about -y of a force at p); a 3-vector gives the 6 x 6 block
    [[I, 0], [p^, I]].
    """
    p = np.asarray(p_oc, dtype=float)
    if p.shape == (2,):
        W = np.eye(3)
        W[2, 0], W[2, 1] = -p[1], p[0]
        return W
    if p.shape == (3,):
        W = np.eye(6)
        W[3:, :3] = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
        return W
    raise ValueError(f"p_oc must have 2 (planar) or 3 (spatial) entries, not shape {p.shape}")


def grasp_matrix(p_ocs):
    """W = [W_1 ... W_k] (K 5), n x nk, for the grasp vectors of k arms."""
    return np.hstack([grasp_block(p) for p in p_ocs])


def grasp_pseudo_inverse(W):
    """W^+ = W^T (W W^T)^{-1} (K 18), nk x n."""
    return W.T @ np.linalg.inv(W @ W.T)


def internal_force_projector(W, W_pinv=None):
    """I - W^+ W: maps f_int^d to wrenches that make no net wrench (K 17)."""
    if W_pinv is None:
        W_pinv = grasp_pseudo_inverse(W)
    return np.eye(W.shape[1]) - W_pinv @ W


def distribute_wrench(F_o, p_ocs, f_int=None):
    """F^d = W^+ F_o^d + (I - W^+ W) f_int^d (K 17); returns shape (k, n).

    Args:
        F_o: desired external wrench on the object (n).
        p_ocs: grasp vectors p_oci in the task frame, one per arm.
        f_int: vector generating the internal force (nk), or None for zero.
    """
    W = grasp_matrix(p_ocs)
    W_pinv = grasp_pseudo_inverse(W)
    F = W_pinv @ np.asarray(F_o, dtype=float)
    if f_int is not None and len(f_int):
        F = F + internal_force_projector(W, W_pinv) @ np.asarray(f_int, dtype=float)
    return F.reshape(len(p_ocs), -1)


def rotate_planar(theta, p_object):
    """p_oci = R(theta) p_oci^O for a planar grasp vector (docs/conventions.md)."""
    c, s = np.cos(theta), np.sin(theta)
    x, z = p_object
    return np.array([c * x - s * z, s * x + c * z])
