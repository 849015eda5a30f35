"""One arm's adaptive hybrid position/force controller (K 20-29).

r'_i^d = W_i^T r'_o^d                                           (K 21)
r'_ir  = r'_i^d + rho W_i^T e_o + Omega_i dF_i + Psi_i eta_i     (K 23)
dF_i   = F_i^d - F_i,   eta_i = int dF_i dt                      (K 23-24)
u_i    = Y_i sigma_i^ + F_i^d - K_i s_i,  s_i = r'_i - r'_ir     (K 26)
sigma_i^' = -Gamma_i Y_i^T s_i                                   (K 28)
tau_i  = J_i^T u_i                                               (K 29)

with Y_i = J^-T Y_q(q, q', q'_r, q''_r), q'_r = J^-1 r'_ir and
q''_r = J^-1 (r''_ir - J' q'_r) (SPEC §4). r''_ir differentiates K 23: the
grasp vector turns with the object (W_i^T' from theta_o'), and dF_i' comes
from a first-order filter of dF_i (time constant tau_f):
z' = (dF_i - z) / tau_f, dF_i' ~ (dF_i - z) / tau_f.

The controller reads only its own arm's state and wrist wrench, the object
state, the desired object motion and its own F_i^d: no other arm's signal.
"""

import dataclasses as dc

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from systems.grasp import grasp_block, rotate_planar


@dc.dataclass(frozen=True)
class ArmReference:
    rd_r: np.ndarray  # r'_ir (K 23)
    rdd_r: np.ndarray  # r''_ir


def arm_reference(r_o, rd_o, r_d, rd_d, rdd_d, p_oc_object, *, rho, force_term=None, force_term_rate=None):
    """r'_ir and r''_ir of K 23 and its derivative.

    Args:
        r_o, rd_o: measured object pose and velocity.
        r_d, rd_d, rdd_d: desired object pose, velocity, acceleration.
        p_oc_object: p_oci^O, the grasp point in the object frame.
        rho: the scalar of K 13.
        force_term: Omega dF + Psi eta (None for the force-sensorless variant).
        force_term_rate: its time derivative, Omega dF' + Psi dF.
    """
    p = rotate_planar(r_o[2], p_oc_object)
    p_dot = rd_o[2] * np.array([-p[1], p[0]])
    W_T = grasp_block(p).T
    W_T_dot = np.zeros((3, 3))
    W_T_dot[0, 2], W_T_dot[1, 2] = -p_dot[1], p_dot[0]
    v_ref = rd_d + rho * (r_d - r_o)
    a_ref = rdd_d + rho * (rd_d - rd_o)
    rd_r = W_T @ v_ref
    rdd_r = W_T_dot @ v_ref + W_T @ a_ref
    if force_term is not None:
        rd_r = rd_r + force_term
        rdd_r = rdd_r + force_term_rate
    return ArmReference(rd_r=rd_r, rdd_r=rdd_r)


@dc.dataclass(frozen=True)
class ArmControlTerms:
    s: np.ndarray  # s_i (K 26)
    dF: np.ndarray  # F_i^d - F_i
    dF_rate: np.ndarray  # filtered dF_i'
    tau: np.ndarray  # tau_i (K 29)
    adaptation_rate: np.ndarray  # -Gamma_i Y_i^T s_i (K 28)


@dc.dataclass(frozen=True)
class AdaptiveArmGains:
    """Gains of one arm (K 23, 26, 28); diagonals as vectors."""

    K: np.ndarray  # K_i
    rho: float
    Omega: np.ndarray  # Omega_i
    Psi: np.ndarray  # Psi_i
    Gamma: float  # every diagonal element of Gamma_i
    filter_time_constant: float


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
        initial_estimate: sigma_i^(0).
        adapt: update sigma_i^ (False: K §4/§5, sigma known).
        use_force: keep the force terms of K 23 (False: force-sensorless).
    """

    def __init__(self, *, kinematics, regressor, grasp_point, gains, period, initial_estimate,
                 adapt=True, use_force=True):
        super().__init__()
        self._kin = kinematics
        self._regressor = regressor
        self._p_object = np.asarray(grasp_point, dtype=float).copy()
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
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    def regressor(self):
        """The arm model (Y_q and its true parameters) this controller uses."""
        return self._regressor

    def _calc_terms(self, context, value):
        g = self._gains
        x = self._state.Eval(context)
        q, v = x[: self._n], x[self._n :]
        x_o = self._object_state.Eval(context)
        x_d = self._desired_state.Eval(context)
        F_d = self._wrench_desired.Eval(context)
        dF = F_d - self._wrench.Eval(context)
        z = context.get_discrete_state(self._filter).get_value()
        dF_rate = (dF - z) / g.filter_time_constant
        force_term = force_term_rate = None
        if self._use_force:
            eta = context.get_discrete_state(self._eta).get_value()
            force_term = g.Omega * dF + g.Psi * eta
            force_term_rate = g.Omega * dF_rate + g.Psi * dF
        ref = arm_reference(
            x_o[:3], x_o[3:], x_d[:3], x_d[3:], self._desired_acceleration.Eval(context), self._p_object,
            rho=g.rho, force_term=force_term, force_term_rate=force_term_rate,
        )
        J = self._kin.jacobian(q)
        s = J @ v - ref.rd_r
        qd_r = np.linalg.solve(J, ref.rd_r)
        qdd_r = np.linalg.solve(J, ref.rdd_r - self._kin.jacobian_dot(q, v) @ qd_r)
        Y_q = self._regressor.joint_regressor(q, v, qd_r, qdd_r)
        sigma = context.get_discrete_state(self._sigma).get_value()
        tau = Y_q @ sigma + J.T @ (F_d - g.K * s)
        # Y_i^T s_i = Y_q^T J^-1 s_i (Y_i = J^-T Y_q).
        adaptation_rate = -g.Gamma * (Y_q.T @ np.linalg.solve(J, s))
        value.set_value(ArmControlTerms(s=s, dF=dF, dF_rate=dF_rate, tau=tau,
                                        adaptation_rate=adaptation_rate))

    def _output(self, field):
        def calc(context, output):
            output.SetFromVector(getattr(self._terms.Eval(context), field))
        return calc

    def _update(self, context, discrete_state):
        terms = self._terms.Eval(context)
        h = self._period
        if self._adapt:
            sigma = context.get_discrete_state(self._sigma).get_value()
            discrete_state.get_mutable_vector(self._sigma).SetFromVector(sigma + h * terms.adaptation_rate)
        if self._use_force:
            eta = context.get_discrete_state(self._eta).get_value()
            discrete_state.get_mutable_vector(self._eta).SetFromVector(eta + h * terms.dF)
        z = context.get_discrete_state(self._filter).get_value()
        discrete_state.get_mutable_vector(self._filter).SetFromVector(z + h * terms.dF_rate)
