"""Overlays for the meshcat replay, drawn from the log after the run.

The desired and the actual object paths as lines, and each arm's measured
wrist force as an arrow at its grasp point, animated in the recording. Done
after simulating so the control loop pays nothing for them. Both task
spaces: a planar log's x-z points are drawn just in front of the arms; a
spatial log (``object.state_estimated`` = (p, rpy, v, w), 12 entries) is
drawn where it is, and the camera moves back to show the whole cell. The
arms and the object themselves are the scene graph's, drawn by the
MeshcatVisualizer (the UR5's visual meshes included).
"""

import numpy as np
from pydrake.geometry import Cylinder, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from coopmanip.systems.common.rotations import rpy_matrix

# Arrow length per newton of wrist force (m/N); the spatial cell's forces
# are ten times the planar ones, its arrows a tenth as long per newton.
ARROW_SCALE = 0.1
SPATIAL_ARROW_SCALE = 0.01
_ARROW_RADIUS = 0.0015
# Entries of a spatial object.state_estimated.
_SPATIAL_STATE_SIZE = 12
# Camera of a spatial replay: in front of the cell (on +x, a little to arm
# A's side), above the box, looking at it.
SPATIAL_CAMERA = ([1.2, -0.75, 0.8], [0.0, 0.0, 0.3])


def _xz_to_3d(xz, y=-0.02):
    """Points in the x-z plane, drawn just in front of the arms (y < 0)."""
    xz = np.asarray(xz)
    return np.vstack([xz[:, 0], np.full(len(xz), y), xz[:, 1]])


def _is_spatial(log):
    return log["object.state_estimated"].shape[1] == _SPATIAL_STATE_SIZE


def _to_3d(points):
    """3 x N points of planar (x, z) or spatial (x, y, z) rows."""
    points = np.asarray(points)
    return points[:, :3].T if points.shape[1] == 3 else _xz_to_3d(points)


def draw_paths(meshcat, log, desired_xz=None):
    """The object's path (and the desired one: N x 2 planar (x, z), N x 3 spatial)."""
    spatial = _is_spatial(log)
    state = log["object.state_estimated"]
    actual = state[:, :3].T if spatial else _xz_to_3d(state[:, :2])
    meshcat.SetLine("overlay/object_path", actual, 2.0, Rgba(0.1, 0.4, 0.9, 1))
    if desired_xz is not None:
        meshcat.SetLine("overlay/desired_path", _to_3d(desired_xz), 2.0, Rgba(0.1, 0.1, 0.1, 1))
    if spatial:
        meshcat.SetCameraPose(*SPATIAL_CAMERA)


def _grasp_points_and_forces(log, arm, spatial):
    """(N x 3 grasp points, N x 3 forces) of one arm in the world, at every sample."""
    state = log["object.state_estimated"]
    F = log[f"{arm.name}.wrench_measured"]
    if spatial:
        R = rpy_matrix(state[:, 3:6])
        return state[:, :3] + R @ np.asarray(arm.grasp.position, dtype=float), F[:, :3]
    c, s = np.cos(state[:, 2]), np.sin(state[:, 2])
    px, pz = arm.grasp.position
    points = np.column_stack([state[:, 0] + c * px - s * pz, np.full(len(c), -0.02), state[:, 1] + s * px + c * pz])
    return points, np.column_stack([F[:, 0], np.zeros(len(F)), F[:, 1]])


def animate_wrench_arrows(meshcat, animation, log, scenario, frame_period):
    """Animates one arrow per arm: from its grasp point, along its force f_i."""
    t = log["time"]
    spatial = _is_spatial(log)
    scale = SPATIAL_ARROW_SCALE if spatial else ARROW_SCALE
    for arm in scenario.arms:
        path = f"overlay/wrench/{arm.name}"
        # A unit cylinder along z, scaled to the force's length per frame.
        meshcat.SetObject(f"{path}/shaft", Cylinder(_ARROW_RADIUS, 1.0), Rgba(0.9, 0.1, 0.1, 0.9))
        meshcat.SetTransform(f"{path}/shaft", RigidTransform([0, 0, 0.5]))
        points, forces = _grasp_points_and_forces(log, arm, spatial)
        for time in np.arange(0.0, t[-1] + 1e-9, frame_period):
            frame = animation.frame(time)
            j = min(np.searchsorted(t, time), len(t) - 1)
            f = forces[j]
            length = max(np.linalg.norm(f) * scale, 1e-6)
            R = RotationMatrix.MakeFromOneVector(f if np.linalg.norm(f) > 1e-9 else [0, 0, 1.0], 2)
            animation.SetTransform(frame, path, RigidTransform(R, points[j]))
            # Scaling the parent stretches the shaft from the grasp point.
            animation.SetProperty(frame, path, "scale", [1.0, 1.0, float(length)])
