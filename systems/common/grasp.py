"""Grasp matrix, its pseudo-inverse and the internal-force projector (K 3-5, 17-19).

Generic in the task dimension n (3 planar, 6 spatial: the task space,
systems/common/task_space.py, builds W from its grasp blocks). Wrenches are
those applied by the arms to the object, at the grasp points, in the task
frame.
"""

import numpy as np


def planar_grasp_block(p_oc):
    """W_i (K 4) of a planar grasp vector p_oc = (p_x, p_z):
    [[1, 0, 0], [0, 1, 0], [-p_z, p_x, 1]] (the moment about -y of a force at p)."""
    W = np.eye(3)
    W[2, 0], W[2, 1] = -p_oc[1], p_oc[0]
    return W


def spatial_grasp_block(p_oc):
    """W_i (K 4) of a spatial grasp vector p_oc: [[I, 0], [p^, I]]."""
    p = p_oc
    W = np.eye(6)
    W[3:, :3] = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    return W


def grasp_pseudo_inverse(W):
    """W^+ = W^T (W W^T)^{-1} (K 18), nk x n."""
    return W.T @ np.linalg.inv(W @ W.T)


def internal_force_projector(W, W_pinv=None):
    """I - W^+ W: maps f_int^d to wrenches that make no net wrench (K 17)."""
    if W_pinv is None:
        W_pinv = grasp_pseudo_inverse(W)
    return np.eye(W.shape[1]) - W_pinv @ W


def distribute_wrench(W, F_o, f_int=None):
    """F^d = W^+ F_o^d + (I - W^+ W) f_int^d (K 17); returns shape (k, n).

    Args:
        W: the grasp matrix (n x nk) at the object's pose.
        F_o: desired external wrench on the object (n).
        f_int: vector generating the internal force (nk), or None for zero.
    """
    W_pinv = grasp_pseudo_inverse(W)
    F = W_pinv @ np.asarray(F_o, dtype=float)
    if f_int is not None and len(f_int):
        F = F + internal_force_projector(W, W_pinv) @ np.asarray(f_int, dtype=float)
    return F.reshape(W.shape[1] // W.shape[0], -1)


def rotate_planar(theta, p_object):
    """p_oci = R(theta) p_oci^O for a planar grasp vector (docs/conventions.md)."""
    c, s = np.cos(theta), np.sin(theta)
    x, z = p_object
    return np.array([c * x - s * z, s * x + c * z])
