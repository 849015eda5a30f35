"""What the task space changes in Choi's law (C 8, docs/choi.md): the object gains and the configuration error.

- ``object_gain``: the m x m task-space gain matrix of the user's object
  damping or stiffness (m numbers): planar the diagonal; spatial the force
  rows along the world's axes and the moment rows about the object's own
  axes, blockdiag(diag(k_f), R_o diag(k_n) R_o^T), R_o the measured
  orientation.
- ``configuration_error``: e = x - x_d in velocity coordinates, the joint
  angles wrapped; the planar object angle wrapped; the spatial orientation
  error log(R R_d^T), the rotation vector in the world (whose rate at
  e = 0 is w - w_d, the twist's angular part).

Both for float or AutoDiffXd (numpy ``object`` arrays), ``object_gain``
also for stacks of states (the stability analysis).
"""

import numpy as np

from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.common.rotations import rotation_log, rpy_matrix
from coopmanip.systems.common.task_space import PLANAR

mm = ck.matmul


def object_gain(terms, task_gain):
    """The task-space gain matrix of ``task_gain`` (m entries) at the state
    of ``terms``: planar diag(task_gain); spatial
    blockdiag(diag(force rows), R_o diag(moment rows) R_o^T), the rotational
    gains about the object's own axes (R_o its measured orientation), so that
    a stiff axis stays with the box as it turns (the box's inertia about its
    grasp axis, the wrists' last joints, is 25 times less than about the
    others: world-axis gains put the stiffness meant for one axis on it)."""
    k = np.asarray(task_gain, dtype=float)
    if terms.task_space is PLANAR:
        return np.diag(k)
    n = terms.sizes[0]
    R = rpy_matrix(terms.x[..., 2 * n + 3 : 2 * n + 6])
    rotational = mm(R * k[3:][..., None, :], ck.matrix_transpose(R))
    zero = np.zeros(rotational.shape, dtype=rotational.dtype)
    translational = np.broadcast_to(np.diag(k[:3]), rotational.shape) + zero
    return np.concatenate([np.concatenate([translational, zero], axis=-1),
                           np.concatenate([zero, rotational], axis=-1)], axis=-2)


def wrap_angle_error(e):
    """e - 2 pi round(e / 2 pi), elementwise (float or AutoDiffXd)."""
    e = np.asarray(e)
    if e.dtype != object:
        return e - 2 * np.pi * np.round(e / (2 * np.pi))
    k = np.array([np.round(v.value() / (2 * np.pi)) for v in e])
    return e - 2 * np.pi * k


def configuration_error(terms, x_desired):
    """e = x - x_d in velocity coordinates (C 8): joint angles wrapped into
    [-pi, pi]; the object's planar angle wrapped, its spatial orientation
    error log(R R_d^T) (world frame, the twist's angular part)."""
    n = terms.sizes[0]
    e = terms.x - x_desired
    if terms.closed and terms.task_space is not PLANAR:
        a = 2 * n + 3
        R, R_d = rpy_matrix(terms.x[a : a + 3]), rpy_matrix(np.asarray(x_desired)[a : a + 3])
        e_R = rotation_log(mm(R, R_d.T))
        arms = wrap_angle_error(e[: 2 * n])
        return np.concatenate([arms, e[2 * n : a], e_R])
    # Every coordinate but the object's (x, z) is an angle.
    angles = np.ones(len(e), dtype=bool)
    if terms.closed:
        angles[2 * n : 2 * n + 2] = False
    return np.where(angles, wrap_angle_error(e), e) if e.dtype != object else _wrap_some(e, angles)


def _wrap_some(e, mask):
    out = e.copy()
    out[mask] = wrap_angle_error(e[mask])
    return out
