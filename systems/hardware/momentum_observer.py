"""One arm's generalized-momentum observer: its external joint torque from its
own model, encoders and commanded torques alone (De Luca & Mattone, ICRA
2005; Haddadin, De Luca & Albu-Schäffer, IEEE T-RO 33(6), 2017;
docs/identification.md).

    r = K_I (p − ∫₀ᵗ (τ + Cᵀ(q, q̇) q̇ − g(q) − D q̇ + τ_known + r) ds − p(0)),   p = H(q) q̇

With the arm's dynamics H q̈ + C q̇ + g + D q̇ = τ + τ_ext and Ḣ = C + Cᵀ
(Christoffel C, K P2), ṗ = τ + Cᵀ q̇ − g − D q̇ + τ_ext, so

    ṙ = K_I (τ_ext − τ_known − r):

r is τ_ext − τ_known through a first-order low-pass of time constant 1 / K_I,
from no acceleration and no other arm. τ_known is what the arm already
accounts for; with its wrist reading, τ_known = −J_iᵀ F_i (the arm feels −F_i,
K 8; J_i its task Jacobian at the grasp point, F_i in the task layout), and
r becomes the disagreement between the arm's dynamics and its sensor: J_iᵀ b
for a sensor bias b, zero for a healthy sensor up to noise and model error.

The wrist check (``BiasCheck``). For a square J_i, b̂ = J_i⁻ᵀ r is the
disagreement in the sensor's own units: the wrench the sensor misreports
through the same low-pass, b̂ = b for a constant bias b (and J_i⁻ᵀ of any
model error). White noise of σ per entry leaves σ √(K_I h / (2 − K_I h))
on b̂ (``filtered_noise_std``). The check tares b̂ over a window at the
start (an F/T sensor's usual tare, done by the arm alone: the calibration
offset it runs with) and flags the sensor once |b̂ − tare| exceeds
``threshold`` on an entry: a drift of the bias, not the bias itself.

Cᵀ q̇ = Ḣ q̇ − C q̇ (``momentum_terms``): C q̇ is Drake's ``CalcBiasTerm``, g
= −``CalcGravityGeneralizedForces``, D the joints' viscous damping, H
``CalcMassMatrix`` (reflected rotor inertia included), and Ḣ q̇ the central
difference of H along q̇, (H(q + ε q̇) − H(q − ε q̇)) q̇ / (2ε), ε = 1e-6 s
(truncation O(ε²), rounding ~1e-10 of H: 3e-13 from AutoDiff's, measured on
the planar arm, at a fifth of its cost).

Discrete at the control period h. Each tick k reads what the step that
just ended brought: the state q_k, q̇_k at its end, the torque τ_k−1 the
drives applied over it, and the wrist reading (its mean constraint wrench),
so with β = Cᵀ q̇ − g − D q̇ kept from the last tick,

    I_k = I_k−1 + h (τ_k−1 + β_k−1 + r_k−1 + τ_known,k−1),   r_k = K_I (p_k − p_0 − I_k),

and r_k = (1 − K_I h) r_k−1 + K_I h (τ_ext − τ_known) + O(h²) (β explicit,
the plant's damping implicit): stable for K_I h < 2, without overshoot
below 1. The first tick sets p_0. Reading the torque of the step that
ended, not the controller's command for the coming one, is what makes the
law exact on Drake's discrete plant: with its sampled output ports an update
at t_k already reads the state at the end of the step that starts at t_k
(the state a logger records at t_k+1), and a controller's actuation port
evaluated there is its command for the step after (with the desired motion
and its own state of t_k, not of t_k+1): a residual of 1.1 % of the torque
in a UR5 swinging every joint, against 4e-4 with the plant's
``net_actuation`` (tests/test_momentum_observer.py).
"""

import dataclasses as dc
from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import JointIndex
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

# The time step (s) of the central difference of H along q̇ (module docstring).
_DIFFERENCE_STEP_S = 1e-6


class MomentumTerms(NamedTuple):
    """H(q) and β(q, q̇) = Cᵀ q̇ − g − D q̇ of one state."""

    H: np.ndarray
    beta: np.ndarray


def joint_damping(plant):
    """D (the diagonal, one entry per velocity) of the plant's joints."""
    D = np.zeros(plant.num_velocities())
    for index in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(index))
        if joint.num_velocities():
            D[joint.velocity_start(): joint.velocity_start() + joint.num_velocities()] = joint.default_damping()
    return D


def momentum_terms(plant, context, q, v, damping):
    """MomentumTerms of the arm's own model ``plant`` at (q, q̇); writes ``context``
    (the plant's, used as a scratch)."""
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    plant.SetPositions(context, q + _DIFFERENCE_STEP_S * v)
    H_plus = plant.CalcMassMatrix(context)
    plant.SetPositions(context, q - _DIFFERENCE_STEP_S * v)
    H_minus = plant.CalcMassMatrix(context)
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    H = plant.CalcMassMatrix(context)
    H_dot_v = (H_plus - H_minus) @ v / (2.0 * _DIFFERENCE_STEP_S)
    beta = H_dot_v - plant.CalcBiasTerm(context) + plant.CalcGravityGeneralizedForces(context) - damping * v
    return MomentumTerms(H=H, beta=beta)


@dc.dataclass(frozen=True)
class MomentumObserverGains:
    """K_I (1/s, one per joint or one for all) and the period h (s).

    Raises:
        ValueError: K_I is not positive or K_I h is not below 1 (the
            discrete observer then overshoots or diverges).
    """

    gain: tuple
    period: float

    def __post_init__(self):
        gain = tuple(float(k) for k in np.atleast_1d(self.gain))
        object.__setattr__(self, "gain", gain)
        object.__setattr__(self, "period", float(self.period))
        if not (self.period > 0.0 and all(0.0 < k and k * self.period < 1.0 for k in gain)):
            raise ValueError(f"the observer needs K_I > 0 and K_I h < 1, not K_I = {gain}, h = {self.period}")

    def vector(self, n):
        """K_I as n entries."""
        if len(self.gain) not in (1, n):
            raise ValueError(f"K_I has {len(self.gain)} entries; the arm has {n} joints")
        return np.broadcast_to(np.asarray(self.gain), (n,)).copy()


class ObserverStep(NamedTuple):
    residual: np.ndarray  # r_k
    next_state: np.ndarray


def initial_observer_state(n):
    """[I (n), β (n), r (n), p_0 (n), started]: nothing seen yet."""
    return np.zeros(4 * n + 1)


def last_residual(state):
    """r of the tick that produced ``state``."""
    n = (len(state) - 1) // 4
    return np.asarray(state[2 * n: 3 * n], dtype=float)


def observer_step(state, *, momentum, beta, applied_torque, known_torque, gain, period):
    """One tick of the discrete observer (module docstring).

    Args:
        state: the observer state (``initial_observer_state`` layout).
        momentum: p_k = H(q_k) q̇_k.
        beta: β_k of ``momentum_terms`` (used at the next tick).
        applied_torque: τ_k−1, applied over the step that just ended
            (ignored at the first tick).
        known_torque: τ_known,k−1 over that step (zeros for τ_ext itself;
            −J_iᵀ F_i of this tick's wrist reading for the disagreement).
        gain: K_I (n).  period: h.
    """
    state = np.asarray(state, dtype=float)
    n = len(momentum)
    integral, beta_last, residual, p_0 = (state[j * n: (j + 1) * n] for j in range(4))
    if state[4 * n] < 0.5:
        p_0, integral = np.asarray(momentum, dtype=float), np.zeros(n)
    else:
        integral = integral + period * (applied_torque + beta_last + residual + known_torque)
    residual = gain * (momentum - p_0 - integral)
    return ObserverStep(residual=residual, next_state=np.concatenate([integral, beta, residual, p_0, [1.0]]))


def wrench_disagreement(J, residual):
    """b̂ = J⁻ᵀ r: the wrench (task layout) whose −Jᵀ would explain the
    residual r; for the disagreement r, what the wrist sensor misreports."""
    return np.linalg.solve(np.asarray(J).T, residual)


@dc.dataclass(frozen=True)
class BiasCheck:
    """One arm's check of its wrist sensor by the observer's b̂ (module docstring).

    Attributes:
        threshold: |b̂ − tare| beyond this on an entry is a fault (m entries).
        tare_start_ticks, tare_end_ticks: the tare window [start, end) in ticks.
    """

    threshold: tuple
    tare_start_ticks: int
    tare_end_ticks: int

    def __post_init__(self):
        object.__setattr__(self, "threshold", tuple(float(v) for v in self.threshold))
        if not all(v > 0 for v in self.threshold) or not 0 <= self.tare_start_ticks < self.tare_end_ticks:
            raise ValueError(f"a bias check needs thresholds > 0 and a tare window 0 <= start < end, not "
                             f"{self.threshold}, [{self.tare_start_ticks}, {self.tare_end_ticks})")

    @classmethod
    def from_noise(cls, *, noise_std, gain, period, sigmas, tare_start, tare_end):
        """Thresholds of ``sigmas`` times the filtered noise of a sensor of
        ``noise_std`` per entry; tare window in seconds."""
        std = filtered_noise_std(noise_std, gain, period)
        return cls(threshold=tuple(sigmas * std), tare_start_ticks=round(tare_start / period),
                   tare_end_ticks=round(tare_end / period))

    @property
    def size(self):
        return len(self.threshold)

    def initial_state(self):
        """[tick, tare sum (m), tare (m), alarm, alarm ticks, first alarm tick (−1: none)]."""
        m = self.size
        return np.concatenate([[0.0], np.zeros(2 * m), [0.0, 0.0, -1.0]])

    def last_verdict(self, state):
        """(alarm at the last tick, alarm ticks so far, first alarm tick or −1)."""
        m = self.size
        return bool(state[1 + 2 * m] > 0.5), int(state[2 + 2 * m]), int(state[3 + 2 * m])

    def tare(self, state):
        """The tare (m): the mean b̂ of the window, once it is over."""
        m = self.size
        return np.asarray(state[1 + m: 1 + 2 * m], dtype=float)

    def evaluate(self, state, bias):
        """(alarm, next state) for this tick's b̂; no alarm before the tare is set."""
        m = self.size
        state = np.asarray(state, dtype=float)
        tick = round(float(state[0]))
        total, tare = state[1: 1 + m].copy(), state[1 + m: 1 + 2 * m].copy()
        bias = np.asarray(bias, dtype=float)
        if self.tare_start_ticks <= tick < self.tare_end_ticks:
            total = total + bias
            if tick == self.tare_end_ticks - 1:
                tare = total / (self.tare_end_ticks - self.tare_start_ticks)
        alarm = tick >= self.tare_end_ticks and not bool(np.all(np.abs(bias - tare) <= self.threshold))
        ticks, first = state[2 + 2 * m], state[3 + 2 * m]
        if alarm:
            ticks, first = ticks + 1.0, (float(tick) if first < 0 else first)
        return alarm, np.concatenate([[tick + 1.0], total, tare, [float(alarm), ticks, first]])


def wrist_torque(J, wrench):
    """−J_iᵀ F_i: the joint torque the arm feels from the wrench F_i it applies
    at the grasp point (K 8, K 29's map)."""
    return -np.asarray(J).T @ np.asarray(wrench, dtype=float)


def filtered_noise_std(std, gain, period):
    """The standard deviation of white noise of ``std`` a sample after the
    observer's discrete low-pass (pole 1 − K_I h): std √(K_I h / (2 − K_I h))."""
    a = np.asarray(gain, dtype=float) * period
    return np.asarray(std, dtype=float) * np.sqrt(a / (2.0 - a))


class MomentumObserver(LeafSystem):
    """The discrete observer of one arm at the control period.

    .. pydrake_system::

        name: MomentumObserver
        input_ports:
        - estimated_state
        - actuation_applied
        - wrench_measured (with ``kinematics``)
        output_ports:
        - residual
        - wrench_bias (with ``check``)
        - bias_alarm (with ``check``)

    ``estimated_state`` (q, q̇) of the arm and ``actuation_applied``, the
    joint torque its drives applied over the period that just ended (a
    discrete plant's ``net_actuation``; on hardware the drives' reported
    torque, or the controller's previous command); with ``kinematics`` also
    its wrist reading F_i (the task space's m entries), and ``residual`` is
    then the disagreement r of τ_ext against −J_iᵀ F_i, else the estimate of
    τ_ext. ``residual`` is r_k of the last update, from the state: no
    feedthrough, and a log sample pairs it with the state it came from.

    Args:
        plant: the arm's own model (a MultibodyPlant of the arm alone,
            finalized), from its model file.
        gains: MomentumObserverGains.
        kinematics: None, or the arm's task kinematics with ``jacobian(q)``
            (m × n, the task layout of its wrist wrench).
        wrench_size: m, with ``kinematics``.
        check: None, or a BiasCheck (with ``kinematics``): adds the outputs
            ``wrench_bias`` (b̂ of the last tick) and ``bias_alarm`` (1 if
            it flagged the last tick, the alarm ticks so far, the first
            alarm's tick or −1).
    """

    def __init__(self, *, plant, gains, kinematics=None, wrench_size=None, check=None):
        super().__init__()
        n = plant.num_velocities()
        if plant.num_positions() != n:
            raise ValueError(f"the observer needs q' = v; the model has {plant.num_positions()} positions, "
                             f"{n} velocities")
        self._plant = plant
        self._n = n
        self._gain = gains.vector(n)
        self._period = gains.period
        self._damping = joint_damping(plant)
        self._kinematics = kinematics
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._applied = self.DeclareVectorInputPort("actuation_applied", n)
        self._wrench = None
        if kinematics is not None:
            self._wrench = self.DeclareVectorInputPort("wrench_measured", int(wrench_size))
        self._state = self.DeclareDiscreteState(initial_observer_state(n))
        self._check = check
        if check is not None:
            if kinematics is None or check.size != int(wrench_size):
                raise ValueError("a bias check needs the kinematics and one threshold per wrench entry")
            # [b^ of the last tick, the check's state].
            self._check_state = self.DeclareDiscreteState(np.concatenate([np.zeros(check.size),
                                                                          check.initial_state()]))
        # The model's context (a scratch) and the terms of one state, per
        # system context (model contexts live in cache entries).
        self._model = self.DeclareCacheEntry(
            description="momentum terms",
            value_producer=ValueProducer(allocate=lambda: AbstractValue.Make([plant.CreateDefaultContext(), None]),
                                         calc=self._calc_terms),
            prerequisites_of_calc={self._state_port.ticket()},
        )
        self.DeclareVectorOutputPort(
            "residual", BasicVector(n),
            lambda context, output: output.SetFromVector(
                last_residual(context.get_discrete_state().get_value(self._state))),
            prerequisites_of_calc={self.xd_ticket()})
        if check is not None:
            m = check.size
            self.DeclareVectorOutputPort(
                "wrench_bias", BasicVector(m),
                lambda context, output: output.SetFromVector(
                    context.get_discrete_state().get_value(self._check_state)[:m]),
                prerequisites_of_calc={self.xd_ticket()})
            self.DeclareVectorOutputPort(
                "bias_alarm", BasicVector(3),
                lambda context, output: output.SetFromVector(np.asarray(check.last_verdict(
                    context.get_discrete_state().get_value(self._check_state)[m:]), dtype=float)),
                prerequisites_of_calc={self.xd_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    def gains(self):
        """K_I (n) and h."""
        return self._gain.copy(), self._period

    def _calc_terms(self, context, value):
        scratch = value.get_mutable_value()
        x = self._state_port.Eval(context)
        scratch[1] = momentum_terms(self._plant, scratch[0], x[: self._n], x[self._n:], self._damping)

    def _update(self, context, discrete_state):
        n = self._n
        x = self._state_port.Eval(context)
        terms = self._model.Eval(context)[1]
        known = np.zeros(n)
        if self._wrench is not None:
            J = self._kinematics.jacobian(x[:n])
            known = wrist_torque(J, self._wrench.Eval(context))
        step = observer_step(context.get_discrete_state().get_value(self._state), momentum=terms.H @ x[n:],
                             beta=terms.beta, applied_torque=self._applied.Eval(context), known_torque=known,
                             gain=self._gain, period=self._period)
        discrete_state.set_value(self._state, step.next_state)
        if self._check is not None:
            m = self._check.size
            bias = wrench_disagreement(J, step.residual)
            _, check_state = self._check.evaluate(context.get_discrete_state().get_value(self._check_state)[m:],
                                                  bias)
            discrete_state.set_value(self._check_state, np.concatenate([bias, check_state]))
