"""The object reference model with its parameter adaptation (K 13-16, K 40).

r'_or = r'_o^d + rho e_o                       (K 13)
F_o^d = Y_o(r''_or) sigma_o^ - K_o s_o          (K 14; K 40 drops K_o s_o)
sigma_o^' = -Gamma_o Y_o^T s_o                  (K 15)
s_o = r'_o - r'_or                              (K 16)

For either task space (systems/common/task_space.py): the terms are
systems/kawasaki/terms.py's ``object_reference_terms`` (the spatial e_o, the
form of its rate in r''_or and the 12-number spatial object state are
documented there). The planar model keeps ``object_reference`` below, its
original numpy form (e_o a plain difference, not wrapped), so the planar
experiment's numbers stay bit for bit; tests/test_kawasaki_spatial_systems.py
checks the two agree to 1e-12 on planar inputs.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from coopmanip.systems.common.object_model import STANDARD_GRAVITY, object_regressor
from coopmanip.systems.common.task_space import PLANAR, object_state_size, split_object_state
from coopmanip.systems.kawasaki.terms import (
    ObjectReferenceTerms,
    object_reference_terms,
)


def object_reference(r_o, rd_o, r_d, rd_d, rdd_d, sigma_hat, *, rho, K_o, gravity=STANDARD_GRAVITY,
                     feedback=True):
    """Evaluates planar K 13-16 at one instant; returns ObjectReferenceTerms.

    The planar model's path (the module docstring); any task space:
    kawasaki_terms.object_reference_terms.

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

    ``desired_state`` and ``object_state`` are object states in the layout
    of ``task_space`` (planar (x, z, theta, x', z', theta'), 6; spatial
    (p, roll, pitch, yaw, v, omega), 12); ``desired_acceleration`` is
    r''_o^d (m). ``wrench_desired`` is F_o^d; ``residual`` s_o;
    ``reference_velocity`` r'_or; ``reference_acceleration`` r''_or (m each);
    ``parameter_estimate`` the state sigma_o^ (planar (m^, I^), spatial
    (m^, Ixx^, Iyy^, Izz^, Ixy^, Ixz^, Iyz^)), updated by explicit Euler of
    K 15 (frozen when ``adapt`` is False), modified by ``robust`` (a
    systems.robust_adaptation.RobustAdaptation) when given.

    Args:
        period: the control period h (s).
        rho: the scalar of K 13.
        object_gain: diagonal of K_o (m).
        adaptation_gain: diagonal of Gamma_o (one per entry of sigma_o).
        initial_estimate: sigma_o^(0).
        adapt: update sigma_o^ (False: K §5, sigma_o known).
        feedback: keep K_o s_o in F_o^d (False: K 40).
        gravity: g (m/s^2) of g_o.
        robust: a RobustAdaptation modifying K 15, or None.
        task_space: systems.task_space.PLANAR (default) or SPATIAL.

    Raises:
        ValueError: a gain or the initial estimate has the wrong size for
            the task space.
    """

    def __init__(self, *, period, rho, object_gain, adaptation_gain, initial_estimate,
                 adapt=True, feedback=True, gravity=STANDARD_GRAVITY, robust=None, task_space=PLANAR):
        super().__init__()
        m, p = task_space.m, task_space.sigma_o_size
        self._task_space = task_space
        # A systems.robust_adaptation.RobustAdaptation modifying K 15, or None.
        self._robust = robust
        self._period = float(period)
        self._rho = float(rho)
        self._K_o = np.asarray(object_gain, dtype=float).copy()
        self._Gamma_o = np.asarray(adaptation_gain, dtype=float).copy()
        initial_estimate = np.asarray(initial_estimate, dtype=float)
        for name, value, size in (("object_gain", self._K_o, m), ("adaptation_gain", self._Gamma_o, p),
                                  ("initial_estimate", initial_estimate, p)):
            if value.shape != (size,):
                raise ValueError(f"{task_space}: {name} must have {size} entries, not shape {value.shape}")
        self._adapt = bool(adapt)
        self._feedback = bool(feedback)
        self._gravity = float(gravity)
        state_size = object_state_size(task_space)
        self._desired_state = self.DeclareVectorInputPort("desired_state", state_size)
        self._desired_acceleration = self.DeclareVectorInputPort("desired_acceleration", m)
        self._object_state = self.DeclareVectorInputPort("object_state", state_size)
        self._sigma = self.DeclareDiscreteState(initial_estimate)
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
            self.DeclareVectorOutputPort(name, BasicVector(m), self._output(field),
                                         prerequisites_of_calc={self._terms.ticket()})
        self.DeclareStateOutputPort("parameter_estimate", self._sigma)
        if self._adapt:
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    def task_space(self):
        """The task space (PLANAR or SPATIAL) of the ports."""
        return self._task_space

    def adaptation_gain(self):
        """Gamma_o (K 15), the diagonal as a vector: what V of K 35 must use."""
        return self._Gamma_o.copy()

    def _calc_terms(self, context, value):
        x_d = self._desired_state.Eval(context)
        x_o = self._object_state.Eval(context)
        sigma = context.get_discrete_state().get_value(self._sigma)
        if self._task_space is PLANAR:
            terms = object_reference(
                x_o[:3], x_o[3:], x_d[:3], x_d[3:], self._desired_acceleration.Eval(context), sigma,
                rho=self._rho, K_o=self._K_o, gravity=self._gravity, feedback=self._feedback,
            )
        else:
            ts = self._task_space
            terms = object_reference_terms(
                ts, split_object_state(ts, x_o), split_object_state(ts, x_d),
                self._desired_acceleration.Eval(context), sigma,
                rho=self._rho, K_o=self._K_o, gravity=self._gravity, feedback=self._feedback,
            )
        value.set_value(terms)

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
