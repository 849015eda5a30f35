"""The planar station's scene: the block on a planar joint in the x–z plane, held at its grasp frames.

diagrams/station/station.py's ``MakeStation`` (the one entry) adds the arms
(their arm kinds) and calls this when ``scenario.task_space`` is "planar"
(docs/conventions.md, planar case):

- the block is one body on a ``PlanarJoint`` whose frames are turned +90°
  about x, so that its coordinates are (x, z, θ) with θ about −y: the
  object's pose vector itself (``POSE_ORDER``), and its state the
  ``object.state_estimated`` layout with no reordering;
- the grasp frame X_OC of each arm (station.py welds its wrist sensor body there),
  ``arms[i].grasp``: the position (x, z) and the angle
  of the wrist sensor frame relative to the object frame (about −y).
"""

import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import FixedOffsetFrame, PlanarJoint

from coopmanip.systems.common.desired_trajectory import CircleReference

OBJECT_JOINT = "object_planar"
# X_CP, a friction grasp's pad frame in the grasp frame (diagrams/station/pads.py):
# z (the inward normal) along the grasp frame's x, the direction the hand
# points (+x for angle 0), y kept (the plane's normal).
PAD_FRAME = RigidTransform(RotationMatrix.MakeYRotation(math.pi / 2), [0.0, 0.0, 0.0])
# The object's pose vector (x, z, θ) is the joint's coordinates as they are.
POSE_ORDER = np.arange(3)
# ... and its state ``object.state_estimated``: no reordering.
OBJECT_STATE_PERMUTATION = None
# The wrist sensors' full scale and largest sample-to-sample change
# (f_x, f_z, n: N, N, N m), the defaults of faults.detection.max_wrench and
# max_jump (diagrams/config/faults.py says how they were chosen).
WRIST_FULL_SCALE = (20.0, 20.0, 2.0)
WRIST_MAX_JUMP = (1.0, 1.0, 1.0)
# The wrist-bias check's smallest thresholds (N, N, N m: faults.detection.bias_check),
# fifty times the largest |b^ - tare| of the fault-free reference experiment
# (0.19 mN, 0.019 mN m; docs/identification.md), half reliability_noise's
# noise thresholds (18 mN, 0.18 mN m).
WRIST_BIAS_FLOOR = (0.01, 0.01, 1e-4)
# R of the composite law (controller.kawasaki.composite.weight empty): the
# rows of W F weighed so that force and moment errors count alike for the
# block, whose moments are 1e-5 N m (docs/identification.md).
COMPOSITE_WEIGHT = (1.0, 1.0, 1e5)


def X_planar(x, z, theta):
    """The RigidTransform of a planar pose (x, z, theta), theta about -y."""
    return RigidTransform(RotationMatrix.MakeYRotation(-theta), [x, 0.0, z])


def grasp_frame(arm):
    """X_OC: the grasp frame in the object frame."""
    return X_planar(arm.grasp.position[0], arm.grasp.position[1], arm.grasp.angle)


def add_object_joint(plant, body):
    """The block's planar joint (module docstring)."""
    X_turn = RigidTransform(RollPitchYaw(math.pi / 2, 0, 0), [0, 0, 0])
    F = plant.AddFrame(FixedOffsetFrame("object_planar_F", plant.world_frame(), X_turn))
    M = plant.AddFrame(FixedOffsetFrame("object_planar_M", body.body_frame(), X_turn))
    return plant.AddJoint(PlanarJoint(OBJECT_JOINT, F, M))


def circle_reference(scenario, radius, turning):
    """The desired motion of ``scenario.trajectory`` with ``radius``: the
    paper's circle in the x–z plane from the start pose; if ``turning``, the
    block turns by theta^d = theta_0 + A sin(phi), A of
    ``trajectory.turn_amplitude`` (0 by default: the paper's path)."""
    t = scenario.trajectory
    turn = t.turn_amplitude[0] if t.turn_amplitude and turning else 0.0
    return CircleReference(start=tuple(scenario.object.initial_pose), radius=radius, period=t.period,
                           revolutions=t.revolutions, turn_amplitude=turn)
