"""One arm's adaptive hybrid position/force controller (K 20-29).

r'_i^d = W_i^T r'_o^d                                           (K 21)
r'_ir  = r'_i^d + rho W_i^T e_o + Omega_i dF_i + Psi_i eta_i     (K 23)
dF_i   = F_i^d - F_i,   eta_i = int dF_i dt                      (K 23-24)
u_i    = Y_i sigma_i^ + F_i^d - K_i s_i,  s_i = r'_i - r'_ir     (K 26)
sigma_i^' = -Gamma_i Y_i^T s_i                                   (K 28)
tau_i  = J_i^T u_i                                               (K 29)

with Y_i = J^-T Y_q(q, q', q'_r, q''_r), q'_r = J^-1 r'_ir and
q''_r = J^-1 (r''_ir - J' q'_r) (docs/kawasaki.md). r''_ir differentiates K 23: the
grasp vector turns with the object (W_i^T' from the measured angular rate),
and dF_i' comes from a first-order filter of dF_i (time constant tau_f):
z' = (dF_i - z) / tau_f, dF_i' ~ (dF_i - z) / tau_f.

A redundant arm (n > m, ``self_motion`` given) takes the law of
systems/kawasaki/redundancy.py instead of K 25-29: q'_r = J^+ r'_ir + N nu,
tau = Y_q sigma_i^ + J^T (F_i^d - K_i s_i) - N_W^T K_n s_n,
sigma_i^' = -Gamma_i Y_q^T s_q (docs/redundant_arms.md); r'_ir, the force
terms, the faults and the updates are the same.

One code path for either task space (systems/common/task_space.py,
``task_space``: planar m = 3, spatial m = 6), the terms of
systems/kawasaki/terms.py: the task space applies W_i^T and its rate (the
planar one on Python floats), the arm's kinematics gives J, J' and the
inverse (the planar arm's in closed form), so the plane's fast paths are
implementations of the same functions, not twins of them.

The controller reads only its own arm's state and wrist wrench, the object
state, the desired object motion and its own F_i^d: no other arm's signal.

Faults (optional, off unless given; the rules and why in
systems/hardware/fault_handling.py):

- with a ``monitor`` of its own wrist sensor, while the sensor is faulty the
  arm pauses sigma_i^ and eta_i and takes no term of the reading into K 23
  ("hold_integral": Psi_i eta_i held, Omega_i dF_i dropped; "sensorless":
  both dropped);
- with ``torque_limit``, on a clipped tick K 28 adapts on
  s~_i = s_i + K_i^-1 J^-T (tau_i - sat(tau_i)), the error of the torque
  delivered (back-calculation), so a clip is not learnt as a parameter
  error; K 24 integrates the measured dF_i as it is, since the wrist sensor
  already measures what the clipped torque delivered (taking the undelivered
  wrench off it again counts the clip twice: systems/hardware/fault_handling.py).
"""

import dataclasses as dc
import math
from typing import NamedTuple

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.hardware.fault_handling import (
    FALLBACKS,
    HOLD_INTEGRAL,
    NO_FALLBACK,
    ReturnRamp,
    blended_force_terms,
)
from coopmanip.systems.kawasaki.law_kernel import GIVEN_FORCE_TERMS
from coopmanip.systems.kawasaki.terms import (
    arm_jacobians,
    arm_law,
    arm_reference_terms,
    force_mode,
    force_terms,
)


class ArmControlTerms(NamedTuple):
    """What the outputs and the update of one tick share (the cache entry)."""

    s: np.ndarray  # s_i (K 26)
    dF: np.ndarray  # F_i^d - F_i (what K 24 integrates)
    dF_rate: np.ndarray  # filtered dF_i'
    tau: np.ndarray  # tau_i (K 29)
    adaptation_rate: np.ndarray  # -Gamma_i Y_i^T s_i (K 28)
    # Fault handling (all None/True without a monitor or torque limits).
    monitor: object = None  # systems.sensor_monitor.MonitorResult
    force_terms: bool = True  # Omega dF + Psi eta in K 23 this tick
    saturated: bool = False  # a joint of tau beyond its limit
    reading_finite: bool = True  # every entry of F_i a number (else no state takes it)
    s_q: np.ndarray = None  # q' - q'_r of a redundant arm's law (None: the square law)
    return_progress: float = 1.0  # the progress s of the return ramp after a fallback (ReturnRamp)
    beta: float = 1.0  # its blend of the dropped force terms (eta_i takes beta dF_i)


@dc.dataclass(frozen=True)
class AdaptiveArmGains:
    """Gains of one arm (K 23, 26, 28); diagonals as vectors in the task
    space's order: planar (x, z, theta), 3; spatial (v, omega), 6.

    Raises:
        ValueError: a diagonal is not 3 or 6 finite numbers, the three
            differ in size, K_i, rho or the filter time constant is not
            positive, Omega_i or Psi_i has a negative entry, or Gamma is not
            finite.
    """

    K: np.ndarray  # K_i
    rho: float
    Omega: np.ndarray  # Omega_i
    Psi: np.ndarray  # Psi_i
    Gamma: float  # every diagonal element of Gamma_i
    filter_time_constant: float

    def __post_init__(self):
        size = np.shape(self.K)
        for name, positive in (("K", True), ("Omega", False), ("Psi", False)):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape not in ((3,), (6,)) or not np.all(np.isfinite(value)):
                raise ValueError(f"AdaptiveArmGains.{name} must be 3 finite numbers (planar) or 6 (spatial), "
                                 f"not {getattr(self, name)!r}")
            if value.shape != size:
                raise ValueError(f"AdaptiveArmGains.{name} has {value.size} entries, K has {size}")
            if np.any(value <= 0.0) if positive else np.any(value < 0.0):
                raise ValueError(
                    f"AdaptiveArmGains.{name} must be {'positive' if positive else '>= 0'}: {value}")
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        for name in ("rho", "filter_time_constant"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"AdaptiveArmGains.{name} must be finite and positive, not {value}")
            object.__setattr__(self, name, value)
        # Gamma's sign is left free: scenario validation requires it positive,
        # and the negative case of the Theorem 1 test runs the law with it
        # flipped (tests/test_kawasaki_closed_loop.py).
        if not math.isfinite(float(self.Gamma)):
            raise ValueError(f"AdaptiveArmGains.Gamma must be finite, not {self.Gamma}")
        object.__setattr__(self, "Gamma", float(self.Gamma))

    @property
    def size(self):
        """m, the task dimension of the diagonals (3 or 6)."""
        return len(self.K)


class AdaptiveArmController(LeafSystem):
    """K 20-29 for one arm, discrete at the control period.

    .. pydrake_system::

        name: AdaptiveArmController
        input_ports:
        - estimated_state
        - wrench_measured
        - object.estimated_state
        - desired_state
        - desired_acceleration
        - wrench_desired
        output_ports:
        - actuation
        - residual
        - parameter_estimate
        - force_integral

    Sizes with m = task_space.m and n joints (n = m, or n > m with
    ``self_motion``): ``estimated_state``
    (q, q') 2n; ``wrench_measured``, ``wrench_desired`` (F_i, F_i^d: planar
    (f_x, f_z, n), spatial (f, n), applied by the arm to the object, world
    frame) m; ``object.estimated_state``, ``desired_state`` object states in the
    layout of systems/kawasaki/terms.py (planar 6, spatial 12);
    ``desired_acceleration`` m; ``actuation`` n; ``residual`` (s_i) m;
    ``force_integral`` (eta_i) m. With ``self_motion``, the output
    ``joint_residual`` (s_q = q' - q'_r, n): V's arm part is 1/2 s_q^T H s_q.

    State: sigma_i^ (``parameter_estimate``), eta_i (``force_integral``) and
    the force filter z_i; explicit Euler at the control period.

    Args:
        kinematics: the arm's grasp-frame kinematics with ``jacobian(q)`` and
            ``jacobian_dot(q, v)`` (m x n, twists linear first in the world)
            and ``num_joints`` or ``num_velocities``: planar a PlanarArm
            (whose ``jacobian_and_derivative`` the fast path uses), spatial
            e.g. systems.pinocchio_kinematics.PinocchioArmKinematics.
        regressor: the arm's joint-space regressor with
            ``joint_regressor(q, v, v_r, a_r)`` and ``num_parameters``
            (ArmRegressor, PinocchioArmRegressor).
        grasp_point: p_oci^O of this arm (planar 2 entries, spatial 3).
        gains: AdaptiveArmGains.
        period: the control period h (s).
        initial_estimate: sigma_i^(0), one entry per regressor parameter.
        adapt: update sigma_i^ (False: K §4/§5, sigma known).
        use_force: keep the force terms of K 23 (False: force-sensorless).
        robust: a systems.robust_adaptation.RobustAdaptation modifying K 28,
            or None for the paper's law.
        monitor: a systems.sensor_monitor.WristSensorMonitor of this arm's
            wrist sensor, or None. Adds the state group ``monitor`` and the
            outputs ``sensor_healthy`` (1 healthy, 0 faulty: the fallback),
            ``sensor_checks`` (the bits of the checks failed at the last
            tick) and ``sensor_check_counts`` (ticks each has failed).
        fallback: with a monitor, what the arm does while its sensor is
            faulty: "hold_integral", "sensorless" or "none" (FALLBACKS).
        return_ticks: with a monitor, the ticks over which the terms the fallback
            dropped come back (fault_handling.py ``ReturnRamp``; 0: at once).
        torque_limit: the arm's joint torque limits (N m; 0 or inf: none),
            or None: K 28 adapts on the error of the delivered torque
            (back-calculation; K 24 integrates the measured dF_i). Adds the
            output ``saturated`` (1 on a tick that clips).
        task_space: systems.task_space.PLANAR (default) or SPATIAL.
        self_motion: systems.kawasaki.redundancy.SelfMotionGains (K_n, the
            posture objective, H for N-bar) for the redundant law, or None
            for the square law of K 25-29 (n = m). Needed for n > m; for
            n = m the redundant law is the square one to rounding.

    Raises:
        ValueError: the arm has fewer joints than m, or more without
            ``self_motion`` (or ``self_motion`` for another n), the gains,
            the grasp point or a monitor do not have the task space's size,
            or sigma_i^(0) does not have one entry per parameter.
    """

    def __init__(self, *, kinematics, regressor, grasp_point, gains, period, initial_estimate,
                 adapt=True, use_force=True, robust=None, monitor=None, fallback="hold_integral",
                 torque_limit=None, task_space=PLANAR, self_motion=None, return_ticks=0):
        super().__init__()
        m = task_space.m
        n = getattr(kinematics, "num_joints", None) or kinematics.num_velocities
        if n < m or (n > m and self_motion is None):
            raise ValueError(f"the {task_space.name} task space needs a {m}-joint arm (square J, K A1), "
                             f"or more joints with their self_motion gains, not {n} joints")
        if self_motion is not None and self_motion.num_joints != n:
            raise ValueError(f"the self-motion gains are for {self_motion.num_joints} joints; the arm has {n}")
        self._self_motion = self_motion
        if regressor.num_velocities != n:
            raise ValueError(f"the regressor models {regressor.num_velocities} joints; the arm has {n}")
        if np.shape(initial_estimate) != (regressor.num_parameters,):
            raise ValueError(f"initial_estimate has shape {np.shape(initial_estimate)}; the regressor has "
                             f"{regressor.num_parameters} parameters")
        if gains.size != m:
            raise ValueError(f"the gains have {gains.size} entries per diagonal; the {task_space.name} task "
                             f"space has {m}")
        if np.shape(grasp_point) != (task_space.grasp_point_size,):
            raise ValueError(f"the {task_space.name} grasp point has {task_space.grasp_point_size} entries, "
                             f"not {grasp_point!r}")
        self._task_space = task_space
        self._m = m
        self._robust = robust
        self._kin = kinematics
        self._regressor = regressor
        self._p_object = tuple(float(c) for c in grasp_point)
        self._gains = gains
        self._period = float(period)
        self._adapt = bool(adapt)
        self._use_force = bool(use_force)
        self._n = n
        self._state = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._wrench = self.DeclareVectorInputPort("wrench_measured", m)
        self._object_state = self.DeclareVectorInputPort("object.estimated_state", task_space.object_state_size)
        self._desired_state = self.DeclareVectorInputPort("desired_state", task_space.object_state_size)
        self._desired_acceleration = self.DeclareVectorInputPort("desired_acceleration", m)
        self._wrench_desired = self.DeclareVectorInputPort("wrench_desired", m)
        self._sigma = self.DeclareDiscreteState(np.asarray(initial_estimate, dtype=float))
        self._eta = self.DeclareDiscreteState(m)
        self._filter = self.DeclareDiscreteState(m)
        self._monitor = monitor
        if fallback not in FALLBACKS:
            raise ValueError(f"fallback {fallback!r} is not one of {FALLBACKS}")
        self._fallback = fallback
        if monitor is not None:
            if monitor.size != m:
                raise ValueError(f"the monitor checks {monitor.size} wrench entries; the wrench has {m}")
            self._monitor_state = self.DeclareDiscreteState(monitor.initial_state())
        self._ramp = None
        if monitor is not None and return_ticks > 0 and fallback != NO_FALLBACK:
            self._ramp = ReturnRamp(return_ticks, period)
            self._return_progress = self.DeclareDiscreteState([1.0])
        self._limit = None
        if torque_limit is not None:
            limit = np.asarray(torque_limit, dtype=float)
            if limit.shape != (n,) or np.any(limit < 0):
                raise ValueError(f"torque_limit must be {n} numbers >= 0, not {torque_limit!r}")
            limit = np.where(limit > 0, limit, np.inf)
            self._limit = limit if np.any(np.isfinite(limit)) else None
        # What depends on one input alone is computed once per new value of it:
        # the arm's Jacobians once per plant sample, not again for the
        # update that follows the plant's step (benchmarks/README.md).
        self._kinematics = self._cache("arm kinematics", self._calc_kinematics, self._state)
        self._object_motion = self._cache("object motion", self._calc_motion(self._object_state), self._object_state)
        self._desired_motion = self._cache("desired motion", self._calc_motion(self._desired_state),
                                           self._desired_state)
        self._terms = self.DeclareCacheEntry(
            "arm control terms",
            ValueProducer(allocate=Value[object]().Clone, calc=self._calc_terms),
            {self.all_input_ports_ticket(), self.xd_ticket(), self._kinematics.ticket(),
             self._object_motion.ticket(), self._desired_motion.ticket()},
        )
        self.DeclareVectorOutputPort("actuation", BasicVector(n), self._output("tau"),
                                     prerequisites_of_calc={self._terms.ticket()})
        self.DeclareVectorOutputPort("residual", BasicVector(m), self._output("s"),
                                     prerequisites_of_calc={self._terms.ticket()})
        self.DeclareStateOutputPort("parameter_estimate", self._sigma)
        self.DeclareStateOutputPort("force_integral", self._eta)
        if self_motion is not None:
            self.DeclareVectorOutputPort("joint_residual", BasicVector(n), self._output("s_q"),
                                         prerequisites_of_calc={self._terms.ticket()})
        if monitor is not None:
            # The verdicts of the last tick (what the arm acted on,
            # systems/hardware/sensor_monitor.py), kept beside the monitor's
            # state as groups of their own so that these outputs are state
            # output ports: no Python call a tick for a signal that is logged
            # every tick (benchmarks/README.md).
            healthy, checks = monitor.last_verdict(monitor.initial_state())
            self._verdict_groups = (self.DeclareDiscreteState([float(healthy)]),
                                    self.DeclareDiscreteState([float(checks)]),
                                    self.DeclareDiscreteState(monitor.counts(monitor.initial_state())))
            for name, group in zip(("sensor_healthy", "sensor_checks", "sensor_check_counts"), self._verdict_groups):
                self.DeclareStateOutputPort(name, group)
        if self._limit is not None:
            self.DeclareVectorOutputPort(
                "saturated", BasicVector(1),
                lambda context, output: output.SetAtIndex(0, float(self._terms.Eval(context).saturated)),
                prerequisites_of_calc={self._terms.ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    def regressor(self):
        """The arm model (Y_q and its true parameters) this controller uses."""
        return self._regressor

    def task_space(self):
        """The task space (PLANAR or SPATIAL) of the ports."""
        return self._task_space

    def gains(self):
        """The AdaptiveArmGains (K_i, rho, Omega_i, Psi_i, Gamma_i, tau_f) this
        controller runs with: what a report (V of K 35) must use."""
        return self._gains

    def self_motion(self):
        """The SelfMotionGains of the redundant law, or None (the square law)."""
        return self._self_motion

    def _cache(self, name, calc, port):
        return self.DeclareCacheEntry(name, ValueProducer(allocate=Value[object]().Clone, calc=calc),
                                      {port.ticket()})

    def _calc_kinematics(self, context, value):
        # A copy: the cache outlives this evaluation of the port.
        x = np.array(self._state.Eval(context))
        q, v = x[: self._n], x[self._n :]
        # The redundant law needs no inverse (a non-square J has none).
        jacobians = (arm_jacobians(self._kin, q, v) if self._self_motion is None
                     else self._kin.jacobian_and_derivative(q, v))
        value.set_value((q, v, jacobians))

    def _calc_motion(self, port):
        def calc(context, value):
            value.set_value(self._task_space.split_object_state(np.array(port.Eval(context))))
        return calc

    def _calc_terms(self, context, value):
        g = self._gains
        q, v, jacobians = self._kinematics.Eval(context)
        F_d = self._wrench_desired.Eval(context)
        F = self._wrench.Eval(context)
        reading_finite = all(map(math.isfinite, F.tolist()))
        dF = F_d - F
        state = context.get_discrete_state()
        z = state.get_value(self._filter)
        dF_rate = (dF - z) / g.filter_time_constant
        monitor = None
        with_force_terms = self._use_force
        if self._monitor is not None:
            monitor = self._monitor.evaluate(state.get_value(self._monitor_state), F)
            with_force_terms = with_force_terms and (monitor.healthy or self._fallback == NO_FALLBACK)
        # A reading that is not a number is no reading: its tick takes the
        # hold_integral terms (unless the fallback is "sensorless"), and the
        # update keeps it out of the filter, eta_i and sigma_i^
        # (systems/hardware/fault_handling.py).
        with_force_terms = with_force_terms and reading_finite
        hold = self._fallback == HOLD_INTEGRAL or (
            not reading_finite and (self._monitor is None or self._fallback == NO_FALLBACK))
        progress, beta, beta_rate = (1.0, 1.0, 0.0) if self._ramp is None else self._ramp.step(
            state.get_value(self._return_progress)[0], with_force_terms)
        eta = state.get_value(self._eta)
        mode = force_mode(with_force_terms=with_force_terms, blending=beta < 1.0, use_force=self._use_force,
                          hold=hold)
        given = (blended_force_terms(self._fallback, Omega=g.Omega, Psi=g.Psi, dF=dF, dF_rate=dF_rate, eta=eta,
                                     beta=beta, beta_rate=beta_rate) if mode == GIVEN_FORCE_TERMS else (None, None))
        force = {"force_mode": mode, "Omega": g.Omega, "Psi": g.Psi, "dF": dF, "dF_rate": dF_rate, "eta": eta,
                 "given_term": given[0], "given_rate": given[1]}
        measured, desired = self._object_motion.Eval(context), self._desired_motion.Eval(context)
        a_d = self._desired_acceleration.Eval(context)
        sigma = state.get_value(self._sigma)
        if self._self_motion is None:
            law = arm_law(self._task_space, self._kin, self._regressor, q, v, jacobians, measured, desired, a_d,
                          self._p_object, rho=g.rho, **force, F_d=F_d, sigma=sigma, K=g.K, Gamma=g.Gamma,
                          torque_limit=self._limit)
        else:
            force_term, force_term_rate = force_terms(**force)
            ref = arm_reference_terms(self._task_space, measured, desired, a_d, self._p_object, rho=g.rho,
                                      force_term=force_term, force_term_rate=force_term_rate)
            law = self._self_motion.law(self._kin, self._regressor, q, v, ref, F_d, sigma, K=g.K, Gamma=g.Gamma,
                                        torque_limit=self._limit, jacobians=jacobians)
        saturated = law.undelivered is not None
        # K 24 integrates the measured force error as it is: the wrist sensor
        # already measures what the clipped torque delivered (systems/
        # fault_handling.py: taking the undelivered wrench off it again
        # counted the clip twice).
        value.set_value(ArmControlTerms(s=law.s, dF=dF, dF_rate=dF_rate, tau=law.tau,
                                        adaptation_rate=law.adaptation_rate, monitor=monitor,
                                        force_terms=with_force_terms, saturated=saturated,
                                        reading_finite=reading_finite, s_q=getattr(law, "s_q", None),
                                        return_progress=progress, beta=beta))

    def _output(self, field):
        def calc(context, output):
            output.SetFromVector(getattr(self._terms.Eval(context), field))
        return calc

    def _update(self, context, discrete_state):
        terms = self._terms.Eval(context)
        h = self._period
        # Whole groups through DiscreteValues.get_value / set_value: the
        # fewest calls into Drake (benchmarks/README.md).
        state = context.get_discrete_state()
        # A faulty sensor (with the fallback) pauses K 28 and K 24
        # (systems/hardware/fault_handling.py says why).
        paused = ((terms.monitor is not None and self._fallback != NO_FALLBACK and not terms.monitor.healthy)
                  or not terms.reading_finite)
        if terms.monitor is not None:
            next_state = terms.monitor.next_state
            discrete_state.set_value(self._monitor_state, next_state)
            healthy_group, checks_group, counts_group = self._verdict_groups
            discrete_state.set_value(healthy_group, [float(terms.monitor.healthy)])
            discrete_state.set_value(checks_group, [float(terms.monitor.failed)])
            discrete_state.set_value(counts_group, self._monitor.counts(next_state))
        if self._ramp is not None:
            discrete_state.set_value(self._return_progress, [terms.return_progress])
        if self._adapt and not paused:
            sigma = state.get_value(self._sigma)
            if self._robust is None:
                sigma_next = sigma + h * terms.adaptation_rate
            else:
                sigma_next = self._robust.step(sigma, h * terms.adaptation_rate, h, Gamma=self._gains.Gamma)
            discrete_state.set_value(self._sigma, sigma_next)
        if self._use_force and not paused:
            rate = terms.dF if self._ramp is None else terms.beta * terms.dF
            discrete_state.set_value(self._eta, state.get_value(self._eta) + h * rate)
        if terms.reading_finite:
            discrete_state.set_value(self._filter, state.get_value(self._filter) + h * terms.dF_rate)
