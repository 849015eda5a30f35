"""Drake's own Meshcat, served on loopback only (docs/drake_notes.md), and a camera framing a scene's points."""

import logging
import math

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams

# Meshcat's perspective camera: 75 degrees vertical field of view. Views are
# fitted for a window at least CAMERA_ASPECT as wide as it is tall, with
# CAMERA_MARGIN on the points' offsets from the view's axis.
CAMERA_FOV_RAD, CAMERA_ASPECT, CAMERA_MARGIN = math.radians(75.0), 4.0 / 3.0, 1.1
# Camera elevation above the horizontal through the points' centre, and the
# fraction of the angle whose tangent is their depth (y) over their width
# (x) by which it turns from -y toward +x.
CAMERA_ELEVATION_RAD, CAMERA_TURN = math.radians(20.0), 2.0 / 3.0


def StartMeshcat(*, announce=False):
    """A Meshcat server bound to localhost (no LCM), looking at the x-z plane
    of the arms from -y, so x points right and z up as in the papers, until
    ``frame_camera`` aims it at a scene (simulate does, at the start and in
    the replay).

    Args:
        announce: let Drake log the server's URL (a live view); a server made
            only to record a replay stays quiet.
    """
    # pydrake's "drake" logger drives Drake's own (spdlog) level.
    logger = logging.getLogger("drake")
    previous = logger.level
    if not announce:
        logger.setLevel(logging.WARNING)
    try:
        meshcat = Meshcat(MeshcatParams(host="localhost"))
    finally:
        logger.setLevel(previous)
    meshcat.SetCameraPose([0.0, -0.45, 0.12], [0.0, 0.0, 0.1])
    return meshcat


def frame_camera(meshcat, points):
    """Sets ``meshcat``'s camera to ``camera_pose(points)``; returns it."""
    camera, target = camera_pose(points)
    meshcat.SetCameraPose(camera, target)
    return camera, target


def camera_pose(points, *, fov=CAMERA_FOV_RAD, aspect=CAMERA_ASPECT, elevation=CAMERA_ELEVATION_RAD,
                margin=CAMERA_MARGIN):
    """(camera position, target) framing ``points`` (N x 3, world frame).

    The target is the centre of their bounding box. The camera looks at the
    papers' x-z plane from −y, turned toward +x by CAMERA_TURN of the angle
    whose tangent is the box's depth over its width (none for a planar cell;
    about 50 degrees for arms on both sides of the object, so that the near
    arm does not hide it), raised by ``elevation``; it stands at the nearest
    distance at which every point is inside the field of view ``fov``
    (vertical) at ``aspect``, with ``margin`` on their offsets from the
    view's axis.
    """
    points = np.asarray(points, dtype=float)
    lo, hi = points.min(axis=0), points.max(axis=0)
    target = (lo + hi) / 2
    size = hi - lo
    azimuth = CAMERA_TURN * math.atan2(size[1], size[0])
    back = np.array([math.cos(elevation) * math.sin(azimuth), -math.cos(elevation) * math.cos(azimuth),
                     math.sin(elevation)])
    right = np.cross(-back, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -back)
    r = points - target
    # A point at r is in view from target + d back when its offsets from the
    # axis are within tan(half angle) of its depth d - r . back.
    lateral = np.maximum(np.abs(r @ right) / (aspect * math.tan(fov / 2)), np.abs(r @ up) / math.tan(fov / 2))
    distance = float(np.max(r @ back + margin * lateral))
    return target + distance * back, target
