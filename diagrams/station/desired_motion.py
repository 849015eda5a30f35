"""The desired object motion of a scenario (``trajectory``), as a function of
time: the circle of the paper's experiment (docs/scenarios.md), the spatial reference scenario's
spatial circle with a yaw, or a hold at the start."""

import numpy as np

from coopmanip.systems.common.desired_trajectory import CircleReference, SpatialCircleReference

# the spatial reference scenario (docs/scenarios.md): the yaw psi = 0.2 sin(phi) rad about the world z axis that turns
# the box while its centre goes round, so that the rotational parameters of
# sigma_o are excited. The scenario has no field for it (yet): every spatial
# circle turns by this much.
SPATIAL_YAW_AMPLITUDE = 0.2


def _planar_circle(scenario, radius, circle):
    return CircleReference(start=tuple(scenario.object.initial_pose), radius=radius, period=scenario.trajectory.period,
                           revolutions=scenario.trajectory.revolutions)


def _spatial_circle(scenario, radius, circle):
    t = scenario.trajectory
    pose = np.asarray(scenario.object.initial_pose, dtype=float)
    return SpatialCircleReference(start_position=tuple(pose[:3]), radius=radius, period=t.period,
                                  revolutions=t.revolutions,
                                  yaw_amplitude=SPATIAL_YAW_AMPLITUDE if circle else 0.0,
                                  start_rpy=tuple(pose[3:6]))


# The circle of each task space, by name.
_CIRCLES = {"planar": _planar_circle, "spatial": _spatial_circle}


def make_reference(scenario):
    """t -> (r^d, r'^d, r''^d) of ``scenario.trajectory``: planar
    ``CircleReference`` (r = (x, z, theta)); spatial
    ``SpatialCircleReference`` (r = (p, roll, pitch, yaw), twists (v, w)),
    the start pose ``object.initial_pose``. A hold is a circle of radius 0
    (and, spatially, no yaw)."""
    circle = scenario.trajectory.type == "circle"
    return _CIRCLES[scenario.task_space](scenario, scenario.trajectory.radius if circle else 0.0, circle)


def motion_end(scenario):
    """The time the desired motion stops moving (or the run's end, if sooner)."""
    t = scenario.trajectory
    if t.type == "circle":
        return min(scenario.duration, t.period * t.revolutions)
    return scenario.duration


def times_between(start, end, step):
    """Times every ``step`` from ``start`` to ``end``, both included."""
    return np.append(np.arange(start, end, step), end)


def sample_times(scenario, step):
    """Times every ``step`` over the desired motion, its end included."""
    return times_between(0.0, motion_end(scenario), step)
