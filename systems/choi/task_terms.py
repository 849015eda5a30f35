"""What the task space changes in Choi's law (C 8, docs/choi.md): the object gains and the configuration error.

- ``object_gain``: the m x m task-space gain matrix of the user's object
  damping or stiffness (m numbers), the task space's ``object_gain`` at the
  measured object pose (planar the diagonal; spatial the force rows along
  the world's axes and the moment rows about the object's own axes).
- ``configuration_error``: e = x - x_d in velocity coordinates, the joint
  angles wrapped, the object's part the task space's ``pose_residual``
  (planar the angle wrapped; spatial the orientation error log(R R_d^T),
  the rotation vector in the world, whose rate at e = 0 is w - w_d).

Both for float or AutoDiffXd (numpy ``object`` arrays), ``object_gain``
also for stacks of states (the stability analysis).
"""

import numpy as np

from coopmanip.systems.common.rotations import wrap_angle


def object_gain(terms, task_gain):
    """The task-space gain matrix of ``task_gain`` (m entries) at the state of ``terms``."""
    x0 = terms.x[..., terms.offsets()[2] :]
    return terms.task_space.object_gain(x0, task_gain)


def configuration_error(terms, x_desired):
    """e = x - x_d in velocity coordinates (C 8): the joint angles wrapped into
    (-pi, pi], the object's part the task space's pose difference."""
    arms = terms.offsets()[2]
    x_desired = np.asarray(x_desired)
    e_arms = wrap_angle(terms.x[:arms] - x_desired[:arms])
    if not terms.closed:
        return e_arms
    ts = terms.task_space
    e_object = ts.pose_residual(*ts.pose_parts(terms.x[arms:]), x_desired[arms:])
    return np.concatenate([e_arms, e_object])
