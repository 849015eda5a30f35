"""One arm's adaptive hybrid position/force controller (K 20-29).

r'_i^d = W_i^T r'_o^d                                           (K 21)
r'_ir  = r'_i^d + rho W_i^T e_o + Omega_i dF_i + Psi_i eta_i     (K 23)
dF_i   = F_i^d - F_i,   eta_i = int dF_i dt                      (K 23-24)
u_i    = Y_i sigma_i^ + F_i^d - K_i s_i,  s_i = r'_i - r'_ir     (K 26)
sigma_i^' = -Gamma_i Y_i^T s_i                                   (K 28)
tau_i  = J_i^T u_i                                               (K 29)

with Y_i = J^-T Y_q(q, q', q'_r, q''_r), q'_r = J^-1 r'_ir and
q''_r = J^-1 (r''_ir - J' q'_r) (docs/kawasaki.md). r''_ir differentiates K 23: the
grasp vector turns with the object (W_i^T' from theta_o'), and dF_i' comes
from a first-order filter of dF_i (time constant tau_f):
z' = (dF_i - z) / tau_f, dF_i' ~ (dF_i - z) / tau_f.

The controller reads only its own arm's state and wrist wrench, the object
state, the desired object motion and its own F_i^d: no other arm's signal.

Faults (optional, off unless given; the rules and why in
systems/fault_handling.py):

- with a ``monitor`` of its own wrist sensor, while the sensor is faulty the
  arm pauses sigma_i^ and eta_i and takes no term of the reading into K 23
  ("hold_integral": Psi_i eta_i held, Omega_i dF_i dropped; "sensorless":
  both dropped);
- with ``torque_limit``, on a clipped tick K 28 adapts on
  s~_i = s_i + K_i^-1 J^-T (tau_i - sat(tau_i)) and K 24 integrates
  dF_i - J^-T (tau_i - sat(tau_i)): the errors of the torque delivered
  (back-calculation), so a clip is not learnt as a parameter error.
"""

import dataclasses as dc
import math
from typing import NamedTuple

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from coopmanip.systems.fault_handling import FALLBACKS, HOLD_INTEGRAL, NO_FALLBACK


class ArmReference(NamedTuple):
    """The task-space reference motion of one arm (K 23)."""

    rd_r: np.ndarray  # r'_ir (K 23)
    rdd_r: np.ndarray  # r''_ir


def _floats(a):
    return a.tolist() if isinstance(a, np.ndarray) else [float(x) for x in a]


def arm_reference(r_o, rd_o, r_d, rd_d, rdd_d, p_oc_object, *, rho, force_term=None, force_term_rate=None):
    """r'_ir and r''_ir of K 23 and its derivative.

    W_i^T (K 20) maps the object twist to the grasp point's:
    W_i^T (v_x, v_z, w) = (v_x, v_z, w) + w (-p_z, p_x, 0) with p = p_oci, and
    p turns with the object (p' = theta_o' (-p_z, p_x)), so
    d/dt(W_i^T) (v_x, v_z, w) = w theta_o' (-p_x, -p_z, 0).

    Args:
        r_o, rd_o: measured object pose and velocity.
        r_d, rd_d, rdd_d: desired object pose, velocity, acceleration.
        p_oc_object: p_oci^O, the grasp point in the object frame.
        rho: the scalar of K 13.
        force_term: Omega dF + Psi eta (None for the force-sensorless variant).
        force_term_rate: its time derivative, Omega dF' + Psi dF.
    """
    # Component by component on Python floats: it runs on the control tick,
    # where numpy's per-call cost on 3-vectors dominates (benchmarks/README.md;
    # its numpy twin is in tests/test_fast_paths.py).
    r_o, rd_o, r_d, rd_d, rdd_d = _floats(r_o), _floats(rd_o), _floats(r_d), _floats(rd_d), _floats(rdd_d)
    c, s = math.cos(r_o[2]), math.sin(r_o[2])
    p_x = c * p_oc_object[0] - s * p_oc_object[1]  # p_oci = R(theta_o) p_oci^O
    p_z = s * p_oc_object[0] + c * p_oc_object[1]
    # The object's reference velocity r'_o^d + rho e_o (K 13) and its rate
    # along the measured motion.
    v = [rd_d[k] + rho * (r_d[k] - r_o[k]) for k in range(3)]
    a = [rdd_d[k] + rho * (rd_d[k] - rd_o[k]) for k in range(3)]
    w = rd_o[2]
    rd_r = np.array([v[0] - v[2] * p_z, v[1] + v[2] * p_x, v[2]])
    rdd_r = np.array([a[0] - a[2] * p_z - v[2] * w * p_x, a[1] + a[2] * p_x - v[2] * w * p_z, a[2]])
    if force_term is not None:
        rd_r = rd_r + force_term
        rdd_r = rdd_r + force_term_rate
    return ArmReference(rd_r=rd_r, rdd_r=rdd_r)


# Below this reciprocal condition number (Frobenius) the inverse keeps
# fewer than about four correct digits (relative error ~ cond * eps); for a
# Jacobian it means the arm is at a singularity, which K A1 excludes.
MIN_RECIPROCAL_CONDITION = 1e-12


def inverse_3x3(A):
    """A^-1 of a 3 x 3 matrix (the Jacobian of a planar arm), in closed form
    from its cofactors, A^-1 = adj(A) / det(A).

    Raises:
        ValueError: A is not 3 x 3.
        numpy.linalg.LinAlgError: A is singular to working precision: its
            reciprocal condition number 1 / (|A|_F |A^-1|_F) =
            |det A| / (|A|_F |adj A|_F) is below MIN_RECIPROCAL_CONDITION,
            or an entry is not finite.
    """
    if np.shape(A) != (3, 3):
        raise ValueError(f"inverse_3x3 needs a 3 x 3 matrix, not shape {np.shape(A)}")
    (a, b, c), (d, e, f), (g, h, i) = A.tolist() if isinstance(A, np.ndarray) else A
    A00, A01, A02 = e * i - f * h, c * h - b * i, b * f - c * e
    A10, A11, A12 = f * g - d * i, a * i - c * g, c * d - a * f
    A20, A21, A22 = d * h - e * g, b * g - a * h, a * e - b * d
    det = a * A00 + b * A10 + c * A20
    norm2 = a * a + b * b + c * c + d * d + e * e + f * f + g * g + h * h + i * i
    adj_norm2 = (A00 * A00 + A01 * A01 + A02 * A02 + A10 * A10 + A11 * A11 + A12 * A12
                 + A20 * A20 + A21 * A21 + A22 * A22)
    if not math.isfinite(det):
        raise np.linalg.LinAlgError(f"3 x 3 matrix with entries that are not finite: {np.asarray(A)}")
    # Squared, to stay in float multiplications.
    if det == 0.0 or det * det < MIN_RECIPROCAL_CONDITION**2 * norm2 * adj_norm2:
        rcond = abs(det) / math.sqrt(norm2 * adj_norm2) if det != 0.0 else 0.0
        raise np.linalg.LinAlgError(
            f"3 x 3 matrix singular to working precision: reciprocal condition number "
            f"{rcond:.3g} < {MIN_RECIPROCAL_CONDITION:g} (det {det:.3g}, |A|_F {math.sqrt(norm2):.3g})"
        )
    return np.array([[A00, A01, A02], [A10, A11, A12], [A20, A21, A22]]) / det


class ArmControlTerms(NamedTuple):
    """What the outputs and the update of one tick share (the cache entry)."""

    s: np.ndarray  # s_i (K 26)
    dF: np.ndarray  # F_i^d - F_i, less the undelivered wrench when clipped (what K 24 integrates)
    dF_rate: np.ndarray  # filtered dF_i'
    tau: np.ndarray  # tau_i (K 29)
    adaptation_rate: np.ndarray  # -Gamma_i Y_i^T s_i (K 28)
    # Fault handling (all None/True without a monitor or torque limits).
    monitor: object = None  # systems.sensor_monitor.MonitorResult
    force_terms: bool = True  # Omega dF + Psi eta in K 23 this tick
    saturated: bool = False  # a joint of tau beyond its limit


class AdaptiveLaw(NamedTuple):
    """K 26-29 of one arm at one instant."""

    s: np.ndarray  # s_i = r'_i - r'_ir (K 26)
    tau: np.ndarray  # tau_i = J^T u_i (K 26, K 29)
    adaptation_rate: np.ndarray  # -Gamma_i Y_i^T s_i (K 28), of s~_i when clipped
    # J^-T (tau - sat(tau)): the task-space wrench the actuators do not
    # deliver (None without limits or when nothing is clipped).
    undelivered: object = None


def adaptive_law(kinematics, regressor, q, v, reference, F_d, sigma, *, K, Gamma, torque_limit=None):
    """K 25-29 in joint space, for one arm at one instant.

    With q'_r = J^-1 r'_ir, q''_r = J^-1 (r''_ir - J' q'_r) and
    Y_i = J^-T Y_q(q, q', q'_r, q''_r) (docs/kawasaki.md):
    tau_i = J^T (Y_i sigma_i^ + F_i^d - K_i s_i) = Y_q sigma_i^ + J^T (F_i^d - K_i s_i)
    and Y_i^T s_i = Y_q^T J^-1 s_i.

    Args:
        kinematics: the arm's PlanarArm; regressor: its ArmRegressor.
        q, v: joint positions and velocities.
        reference: ArmReference (r'_ir, r''_ir).
        F_d: F_i^d.  sigma: sigma_i^.
        K: diagonal of K_i.  Gamma: the scalar of Gamma_i.
        torque_limit: the joints' limits (inf: none), or None. When tau
            is clipped, the adaptation rate is that of the error the
            delivered torque answers, s~ = s + K^-1 J^-T (tau - sat(tau))
            (systems/fault_handling.py).
    """
    J, J_dot = kinematics.jacobian_and_derivative(q, v)
    # One inverse serves the three solves; J is square and invertible (K A1).
    J_inv = inverse_3x3(J)
    s = J @ v - reference.rd_r
    qd_r = J_inv @ reference.rd_r
    qdd_r = J_inv @ (reference.rdd_r - J_dot @ qd_r)
    Y_q = regressor.joint_regressor(q, v, qd_r, qdd_r)
    tau = Y_q @ sigma + J.T @ (F_d - K * s)
    if torque_limit is not None:
        excess = tau - np.clip(tau, -torque_limit, torque_limit)
        if excess.any():
            undelivered = J_inv.T @ excess
            s_delivered = s + undelivered / K
            return AdaptiveLaw(s=s, tau=tau, adaptation_rate=-Gamma * (Y_q.T @ (J_inv @ s_delivered)),
                               undelivered=undelivered)
    return AdaptiveLaw(s=s, tau=tau, adaptation_rate=-Gamma * (Y_q.T @ (J_inv @ s)))


@dc.dataclass(frozen=True)
class AdaptiveArmGains:
    """Gains of one arm (K 23, 26, 28); diagonals as vectors (x, z, theta).

    Raises:
        ValueError: a diagonal is not 3 finite numbers, K_i, rho or the
            filter time constant is not positive, Omega_i or Psi_i has a
            negative entry, or Gamma is not finite.
    """

    K: np.ndarray  # K_i
    rho: float
    Omega: np.ndarray  # Omega_i
    Psi: np.ndarray  # Psi_i
    Gamma: float  # every diagonal element of Gamma_i
    filter_time_constant: float

    def __post_init__(self):
        for name, positive in (("K", True), ("Omega", False), ("Psi", False)):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise ValueError(
                    f"AdaptiveArmGains.{name} must be 3 finite numbers, not {getattr(self, name)!r}")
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


class AdaptiveArmController(LeafSystem):
    """K 20-29 for one arm, discrete at the control period.

    .. pydrake_system::

        name: AdaptiveArmController
        input_ports:
        - estimated_state
        - wrench_measured
        - object_state
        - desired_state
        - desired_acceleration
        - wrench_desired
        output_ports:
        - actuation
        - residual
        - parameter_estimate
        - force_integral

    State: sigma_i^ (``parameter_estimate``), eta_i (``force_integral``) and
    the force filter z_i; explicit Euler at the control period.

    Args:
        kinematics: the arm's PlanarArm (J, J').
        regressor: the arm's ArmRegressor (Y_q).
        grasp_point: p_oci^O of this arm.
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
        torque_limit: the arm's joint torque limits (N m; 0 or inf: none),
            or None: K 24 and K 28 integrate the errors of the delivered
            torque (back-calculation). Adds the output ``saturated`` (1 on
            a tick that clips).

    Raises:
        ValueError: the arm is not non-redundant in the plane (3 joints, K
            A1), or sigma_i^(0) does not have one entry per parameter.
    """

    def __init__(self, *, kinematics, regressor, grasp_point, gains, period, initial_estimate,
                 adapt=True, use_force=True, robust=None, monitor=None, fallback="hold_integral",
                 torque_limit=None):
        super().__init__()
        if kinematics.num_joints != 3:
            raise ValueError(f"the planar task space needs a 3-joint arm (square J, K A1), "
                             f"not {kinematics.num_joints} joints")
        if np.shape(initial_estimate) != (regressor.num_parameters,):
            raise ValueError(f"initial_estimate has shape {np.shape(initial_estimate)}; the regressor has "
                             f"{regressor.num_parameters} parameters")
        self._robust = robust
        self._kin = kinematics
        self._regressor = regressor
        self._p_object = tuple(float(c) for c in grasp_point)
        self._gains = gains
        self._period = float(period)
        self._adapt = bool(adapt)
        self._use_force = bool(use_force)
        n = kinematics.num_joints
        self._n = n
        self._state = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._wrench = self.DeclareVectorInputPort("wrench_measured", 3)
        self._object_state = self.DeclareVectorInputPort("object_state", 6)
        self._desired_state = self.DeclareVectorInputPort("desired_state", 6)
        self._desired_acceleration = self.DeclareVectorInputPort("desired_acceleration", 3)
        self._wrench_desired = self.DeclareVectorInputPort("wrench_desired", 3)
        self._sigma = self.DeclareDiscreteState(np.asarray(initial_estimate, dtype=float))
        self._eta = self.DeclareDiscreteState(3)
        self._filter = self.DeclareDiscreteState(3)
        self._monitor = monitor
        if fallback not in FALLBACKS:
            raise ValueError(f"fallback {fallback!r} is not one of {FALLBACKS}")
        self._fallback = fallback
        if monitor is not None:
            if monitor.size != 3:
                raise ValueError(f"the monitor checks {monitor.size} wrench entries; the wrench has 3")
            self._monitor_state = self.DeclareDiscreteState(monitor.initial_state())
        self._limit = None
        if torque_limit is not None:
            limit = np.asarray(torque_limit, dtype=float)
            if limit.shape != (n,) or np.any(limit < 0):
                raise ValueError(f"torque_limit must be {n} numbers >= 0, not {torque_limit!r}")
            limit = np.where(limit > 0, limit, np.inf)
            self._limit = limit if np.any(np.isfinite(limit)) else None
        self._terms = self.DeclareCacheEntry(
            "arm control terms",
            ValueProducer(allocate=Value[object]().Clone, calc=self._calc_terms),
            {self.all_input_ports_ticket(), self.xd_ticket()},
        )
        self.DeclareVectorOutputPort("actuation", BasicVector(n), self._output("tau"),
                                     prerequisites_of_calc={self._terms.ticket()})
        self.DeclareVectorOutputPort("residual", BasicVector(3), self._output("s"),
                                     prerequisites_of_calc={self._terms.ticket()})
        self.DeclareStateOutputPort("parameter_estimate", self._sigma)
        self.DeclareStateOutputPort("force_integral", self._eta)
        if monitor is not None:
            # The verdicts of the last tick, from the state: what the arm
            # acted on (systems/sensor_monitor.py).
            def verdict(entry):
                def calc(context, output):
                    output.SetAtIndex(0, float(self._monitor.last_verdict(
                        context.get_discrete_state().get_value(self._monitor_state))[entry]))
                return calc

            self.DeclareVectorOutputPort("sensor_healthy", BasicVector(1), verdict(0),
                                         prerequisites_of_calc={self.xd_ticket()})
            self.DeclareVectorOutputPort("sensor_checks", BasicVector(1), verdict(1),
                                         prerequisites_of_calc={self.xd_ticket()})
            self.DeclareVectorOutputPort(
                "sensor_check_counts", BasicVector(3),
                lambda context, output: output.SetFromVector(self._monitor.counts(
                    context.get_discrete_state().get_value(self._monitor_state))),
                prerequisites_of_calc={self.xd_ticket()})
        if self._limit is not None:
            self.DeclareVectorOutputPort(
                "saturated", BasicVector(1),
                lambda context, output: output.SetAtIndex(0, float(self._terms.Eval(context).saturated)),
                prerequisites_of_calc={self._terms.ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    def regressor(self):
        """The arm model (Y_q and its true parameters) this controller uses."""
        return self._regressor

    def gains(self):
        """The AdaptiveArmGains (K_i, rho, Omega_i, Psi_i, Gamma_i, tau_f) this
        controller runs with: what a report (V of K 35) must use."""
        return self._gains

    def _calc_terms(self, context, value):
        g = self._gains
        x = self._state.Eval(context)
        q, v = x[: self._n], x[self._n :]
        x_o = self._object_state.Eval(context)
        x_d = self._desired_state.Eval(context)
        F_d = self._wrench_desired.Eval(context)
        F = self._wrench.Eval(context)
        dF = F_d - F
        state = context.get_discrete_state()
        z = state.get_value(self._filter)
        dF_rate = (dF - z) / g.filter_time_constant
        force_term = force_term_rate = None
        monitor = None
        force_terms = self._use_force
        if self._monitor is not None:
            monitor = self._monitor.evaluate(state.get_value(self._monitor_state), F)
            force_terms = force_terms and (monitor.healthy or self._fallback == NO_FALLBACK)
        if force_terms:
            eta = state.get_value(self._eta)
            force_term = g.Omega * dF + g.Psi * eta
            force_term_rate = g.Omega * dF_rate + g.Psi * dF
        elif self._use_force and self._fallback == HOLD_INTEGRAL:
            # The force correction held at its value (eta_i paused), with
            # no term of the faulty reading: no step in r'_ir at the switch.
            force_term = g.Psi * state.get_value(self._eta)
            force_term_rate = np.zeros(3)
        ref = arm_reference(
            x_o[:3], x_o[3:], x_d[:3], x_d[3:], self._desired_acceleration.Eval(context), self._p_object,
            rho=g.rho, force_term=force_term, force_term_rate=force_term_rate,
        )
        law = adaptive_law(self._kin, self._regressor, q, v, ref, F_d,
                           state.get_value(self._sigma), K=g.K, Gamma=g.Gamma, torque_limit=self._limit)
        saturated = law.undelivered is not None
        # K 24 integrates the force error the delivered torque answers.
        force_error = dF - law.undelivered if saturated else dF
        value.set_value(ArmControlTerms(s=law.s, dF=force_error, dF_rate=dF_rate, tau=law.tau,
                                        adaptation_rate=law.adaptation_rate, monitor=monitor,
                                        force_terms=force_terms, saturated=saturated))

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
        # (systems/fault_handling.py says why).
        paused = terms.monitor is not None and self._fallback != NO_FALLBACK and not terms.monitor.healthy
        if terms.monitor is not None:
            discrete_state.set_value(self._monitor_state, terms.monitor.next_state)
        if self._adapt and not paused:
            sigma = state.get_value(self._sigma)
            if self._robust is None:
                sigma_next = sigma + h * terms.adaptation_rate
            else:
                sigma_next = self._robust.step(sigma, h * terms.adaptation_rate, h)
            discrete_state.set_value(self._sigma, sigma_next)
        if self._use_force and not paused:
            discrete_state.set_value(self._eta, state.get_value(self._eta) + h * terms.dF)
        discrete_state.set_value(self._filter, state.get_value(self._filter) + h * terms.dF_rate)
