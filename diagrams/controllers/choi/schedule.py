"""The desired configuration of Choi's controller (x_d, x_d' of C 8) over time, planar or spatial.

- ``choi_configuration``: x = (q_1, q_2, x_0) with alpha(x) = 0 (C 4) for an
  object pose (planar (x, z, theta), spatial (x, y, z, roll, pitch, yaw)),
  the arms by their arm kinds' inverse kinematics, with the start's checks
  (the planar closed form on the scenario's elbow branch; otherwise damped
  least squares from the start configuration, so that the whole path stays
  on the start's branch) (``choi_configurations`` for many poses at once).
- ``ChoiSchedule``: per ``controller.choi.mode``: "closed" follows the
  scenario's trajectory (hold, the circle, spatially the spatial reference scenario's circle in
  x-z with the yaw 0.2 sin(phi)) on the manifold, x_d' = N r_d'; "open"
  moves the free arms by a minimum-jerk joint motion from their offset
  start (``schedule.approach_offset``) to the grasp configuration; "switch"
  does the approach, grasps at ``schedule.grasp_time`` and carries the
  object by a minimum-jerk motion to ``schedule.goal_pose`` (spatially the
  position along the line and the orientation about the one axis of
  R_goal R_0^T).
- ``ChoiReference``: the LeafSystem that outputs it.
"""

import dataclasses as dc
import functools

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import per_arm
from coopmanip.diagrams.station.arms import arms_of
from coopmanip.diagrams.station.desired_motion import make_reference, sample_times, times_between
from coopmanip.diagrams.station.path_check import STEP_S as PATH_STEP_S
from coopmanip.diagrams.station.path_check import check_path
from coopmanip.diagrams.station.station import SCENES
from coopmanip.systems.arms.arm_kind import MIN_SINGULAR_VALUE
from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.common.desired_trajectory import minimum_jerk
from coopmanip.systems.common.errors import KinematicsError

REFERENCE_NAME = "choi.reference"


def _arm_solvers(scenario, layout):
    """Per arm, (its ArmKind, X_OC its grasp frame in the object frame, its
    name): looked up once for many poses (a grid, a path's ticks)."""
    kinds = arms_of(scenario)
    scene = SCENES[layout.task_space.name]
    return [(kinds[arm.name], scene.grasp_frame(arm), arm.name) for arm in scenario.arms]


def _arm_configurations(solvers, task_space, r_o, guesses, *, check):
    """Per arm, q placing its grasp frame X_WO X_OC on the object at pose r_o,
    by its arm kind (``_arm_solvers``) from ``guesses`` (per arm; the planar
    closed form needs none): with ``check``, ``ArmKind.solve`` (the joint
    limits and the station's conditioning bound, as at the start), else its
    inverse kinematics alone; or the ScenarioError naming the arm."""
    X_WO = task_space.world_pose(r_o)
    q = []
    for i, (kind, X_OC, name) in enumerate(solvers):
        X_WG = X_WO @ X_OC
        try:
            q.append(kind.solve(X_WG, guess=guesses[i]) if check
                     else kind.kinematics.inverse_kinematics(X_WG, guess=guesses[i]))
        except KinematicsError as e:
            return ScenarioError(f"arms[{i}] ({name})", np.asarray(r_o).round(4).tolist(), str(e))
    return q


def start_guess(scenario, layout):
    """Per arm, the joint positions of the start pose: each arm kind's start
    (from its seed, the redundancy of an arm with more joints than the task
    space resolved toward its nominal posture), as the station solves it: the
    guess every other pose is solved from."""
    kinds = arms_of(scenario)
    scene = SCENES[layout.task_space.name]
    X_WO = layout.task_space.world_pose(scenario.object.initial_pose)
    q = []
    for i, arm in enumerate(scenario.arms):
        try:
            q.append(kinds[arm.name].start(X_WO @ scene.grasp_frame(arm)))
        except KinematicsError as e:
            raise ScenarioError(f"arms[{i}] ({arm.name})", np.asarray(scenario.object.initial_pose).round(4).tolist(),
                                str(e)) from None
    return q


def choi_configurations(scenario, layout, poses, *, check=True, guess=None):
    """x with alpha(x) = 0 for every object pose in ``poses`` (B x m).

    Args:
        check: also refuse poses past a joint limit or near-singular (as the
            station does).
        guess: a configuration x whose arm joints start the inverse
            kinematics (default: the start pose's, ``start_guess``).

    Returns:
        (X, errors): X (B x (2n + m), NaN rows where refused) and per pose
        None or the ScenarioError naming the arm that cannot reach or is
        near-singular.
    """
    m = layout.m
    poses = np.asarray(poses, dtype=float).reshape(-1, m)
    X = np.full((len(poses), layout.size()), np.nan)
    errors = [None] * len(poses)
    guesses = (start_guess(scenario, layout) if guess is None
               else ck.split_arms(layout, np.asarray(guess, dtype=float)))
    solvers = _arm_solvers(scenario, layout)
    for k, r_o in enumerate(poses):
        q = _arm_configurations(solvers, layout.task_space, r_o, guesses, check=check)
        if isinstance(q, ScenarioError):
            errors[k] = q
        else:
            X[k] = np.concatenate(q + [r_o])
    return X, errors


def choi_configurations_batched(scenario, layout, poses):
    """``choi_configurations(scenario, layout, poses)`` (with the checks) in
    one pass of numpy per arm where every arm's kinematics has a closed form
    for many poses (the planar arms' ``closed_form_inverse_many``; the
    stability grid): the grasp frames' poses (the task space's
    ``frame_poses``), the closed form, the joint limits and sigma_min(J) on
    the whole stack. Equal to the pose-by-pose solve to rounding; a pose any
    arm refuses is solved again pose by pose, which gives its ScenarioError.
    Otherwise the same as ``choi_configurations``."""
    solvers = _arm_solvers(scenario, layout)
    if not all(hasattr(kind.kinematics, "closed_form_inverse_many") for kind, _, _ in solvers):
        return choi_configurations(scenario, layout, poses)
    ts = layout.task_space
    poses = np.asarray(poses, dtype=float).reshape(-1, layout.m)
    ok = np.ones(len(poses), dtype=bool)
    arms = []
    for i, (kind, X_OC, _) in enumerate(solvers):
        try:
            Q, reached = kind.kinematics.closed_form_inverse_many(ts.frame_poses(poses, X_OC),
                                                                  elbow=kind.kinematics.elbow)
        except KinematicsError:  # no closed form for this arm (its number of joints)
            return choi_configurations(scenario, layout, poses)
        lower, upper = kind.position_limits
        ok &= reached & np.all((Q >= lower) & (Q <= upper), axis=1)
        J = layout.chains[i].grasp_pose_and_jacobian(np.where(ok[:, None], Q, 0.0))[2]
        ok &= np.linalg.svd(J, compute_uv=False)[:, -1] >= MIN_SINGULAR_VALUE
        arms.append(Q)
    X = np.full((len(poses), layout.size()), np.nan)
    X[ok] = np.concatenate(arms + [poses], axis=1)[ok]
    errors = [None] * len(poses)
    refused = np.flatnonzero(~ok)
    if len(refused):
        X[refused], again = choi_configurations(scenario, layout, poses[refused])
        for k, e in zip(refused, again):
            errors[k] = e
    return X, errors


def choi_configuration(scenario, layout, r_o, *, check=True, guess=None):
    """x = (q_1, q_2, x_0) with alpha(x) = 0 for the object at ``r_o``.

    Raises:
        ScenarioError: an arm cannot reach, or (``check``) is near-singular.
    """
    X, (error,) = choi_configurations(scenario, layout, [r_o], check=check, guess=guess)
    if error is not None:
        raise error
    return X[0]


def _min_jerk_segment(t, t0, duration, a, b):
    s, ds, _ = minimum_jerk((t - t0) / duration)
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a + s * (b - a), (ds / duration) * (b - a)


def _carry(task_space, t, t0, duration, r0, goal):
    """The min-jerk carry of the object at time t: the task space's
    interpolation from r0 to goal at s(t), its twist s' d/ds."""
    s, ds, _ = minimum_jerk((t - t0) / duration)
    return (task_space.interpolate_pose(r0, goal, s),
            (ds / duration) * task_space.interpolation_twist(r0, goal), np.zeros(task_space.m))


@dc.dataclass(frozen=True)
class ChoiSchedule:
    """The desired configuration (x_d, x_d') of C 8 as a function of time.

    Attributes:
        mode: ``controller.choi.mode``.
        schedule: ``controller.choi.schedule`` (its times and goal).
        scenario: the scenario (its arms, for the inverse kinematics).
        layout: the ChainLayout (kinematics and grasps).
        x_grasp: x with alpha = 0 at the object's initial pose.
        approach_offset: the arms' joint offsets at t = 0 (2n), Choi's order.
        object_reference: t -> (r, r', r'') of the closed chain's object
            (spatial r = (p, rpy), r' the twist (v, w)).
    """

    mode: str
    schedule: object
    scenario: object
    layout: cc.ChainLayout
    x_grasp: np.ndarray
    approach_offset: np.ndarray
    object_reference: object

    def closed_at(self, t):
        """Whether the arms hold the object at time t."""
        return self.mode == "closed" or (self.mode == "switch" and t >= self.schedule.grasp_time)

    def arm_start(self):
        """x of the arms at t = 0 (with the object's initial pose)."""
        x = self.x_grasp.copy()
        if self.mode != "closed":
            x[: self.layout.num_arm_joints] += self.approach_offset
        return x

    def __call__(self, t):
        """(x_d, x_d'), 2n + m entries each, at time t."""
        arms, m = self.layout.num_arm_joints, self.layout.m
        if not self.closed_at(t):
            start = self.arm_start()
            q, qd = _min_jerk_segment(t, 0.0, self.schedule.approach_time, start[:arms], self.x_grasp[:arms])
            return np.concatenate([q, self.x_grasp[arms:]]), np.concatenate([qd, np.zeros(m)])
        r, rd, _ = self.object_reference(t)
        # The path was checked for reach when the schedule was made.
        x = self._configuration(r)
        frames = ck.arm_frames(self.layout, x)
        p = ck.grasp_vectors(self.layout, x, frames=frames)
        J = [f[2] for f in frames]
        # q_i' = A_i^+ r': the object's desired twist through each arm, with
        # no self-motion (A_i^+ = A_i^-1 for a square arm).
        qd = [_joint_rate(ck.constraint_block(self.layout, J[i], p[i]), rd) for i in range(2)]
        return x, np.concatenate(qd + [rd])

    @functools.cached_property
    def _solvers(self):
        """``_arm_solvers`` of the schedule's arms, looked up once, not every
        tick (a frozen dataclass allows the cache)."""
        return _arm_solvers(self.scenario, self.layout)

    def _configuration(self, r_o):
        """``choi_configuration(scenario, layout, r_o, check=False,
        guess=x_grasp)``, the same numbers, with the arms looked up once."""
        r_o = np.asarray(r_o, dtype=float)
        q = _arm_configurations(self._solvers, self.layout.task_space, r_o,
                                ck.split_arms(self.layout, self.x_grasp), check=False)
        if isinstance(q, ScenarioError):
            raise q
        return np.concatenate(q + [r_o])


def _joint_rate(A, rd):
    """A^+ rd: the least-norm joint rate giving the twist rd (A^-1 rd if A is square)."""
    return np.linalg.solve(A, rd) if A.shape[0] == A.shape[1] else np.linalg.pinv(A) @ rd


def make_schedule(scenario, layout):
    """The ChoiSchedule of ``scenario``, its whole path checked: the
    trajectory, or the carry of "switch", every 10 ms
    (diagrams/station/path_check.py, the Kawasaki check's).

    Raises:
        ScenarioError: a point of the path is out of an arm's reach, past a
            joint limit or near-singular.
    """
    r0 = np.asarray(scenario.object.initial_pose, dtype=float)
    c = scenario.controller.choi
    if c.mode == "switch":
        w = c.schedule

        def reference(t):
            return _carry(layout.task_space, t, w.carry_start, w.carry_time, r0, w.goal_pose)

        times = times_between(w.carry_start, w.carry_start + w.carry_time, PATH_STEP_S)
        path = ("controller.choi.schedule", {"goal_pose": [float(v) for v in w.goal_pose],
                                             "carry_start": w.carry_start, "carry_time": w.carry_time,
                                             "object.initial_pose": r0.tolist()})
    else:
        # The scenario's trajectory (a hold: the circle of radius 0).
        reference = make_reference(scenario)
        times = sample_times(scenario, PATH_STEP_S)
        path = None
    check_path(scenario, reference, times, path=path)
    # A closed chain starts on its grasp: the offsets (validated for the
    # other modes only) are not read.
    offsets = per_arm(c.schedule.approach_offset if c.mode != "closed" else {}, layout.arm_names)
    offset = np.concatenate([np.zeros(n) if offsets[a] is None else offsets[a]
                             for a, n in zip(layout.arm_names, layout.arm_sizes)])
    return ChoiSchedule(mode=c.mode, schedule=c.schedule, scenario=scenario, layout=layout,
                        x_grasp=choi_configuration(scenario, layout, r0),
                        approach_offset=offset, object_reference=reference)


class ChoiReference(LeafSystem):
    """The desired configuration of C 8 from a ChoiSchedule.

    .. pydrake_system::

        name: ChoiReference
        output_ports:
        - desired_state

    ``desired_state`` is (x_d, x_d') in Choi's order (2 (2n + m) entries:
    18 planar, 36 spatial), a function of time only.
    """

    def __init__(self, schedule):
        super().__init__()
        self._schedule = schedule
        self.DeclareVectorOutputPort("desired_state", BasicVector(2 * schedule.layout.size()), self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    @property
    def schedule(self):
        return self._schedule

    def _calc(self, context, output):
        x, xd = self._schedule(context.get_time())
        output.SetFromVector(np.concatenate([x, xd]))
