"""Overlays for the meshcat replay, drawn from the log after the run.

The desired and the actual object paths as lines, and each arm's measured
wrist force as an arrow at its grasp point, animated in the recording. Done
after simulating so the 2 kHz loop pays nothing for them.
"""

import numpy as np
from pydrake.geometry import Cylinder, Rgba
from pydrake.math import RigidTransform, RotationMatrix

# Arrow length per newton of wrist force (m/N).
ARROW_SCALE = 0.1
_ARROW_RADIUS = 0.0015


def _xz_to_3d(xz, y=-0.02):
    """Points in the x-z plane, drawn just in front of the arms (y < 0)."""
    xz = np.asarray(xz)
    return np.vstack([xz[:, 0], np.full(len(xz), y), xz[:, 1]])


def draw_paths(meshcat, log, desired_xz=None):
    meshcat.SetLine("overlay/object_path", _xz_to_3d(log["object.state_estimated"][:, :2]), 2.0,
                    Rgba(0.1, 0.4, 0.9, 1))
    if desired_xz is not None:
        meshcat.SetLine("overlay/desired_path", _xz_to_3d(desired_xz), 2.0, Rgba(0.1, 0.1, 0.1, 1))


def animate_wrench_arrows(meshcat, animation, log, scenario, frame_period):
    """Animates one arrow per arm: from its grasp point, along F_i."""
    t = log["time"]
    r_o = log["object.state_estimated"][:, :3]
    for arm in scenario.arms:
        path = f"overlay/wrench/{arm.name}"
        # A unit cylinder along z, scaled to the force's length per frame.
        meshcat.SetObject(f"{path}/shaft", Cylinder(_ARROW_RADIUS, 1.0), Rgba(0.9, 0.1, 0.1, 0.9))
        meshcat.SetTransform(f"{path}/shaft", RigidTransform([0, 0, 0.5]))
        F = log[f"{arm.name}.wrench_measured"]
        for time in np.arange(0.0, t[-1] + 1e-9, frame_period):
            frame = animation.frame(time)
            j = min(np.searchsorted(t, time), len(t) - 1)
            c, s = np.cos(r_o[j, 2]), np.sin(r_o[j, 2])
            px, pz = arm.grasp.position
            grasp = np.array([r_o[j, 0] + c * px - s * pz, -0.02, r_o[j, 1] + s * px + c * pz])
            f = np.array([F[j, 0], 0.0, F[j, 1]])
            length = max(np.linalg.norm(f) * ARROW_SCALE, 1e-6)
            R = RotationMatrix.MakeFromOneVector(f if np.linalg.norm(f) > 1e-9 else [0, 0, 1.0], 2)
            animation.SetTransform(frame, path, RigidTransform(R, grasp))
            # Scaling the parent stretches the shaft from the grasp point.
            animation.SetProperty(frame, path, "scale", [1.0, 1.0, float(length)])
