"""The desired configuration of Choi's controller (x_d, x_d' of C 8) over time.

- ``choi_configuration``: x = (q_1, q_2, x_0) with alpha(x) = 0 (C 4) for an
  object pose, the arms by the station's inverse kinematics
  (``choi_configurations`` for many poses at once).
- ``ChoiSchedule``: per ``controller.choi.mode``: "closed" follows the
  scenario's trajectory (hold or circle) on the manifold, x_d' = N r_d';
  "open" moves the free arms by a minimum-jerk joint motion from their offset
  start (``schedule.approach_offset``) to the grasp configuration; "switch"
  does the approach, grasps at ``schedule.grasp_time`` and carries the
  object by a minimum-jerk motion to ``schedule.goal_pose``.
- ``ChoiReference``: the LeafSystem that outputs it.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from coopmanip.diagrams.errors import ScenarioError
from coopmanip.diagrams.scenario import per_arm
from coopmanip.diagrams.station import MIN_JACOBIAN_SINGULAR_VALUE
from coopmanip.systems import chain_kinematics as ck
from coopmanip.systems import closed_chain as cc
from coopmanip.systems.desired_trajectory import CircleReference, minimum_jerk
from coopmanip.systems.errors import KinematicsError

REFERENCE_NAME = "choi.reference"
# Poses checked along the circle before a run (one every 15 degrees).
_CIRCLE_CHECKS = 25


def _grasp_poses(scenario, r_o):
    """Per arm, the wrist pose (x, z, phi) on its grasp point with the object at r_o."""
    c, s = math.cos(r_o[2]), math.sin(r_o[2])
    out = []
    for arm in scenario.arms:
        px, pz = arm.grasp.position
        out.append(np.array([r_o[0] + c * px - s * pz, r_o[1] + s * px + c * pz, r_o[2] + arm.grasp.angle]))
    return out


def _unconditioned(scenario, layout, r_o, sigma):
    """ScenarioError of the first arm whose Jacobian's least singular value
    (``sigma``, per arm) is below the station's bound, or None."""
    for i, arm in enumerate(scenario.arms):
        if sigma[i] < MIN_JACOBIAN_SINGULAR_VALUE:
            return ScenarioError(f"arms[{i}] ({arm.name})", np.asarray(r_o).round(4).tolist(),
                                 f"near-singular (smallest singular value {sigma[i]:.4f})")
    return None


def choi_configurations(scenario, layout, poses, *, check=True):
    """x with alpha(x) = 0 for every object pose in ``poses`` (B x 3).

    Args:
        check: also refuse near-singular poses (as the station does).

    Returns:
        (X, errors): X (B x 3n, NaN rows where refused) and per pose None or
        the ScenarioError naming the arm that cannot reach or is
        near-singular.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    kinematics = dict(zip(layout.arm_names, layout.kinematics))
    X = np.full((len(poses), 3 * layout.n), np.nan)
    errors = [None] * len(poses)
    for k, r_o in enumerate(poses):
        q = []
        for i, (arm, pose) in enumerate(zip(scenario.arms, _grasp_poses(scenario, r_o))):
            try:
                q.append(kinematics[arm.name].inverse_kinematics(pose, elbow=arm.elbow))
            except KinematicsError as e:
                errors[k] = ScenarioError(f"arms[{i}] ({arm.name})", r_o.round(4).tolist(), str(e))
                break
        else:
            X[k] = np.concatenate(q + [r_o])
    if check:
        ok = np.array([e is None for e in errors])
        if ok.any():
            # The conditioning of every arm at every pose, in one pass.
            sigma = np.stack([np.linalg.svd(J, compute_uv=False)[..., -1]
                              for J in ck.arm_jacobians(layout, X[ok])], axis=-1)
            for k, s in zip(np.flatnonzero(ok), sigma):
                errors[k] = _unconditioned(scenario, layout, poses[k], s)
                if errors[k] is not None:
                    X[k] = np.nan
    return X, errors


def choi_configuration(scenario, layout, r_o, *, check=True):
    """x = (q_1, q_2, x_0) with alpha(x) = 0 for the object at ``r_o``.

    Raises:
        ScenarioError: an arm cannot reach, or (``check``) is near-singular.
    """
    X, (error,) = choi_configurations(scenario, layout, [r_o], check=check)
    if error is not None:
        raise error
    return X[0]


def _min_jerk_segment(t, t0, duration, a, b):
    s, ds, _ = minimum_jerk((t - t0) / duration)
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a + s * (b - a), (ds / duration) * (b - a)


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
        object_reference: t -> (r, r', r'') of the closed chain's object.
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
            x[:6] += self.approach_offset
        return x

    def __call__(self, t):
        """(x_d, x_d'), 9 entries each, at time t."""
        if not self.closed_at(t):
            start = self.arm_start()
            q, qd = _min_jerk_segment(t, 0.0, self.schedule.approach_time, start[:6], self.x_grasp[:6])
            return np.concatenate([q, self.x_grasp[6:]]), np.concatenate([qd, np.zeros(3)])
        r, rd, _ = self.object_reference(t)
        # The path was checked for reach when the schedule was made.
        x = choi_configuration(self.scenario, self.layout, r, check=False)
        p = ck.grasp_vectors(self.layout, x)
        qd = [np.linalg.solve(ck.grasp_constraint_block(ck.arm_jacobian(kin, x[3 * i : 3 * i + 3]), p[i]), rd)
              for i, kin in enumerate(self.layout.kinematics)]
        return x, np.concatenate(qd + [rd])


def make_schedule(scenario, layout):
    """The ChoiSchedule of ``scenario``, its whole path checked for reach.

    Raises:
        ScenarioError: the start, the goal or a point of the circle is out of
            an arm's reach or near-singular.
    """
    r0 = np.asarray(scenario.object.initial_pose, dtype=float)
    c = scenario.controller.choi
    if c.mode == "switch":
        w = c.schedule

        def reference(t):
            r, rd = _min_jerk_segment(t, w.carry_start, w.carry_time, r0, w.goal_pose)
            return r, rd, np.zeros(3)

        check = [w.goal_pose]
    elif scenario.trajectory.type == "circle":
        t = scenario.trajectory
        reference = CircleReference(start=tuple(r0), radius=t.radius, period=t.period,
                                    revolutions=t.revolutions)
        check = [r0 + t.radius * np.array([np.cos(phi) - 1, np.sin(phi), 0])
                 for phi in np.linspace(0.0, 2 * np.pi, _CIRCLE_CHECKS)]
    else:
        def reference(t):
            return r0, np.zeros(3), np.zeros(3)

        check = []
    for pose in check:
        choi_configuration(scenario, layout, pose)
    offsets = per_arm(c.schedule.approach_offset, layout.arm_names)
    offset = np.concatenate([np.zeros(3) if offsets[a] is None else offsets[a] for a in layout.arm_names])
    return ChoiSchedule(mode=c.mode, schedule=c.schedule, scenario=scenario, layout=layout,
                        x_grasp=choi_configuration(scenario, layout, r0), approach_offset=offset,
                        object_reference=reference)


class ChoiReference(LeafSystem):
    """The desired configuration of C 8 from a ChoiSchedule.

    .. pydrake_system::

        name: ChoiReference
        output_ports:
        - desired_state

    ``desired_state`` is (x_d, x_d') in Choi's order (18 entries), a
    function of time only.
    """

    def __init__(self, schedule):
        super().__init__()
        self._schedule = schedule
        self.DeclareVectorOutputPort("desired_state", BasicVector(18), self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    @property
    def schedule(self):
        return self._schedule

    def _calc(self, context, output):
        x, xd = self._schedule(context.get_time())
        output.SetFromVector(np.concatenate([x, xd]))
