"""One arm's check of the object-pose measurement against its own kinematics
(decentralized fault detection; docs/identification.md).

Through a rigid grasp the arm's encoders already give the object's pose:
with X_WC(q) its grasp frame by forward kinematics and X_OC that frame in
the object (the grasp),

    X_WO^(i) = X_WC(q_i) X_OC⁻¹                       (C 3's r_i(q_i))
    ṙ_o^(i) = W_i⁻ᵀ J_i(q_i) q̇_i                      (K 20: ṙ_i = W_iᵀ ṙ_o)

Each tick the arm compares the measured object pose with X_WO^(i), alone
(no other arm's signal): position distance d and rotation angle α of the
task space's pose error. The measurement is faulty while d > max_distance
or α > max_angle (or it is not a number), and healthy again once it has
agreed for ``hold_off_ticks`` ticks in a row; while it is faulty the arm
uses its own kinematic object state. A dropout (the tracker holds its last
sample), a frozen pose and a late sample (jitter) all disagree by the
object's motion since the sample: v Δt, which a check of the reading alone
cannot see.

The thresholds follow from the noise of both (``pose_thresholds``,
docs/identification.md): the measurement's pose noise and delay times the
path's speed, the kinematic pose's encoder quantization, and a floor above
the grasp's compliance.

The check is a pure function on a state vector (``PoseCheck.evaluate``);
``PoseCrossCheck`` wraps it with the kinematics.
"""

import dataclasses as dc
import math
from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer


def kinematic_object_state(task_space, X_WC, grasp_twist, X_OC, grasp_point):
    """The object state (the task space's layout) that the arm's kinematics
    give through its grasp: X_WO = X_WC X_OC⁻¹, ṙ_o = W_i⁻ᵀ ṙ_i.

    Args:
        X_WC: the arm's grasp frame (RigidTransform) by forward kinematics.
        grasp_twist: ṙ_i = J_i q̇_i (m, the task layout).
        X_OC: the grasp frame in the object frame.
        grasp_point: p_oci^O (planar 2, spatial 3 entries).
    """
    at_rest = task_space.object_state(task_space.from_drake_pose(X_WC @ X_OC.inverse()), np.zeros(task_space.m))
    motion = task_space.split_object_state(at_rest)
    W_i = task_space.grasp_block(task_space.grasp_vector(motion.R, grasp_point))
    return task_space.object_state(motion.pose, np.linalg.solve(W_i.T, grasp_twist))


def pose_disagreement(task_space, measured_pose, kinematic_pose):
    """(distance, angle) between two object poses: the norms of the position
    and rotation parts of the task space's pose error."""
    e = task_space.pose_error(measured_pose, kinematic_pose)
    p = task_space.position_size
    return float(np.linalg.norm(e[:p])), float(np.linalg.norm(e[p:]))


# The thresholds' floors (m, rad): ten times and more the disagreement of the
# fault-free ideal runs (the welds' compliance: 1 um planar, 0.25 um spatial;
# docs/identification.md), so a run with ideal sensors has thresholds too.
DISTANCE_FLOOR = 2e-5
ANGLE_FLOOR = 2e-4
# Standard deviations of the pose noise the thresholds cover.
NOISE_SIGMAS = 6.0


def pose_thresholds(*, speed, angular_speed, delay, encoder_resolution, position_sensitivity, angle_sensitivity,
                    position_noise_std, angle_noise_std, position_size, angle_size):
    """(max_distance, max_angle) of one arm's check from the sensors:

        d_max = v_max τ + Σ_j |∂p/∂q_j| δ/2 + 6 √n_p σ_p + d_0
        α_max = ω_max τ + Σ_j |∂θ/∂q_j| δ/2 + 6 √n_θ σ_θ + α_0

    the path's fastest motion over the measurement's delay τ, the encoder
    quantization δ through the arm (its column norms of J at the start), and
    six standard deviations of the pose noise over the n_p position (n_θ
    angle) entries; d_0, α_0 the floors (``DISTANCE_FLOOR``, ``ANGLE_FLOOR``).
    """
    distance = (speed * delay + position_sensitivity * encoder_resolution / 2.0
                + NOISE_SIGMAS * math.sqrt(position_size) * position_noise_std + DISTANCE_FLOOR)
    angle = (angular_speed * delay + angle_sensitivity * encoder_resolution / 2.0
             + NOISE_SIGMAS * math.sqrt(angle_size) * angle_noise_std + ANGLE_FLOOR)
    return float(distance), float(angle)


class PoseVerdict(NamedTuple):
    healthy: bool
    failed: bool  # the disagreement beyond a threshold at this tick
    next_state: np.ndarray


@dc.dataclass(frozen=True)
class PoseCheck:
    """The thresholds of one arm's pose check.

    Attributes:
        max_distance: m.  max_angle: rad.
        hold_off_ticks: ticks of agreement before the measurement is used again.
    """

    max_distance: float
    max_angle: float
    hold_off_ticks: int

    def __post_init__(self):
        if not (self.max_distance > 0 and self.max_angle > 0 and self.hold_off_ticks >= 0):
            raise ValueError(f"a pose check needs max_distance > 0, max_angle > 0, hold_off_ticks >= 0, not "
                             f"{self.max_distance}, {self.max_angle}, {self.hold_off_ticks}")

    def initial_state(self):
        """[ticks agreed (capped at the hold-off), healthy, failed ticks so far,
        distance, angle]: healthy, nothing seen."""
        return np.array([float(self.hold_off_ticks), 1.0, 0.0, 0.0, 0.0])

    @staticmethod
    def last_verdict(state):
        """(healthy, failed ticks so far, distance, angle) of the tick that produced ``state``."""
        return bool(state[1] > 0.5), int(state[2]), float(state[3]), float(state[4])

    def evaluate(self, state, distance, angle):
        """The verdict of one tick's disagreement given the check's ``state``."""
        failed = not (distance <= self.max_distance and angle <= self.max_angle)
        passed = 0.0 if failed else min(state[0] + 1.0, float(self.hold_off_ticks))
        healthy = not failed and passed >= self.hold_off_ticks
        # A disagreement that is not a number is kept out of the state.
        shown = [v if math.isfinite(v) else -1.0 for v in (distance, angle)]
        next_state = np.array([passed, float(healthy), state[2] + float(failed), *shown])
        return PoseVerdict(healthy=healthy, failed=failed, next_state=next_state)


class PoseCrossCheck(LeafSystem):
    """One arm's object-pose check at the control period.

    .. pydrake_system::

        name: PoseCrossCheck
        input_ports:
        - object_state
        - estimated_state
        output_ports:
        - object_state
        - pose_healthy
        - pose_disagreement
        - pose_failed_ticks

    ``object_state`` in: the measured object state (the task space's layout);
    ``estimated_state``: this arm's (q, q̇). ``object_state`` out: the
    measurement while it agrees with the arm's kinematics, else the
    kinematic object state (module docstring): what this arm's controller
    reads. ``pose_healthy`` (1 or 0) and ``pose_disagreement`` (distance,
    angle) are those of the last tick (from the state: what a log shows);
    ``pose_failed_ticks`` counts the ticks that disagreed so far (a log
    sampled slower than the ticks misses none).

    Args:
        task_space: PLANAR or SPATIAL.
        grasp_pose: q -> X_WC, the arm's grasp frame by forward kinematics.
        jacobian: q -> J_i (m × n), ṙ_i = J_i q̇ in the task layout.
        X_OC: the grasp frame in the object frame.
        grasp_point: p_oci^O (planar 2, spatial 3 entries).
        check: a PoseCheck.
        num_joints: n.
        period: the control period h (s).
    """

    def __init__(self, *, task_space, grasp_pose, jacobian, X_OC, grasp_point, check, num_joints, period):
        super().__init__()
        self._ts = task_space
        self._grasp_pose, self._jacobian = grasp_pose, jacobian
        self._X_OC = X_OC
        self._grasp_point = np.asarray(grasp_point, dtype=float)
        self._check = check
        self._n = int(num_joints)
        size = task_space.object_state_size
        self._measured = self.DeclareVectorInputPort("object_state", size)
        self._arm = self.DeclareVectorInputPort("estimated_state", 2 * self._n)
        self._state = self.DeclareDiscreteState(check.initial_state())
        self._verdict = self.DeclareCacheEntry(
            "pose verdict",
            ValueProducer(allocate=AbstractValue.Make(object()).Clone, calc=self._calc_verdict),
            {self.all_input_ports_ticket(), self.xd_ticket()},
        )
        self.DeclareVectorOutputPort("object_state", BasicVector(size),
                                     lambda context, output: output.SetFromVector(self._verdict.Eval(context)[1]),
                                     prerequisites_of_calc={self._verdict.ticket()})

        def last(entry):
            def calc(context, output):
                verdict = PoseCheck.last_verdict(context.get_discrete_state().get_value(self._state))
                output.SetFromVector(np.atleast_1d(np.asarray(verdict, dtype=float)[entry]))
            return calc

        self.DeclareVectorOutputPort("pose_healthy", BasicVector(1), last(0), prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("pose_disagreement", BasicVector(2), last(slice(2, 4)),
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("pose_failed_ticks", BasicVector(1), last(1),
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _calc_verdict(self, context, value):
        x = self._arm.Eval(context)
        q, v = x[: self._n], x[self._n:]
        kinematic = kinematic_object_state(self._ts, self._grasp_pose(q), self._jacobian(q) @ v, self._X_OC,
                                           self._grasp_point)
        measured = self._measured.Eval(context)
        if np.all(np.isfinite(measured)):
            distance, angle = pose_disagreement(self._ts, self._ts.split_object_state(measured).pose,
                                                self._ts.split_object_state(kinematic).pose)
        else:
            distance = angle = math.nan
        verdict = self._check.evaluate(context.get_discrete_state().get_value(self._state), distance, angle)
        value.set_value((verdict, measured if verdict.healthy else kinematic))

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._state, self._verdict.Eval(context)[0].next_state)
