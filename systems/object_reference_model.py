"""The object reference model with its parameter adaptation (K 13-16, K 40).

r'_or = r'_o^d + rho e_o                       (K 13)
F_o^d = Y_o(r''_or) sigma_o^ - K_o s_o          (K 14; K 40 drops K_o s_o)
sigma_o^' = -Gamma_o Y_o^T s_o                  (K 15)
s_o = r'_o - r'_or                              (K 16)
"""

from typing import NamedTuple

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from coopmanip.systems.object_model import STANDARD_GRAVITY, object_regressor


class ObjectReferenceTerms(NamedTuple):
    """K 13-16 at one instant."""

    e_o: np.ndarray
    s_o: np.ndarray
    rd_or: np.ndarray
    rdd_or: np.ndarray
    Y_o: np.ndarray
    F_o_desired: np.ndarray


def object_reference(r_o, rd_o, r_d, rd_d, rdd_d, sigma_hat, *, rho, K_o, gravity=STANDARD_GRAVITY,
                     feedback=True):
    """Evaluates K 13-16 at one instant; returns ObjectReferenceTerms.

    Args:
        r_o, rd_o: measured object pose and velocity.
        r_d, rd_d, rdd_d: desired pose, velocity and acceleration.
        sigma_hat: current estimate of sigma_o = (m, I).
        rho: the scalar of K 13.
        K_o: diagonal of the object gain (K 14).
        feedback: False for K 40 (known parameters: no K_o s_o term).
    """
    e_o = r_d - r_o
    rd_or = rd_d + rho * e_o
    rdd_or = rdd_d + rho * (rd_d - rd_o)
    s_o = rd_o - rd_or
    Y_o = object_regressor(rdd_or, gravity)
    F = Y_o @ sigma_hat
    if feedback:
        F = F - K_o * s_o
    return ObjectReferenceTerms(e_o=e_o, s_o=s_o, rd_or=rd_or, rdd_or=rdd_or, Y_o=Y_o, F_o_desired=F)


class ObjectReferenceModel(LeafSystem):
    """K 13-16 as a discrete system at the control period.

    .. pydrake_system::

        name: ObjectReferenceModel
        input_ports:
        - desired_state
        - desired_acceleration
        - object_state
        output_ports:
        - wrench_desired
        - residual
        - reference_velocity
        - reference_acceleration
        - parameter_estimate

    ``wrench_desired`` is F_o^d; ``residual`` s_o; ``parameter_estimate`` the
    state sigma_o^ = (m^, I^), updated by explicit Euler of K 15 (frozen
    when ``adapt`` is False), modified by ``robust`` (a
    systems.robust_adaptation.RobustAdaptation) when given.
    """

    def __init__(self, *, period, rho, object_gain, adaptation_gain, initial_estimate,
                 adapt=True, feedback=True, gravity=STANDARD_GRAVITY, robust=None):
        super().__init__()
        # A systems.robust_adaptation.RobustAdaptation modifying K 15, or None.
        self._robust = robust
        self._period = float(period)
        self._rho = float(rho)
        self._K_o = np.asarray(object_gain, dtype=float).copy()
        self._Gamma_o = np.asarray(adaptation_gain, dtype=float).copy()
        self._adapt = bool(adapt)
        self._feedback = bool(feedback)
        self._gravity = float(gravity)
        self._desired_state = self.DeclareVectorInputPort("desired_state", 6)
        self._desired_acceleration = self.DeclareVectorInputPort("desired_acceleration", 3)
        self._object_state = self.DeclareVectorInputPort("object_state", 6)
        self._sigma = self.DeclareDiscreteState(np.asarray(initial_estimate, dtype=float))
        self._terms = self.DeclareCacheEntry(
            "object reference terms",
            ValueProducer(allocate=Value[object]().Clone, calc=self._calc_terms),
            {self.all_input_ports_ticket(), self.xd_ticket()},
        )
        for name, field in (
            ("wrench_desired", "F_o_desired"),
            ("residual", "s_o"),
            ("reference_velocity", "rd_or"),
            ("reference_acceleration", "rdd_or"),
        ):
            self.DeclareVectorOutputPort(name, BasicVector(3), self._output(field),
                                         prerequisites_of_calc={self._terms.ticket()})
        self.DeclareStateOutputPort("parameter_estimate", self._sigma)
        if self._adapt:
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)


    def adaptation_gain(self):
        """Gamma_o (K 15), the diagonal as a vector: what V of K 35 must use."""
        return self._Gamma_o.copy()

    def _calc_terms(self, context, value):
        x_d = self._desired_state.Eval(context)
        x_o = self._object_state.Eval(context)
        value.set_value(object_reference(
            x_o[:3], x_o[3:], x_d[:3], x_d[3:], self._desired_acceleration.Eval(context),
            context.get_discrete_state().get_value(self._sigma),
            rho=self._rho, K_o=self._K_o, gravity=self._gravity, feedback=self._feedback,
        ))

    def _output(self, field):
        def calc(context, output):
            output.SetFromVector(getattr(self._terms.Eval(context), field))
        return calc

    def _update(self, context, discrete_state):
        terms = self._terms.Eval(context)
        sigma = context.get_discrete_state().get_value(self._sigma)
        if self._robust is None:
            sigma_next = sigma - self._period * self._Gamma_o * (terms.Y_o.T @ terms.s_o)
        else:
            sigma_next = self._robust.step(
                sigma, -self._period * self._Gamma_o * (terms.Y_o.T @ terms.s_o), self._period)
        discrete_state.set_value(self._sigma, sigma_next)
