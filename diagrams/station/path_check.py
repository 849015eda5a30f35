"""The desired-path check: can every arm follow the object's desired path?

Both controllers run it before a run (diagrams/controllers/kawasaki/wiring.py
``check_desired_path``, diagrams/controllers/choi/schedule.py
``make_schedule``), on their own desired motion sampled every
``STEP_S`` (desired_motion.py ``sample_times``): at each sample each arm's grasp frame follows
from the object pose and the grasp, X_WO X_OC, and its arm kind's ``solve``
must succeed: the inverse kinematics from the previous sample's solution (the
first from the arm's seed, so the start's branch is followed; the planar
closed form on its elbow branch), the joint limits, σ_min(J) at or above the
station's bound. The start itself is the first sample.
"""

import numpy as np

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.station.arms import arms_of
from coopmanip.diagrams.station.station import MIN_JACOBIAN_SINGULAR_VALUE, SCENES
from coopmanip.systems.common.errors import KinematicsError

# Spacing (s) of the samples of a desired path checked before a run.
STEP_S = 0.01


def check_path(scenario, reference, times, model=None, path=None):
    """Raises ScenarioError unless every arm can follow the object poses
    ``reference(t)[0]`` at ``times`` (module docstring); returns {arm: q} at
    the last time.

    Args:
        model: the StationModel whose arm kinds and grasp frames to use
            (None: the scenario's, which are the same objects).
        path: (field, value), the scenario fields that set ``reference``
            for the error (None: ``trajectory_fields``).

    Raises:
        ScenarioError: naming the fields that set the path (``path``), the
            time along it, the object pose
            there and the arm that cannot follow.
    """
    space = task_space_of(scenario)
    if model is None:
        kinds = arms_of(scenario)
        grasps = {arm.name: SCENES[space.name].grasp_frame(arm) for arm in scenario.arms}
    else:
        kinds, grasps = model.arm_kinds, model.grasp_frames
    q = {arm.name: None for arm in scenario.arms}
    for t in times:
        r = reference(float(t))[0]
        X_WO = space.world_pose(r)
        for i, arm in enumerate(scenario.arms):
            X_WC = X_WO @ grasps[arm.name]
            try:
                q[arm.name] = kinds[arm.name].solve(X_WC, guess=q[arm.name],
                                                    min_singular_value=MIN_JACOBIAN_SINGULAR_VALUE)
            except KinematicsError as e:
                raise ScenarioError(*(path or trajectory_fields(scenario)),
                                    f"arms[{i}] ({arm.name}) cannot follow this path at t = {t:.3f} s, "
                                    f"where the object is at {np.round(r, 4).tolist()} and the arm's "
                                    f"grasp frame at {np.round(X_WC.translation(), 4).tolist()}: {e}") from None
    return q


def trajectory_fields(scenario):
    """("trajectory", its values and the start pose): the fields that set the
    desired path of ``make_reference``."""
    t = scenario.trajectory
    return "trajectory", {"type": t.type, "radius": t.radius, "period": t.period, "revolutions": t.revolutions,
                          "object.initial_pose": [float(v) for v in scenario.object.initial_pose]}
