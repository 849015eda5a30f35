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
  ``arms[i].grasp``: position and roll-pitch-yaw; a friction grasp's pad
  frame is the grasp frame (``PAD_FRAME``), z into the box.
"""

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import RpyFloatingJoint

from coopmanip.systems.common.desired_trajectory import SpatialCircleReference

OBJECT_JOINT = "object_free"
# X_CP, a friction grasp's pad frame in the grasp frame (diagrams/station/pads.py):
# the grasp frame itself, its z (the tool's) into the box.
PAD_FRAME = RigidTransform()
# The pose vector (p, rpy) from the joint's positions (rpy, p).
POSE_ORDER = np.array([3, 4, 5, 0, 1, 2])


def _permutation():
    """P (12 × 12): (p, rpy, v, ω) = P (rpy, p, ω, v), the RpyFloatingJoint's state."""
    order = [3, 4, 5, 0, 1, 2, 9, 10, 11, 6, 7, 8]
    return np.eye(12)[order]


OBJECT_STATE_PERMUTATION = _permutation()
# The wrist sensors' full scale and largest sample-to-sample change, (f, n)
# in N x 3 and N m x 3: the defaults of faults.detection.max_wrench and
# max_jump. A UR5-class 6-axis F/T sensor (ATI Mini45 class: 290 N, 10 N m).
# Each UR5 of spatial_kawasaki carries half the 2 kg box, about 10 N; the
# largest readings of a healthy 2 s run are 10.5 N and 0.62 N m, of a weak
# shoulder motor (50 %) 11.8 N and 0.85 N m: far inside the range, which a
# saturated bridge still leaves. The rate limit, 20 N and 2 N m per sample,
# is above the real steps of a stiff weld: the grasp's first load (7.8 N in
# the first period), a shoulder losing half its torque (11.3 N, 1.07 N m in
# one 1 ms period, on both arms); a healthy run's largest after the first
# load is 0.003 N. A dropout's step (10 N) is then seen by the frozen check,
# frozen_time later.
WRIST_FULL_SCALE = (200.0, 200.0, 200.0, 20.0, 20.0, 20.0)
WRIST_MAX_JUMP = (20.0, 20.0, 20.0, 2.0, 2.0, 2.0)
# The wrist-bias check's smallest thresholds (N x 3, N m x 3:
# faults.detection.bias_check): twice the largest |b^ - tare| of the
# fault-free spatial_kawasaki run with ideal sensors (1.8 mN, 0.53 mN m), the
# discrete observer's model error against the plant's own step
# (docs/identification.md).
WRIST_BIAS_FLOOR = (3.6e-3, 3.6e-3, 3.6e-3, 1.05e-3, 1.05e-3, 1.05e-3)
# R of the composite law (controller.kawasaki.composite.weight empty): force
# and moment rows weighed for the box, whose moments are 0.1 N m.
COMPOSITE_WEIGHT = (0.5, 0.5, 0.5, 200.0, 200.0, 200.0)


def grasp_frame(arm):
    """X_OC: the grasp frame in the object frame."""
    return RigidTransform(RollPitchYaw(arm.grasp.orientation), arm.grasp.position)


def add_object_joint(plant, body):
    """The box's free joint (module docstring)."""
    return plant.AddJoint(RpyFloatingJoint(OBJECT_JOINT, plant.world_frame(), body.body_frame()))


# The spatial reference scenario (docs/scenarios.md): the yaw psi = 0.2 sin(phi) rad about the world z axis that turns
# the box while its centre goes round, so that the rotational parameters of
# sigma_o are excited: every spatial circle turns by this much unless
# ``trajectory.turn_amplitude`` says otherwise.
SPATIAL_YAW_AMPLITUDE = 0.2


def circle_reference(scenario, radius, turning):
    """The desired motion of ``scenario.trajectory`` with ``radius``: the
    centre round a horizontal circle from the start pose, turning by
    ``trajectory.turn_amplitude`` (default ``SPATIAL_YAW_AMPLITUDE``) if
    ``turning`` (a hold does not)."""
    t = scenario.trajectory
    pose = np.asarray(scenario.object.initial_pose, dtype=float)
    return SpatialCircleReference(start_position=tuple(pose[:3]), radius=radius, period=t.period,
                                  revolutions=t.revolutions,
                                  yaw_amplitude=(t.turn_amplitude or [SPATIAL_YAW_AMPLITUDE])[0] if turning else 0.0,
                                  start_rpy=tuple(pose[3:6]))
