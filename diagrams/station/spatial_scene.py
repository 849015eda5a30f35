"""The spatial station's scene: a box on a free joint, held at its grasp frames by any serial arms.

diagrams/station/station.py's ``MakeStation`` (the one entry) adds the arms
(their arm kinds: any model file, e.g. the UR3, UR5 and UR10 of the installed
``example-robot-data``, with a massless wrist sensor body at the grasp frame,
so its weld's reaction force is exactly F_i, systems/hardware/wrist_sensor.py)
and calls this when ``scenario.task_space`` is "spatial" (docs/conventions.md,
spatial case; docs/scenarios.md, spatial reference scenario):

- the box is one body on an ``RpyFloatingJoint``: its positions are
  (roll, pitch, yaw, x, y, z) and its velocities (ω, v) in the world, so
  the object's pose vector (x, y, z, roll, pitch, yaw) is ``POSE_ORDER`` of
  its positions and ``object.state_estimated`` = (x, y, z, roll, pitch,
  yaw, v, ω) the fixed permutation ``OBJECT_STATE_PERMUTATION`` of the
  plant's state (the pitch singularity at ±π/2 is far from every shipped
  run);
- the grasp frame X_OC of each arm (station.py welds its sensor body there),
  ``arms[i].grasp``: position and roll-pitch-yaw.
"""

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import RpyFloatingJoint

OBJECT_JOINT = "object_free"
# The pose vector (p, rpy) from the joint's positions (rpy, p).
POSE_ORDER = np.array([3, 4, 5, 0, 1, 2])


def _permutation():
    """P (12 × 12): (p, rpy, v, ω) = P (rpy, p, ω, v), the RpyFloatingJoint's state."""
    order = [3, 4, 5, 0, 1, 2, 9, 10, 11, 6, 7, 8]
    return np.eye(12)[order]


OBJECT_STATE_PERMUTATION = _permutation()


def grasp_frame(arm):
    """X_OC: the grasp frame in the object frame."""
    return RigidTransform(RollPitchYaw(arm.grasp.orientation), arm.grasp.position)


def add_object_joint(plant, body):
    """The box's free joint (module docstring)."""
    return plant.AddJoint(RpyFloatingJoint(OBJECT_JOINT, plant.world_frame(), body.body_frame()))
