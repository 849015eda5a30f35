"""The desired object motion of a scenario (``trajectory``), as a function of
time: the scene's circle (``circle_reference`` of
diagrams/station/{planar,spatial}_scene.py: the paper's experiment, the spatial
reference scenario's circle with a yaw), or a hold at the start."""

import numpy as np

from coopmanip.diagrams.station.station import SCENES


def make_reference(scenario):
    """t -> (r^d, r'^d, r''^d) of ``scenario.trajectory``: planar
    ``CircleReference`` (r = (x, z, theta)); spatial
    ``SpatialCircleReference`` (r = (p, roll, pitch, yaw), twists (v, w)),
    the start pose ``object.initial_pose``. A hold is a circle of radius 0
    (and, spatially, no yaw)."""
    circle = scenario.trajectory.type == "circle"
    return SCENES[scenario.task_space].circle_reference(scenario, scenario.trajectory.radius if circle else 0.0,
                                                        circle)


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
