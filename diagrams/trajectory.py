"""The desired object motion of a scenario (``trajectory``), as a function of
time: the circle of the paper's experiment (docs/scenarios.md) or a hold at the start."""

import numpy as np

from coopmanip.systems.desired_trajectory import CircleReference


def make_reference(scenario):
    """t -> (r^d, r'^d, r''^d) of ``scenario.trajectory``."""
    t = scenario.trajectory
    radius = t.radius if t.type == "circle" else 0.0
    return CircleReference(start=tuple(scenario.object.initial_pose), radius=radius, period=t.period,
                           revolutions=t.revolutions)


def motion_end(scenario):
    """The time the desired motion stops moving (or the run's end, if sooner)."""
    t = scenario.trajectory
    if t.type == "circle":
        return min(scenario.duration, t.period * t.revolutions)
    return scenario.duration


def sample_times(scenario, step):
    """Times every ``step`` over the desired motion, its end included."""
    end = motion_end(scenario)
    return np.append(np.arange(0.0, end, step), end)
