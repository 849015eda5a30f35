"""The object reference model with its parameter adaptation (K 13-16, K 40).

r'_or = r'_o^d + rho e_o                       (K 13)
F_o^d = Y_o(r''_or) sigma_o^ - K_o s_o          (K 14; K 40 drops K_o s_o)
sigma_o^' = -Gamma_o Y_o^T s_o                  (K 15)
s_o = r'_o - r'_or                              (K 16)

or, with a ``composite`` law (an option, not the paper's: the layer then
reads every arm's wrist wrench), Slotine & Li's composite law
sigma_o^' = -Gamma_o (Y_o^T s_o + Y_f^T R (Y_f sigma_o^ - F_f))
(systems/kawasaki/composite_adaptation.py, docs/identification.md).

One code path for either task space (systems/common/task_space.py): the
terms are systems/kawasaki/terms.py's ``object_reference_terms`` and
``object_adaptation_rate`` (the spatial e_o and the form of its rate in
r''_or are the task space's). The gains (rho, K_o, Gamma_o) are one frozen
``ObjectGains`` that checks itself, as the arms' ``AdaptiveArmGains``.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from coopmanip.systems.common.object_model import STANDARD_GRAVITY
from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.kawasaki.composite_adaptation import (
    composite_increment,
    filter_state_vector,
    initial_filter_state,
    split_filter_state,
)
from coopmanip.systems.kawasaki.terms import object_adaptation_rate, object_reference_terms


@dc.dataclass(frozen=True)
class ObjectGains:
    """The object layer's gains (K 13-15): rho, K_o (diagonal, m entries in
    the task space's order) and Gamma_o (diagonal, one per entry of sigma_o).

    Raises:
        ValueError: rho is not finite and positive, K_o not positive, Gamma_o
            not finite, or a diagonal is not a flat list of numbers.
    """

    rho: float
    K: np.ndarray  # K_o
    Gamma: np.ndarray  # Gamma_o

    def __post_init__(self):
        rho = float(self.rho)
        if not (math.isfinite(rho) and rho > 0.0):
            raise ValueError(f"ObjectGains.rho must be finite and positive, not {self.rho!r}")
        object.__setattr__(self, "rho", rho)
        for name, positive in (("K", True), ("Gamma", False)):
            value = np.array(getattr(self, name), dtype=float)
            if value.ndim != 1 or not len(value) or not np.all(np.isfinite(value)):
                raise ValueError(f"ObjectGains.{name} must be a list of finite numbers, not {getattr(self, name)!r}")
            if positive and np.any(value <= 0.0):
                raise ValueError(f"ObjectGains.{name} must be positive: {value}")
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        # Gamma_o's sign is left free, as AdaptiveArmGains.Gamma's: scenario
        # validation requires it positive, and the Theorem 1 test runs the law
        # with an explicitly flipped one (tests/test_kawasaki_closed_loop.py).


class ObjectReferenceModel(LeafSystem):
    """K 13-16 as a discrete system at the control period.

    .. pydrake_system::

        name: ObjectReferenceModel
        input_ports:
        - desired_state
        - desired_acceleration
        - object.estimated_state
        output_ports:
        - wrench_desired
        - residual
        - reference_velocity
        - reference_acceleration
        - parameter_estimate

    ``desired_state`` and ``object.estimated_state`` are object states in the layout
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
        gains: ObjectGains (rho, K_o with m entries, Gamma_o one per entry of
            sigma_o).
        initial_estimate: sigma_o^(0).
        adapt: update sigma_o^ (False: K §5, sigma_o known).
        feedback: keep K_o s_o in F_o^d (False: K 40).
        gravity: g (m/s^2) of g_o.
        robust: a RobustAdaptation modifying K 15 (with this system's Gamma_o),
            or None.
        task_space: systems.task_space.PLANAR (default) or SPATIAL.
        composite: a composite_adaptation.CompositeLaw, or None (K 15). Adds
            an input ``{arm}.wrench_measured`` (m) per arm of the law and the
            state group of its filters (z_p, z_g, z_F).

    Raises:
        ValueError: a gain or the initial estimate has the wrong size for
            the task space.
    """

    def __init__(self, *, period, gains, initial_estimate, adapt=True, feedback=True, gravity=STANDARD_GRAVITY,
                 robust=None, task_space=PLANAR, composite=None):
        super().__init__()
        m, p = task_space.m, task_space.sigma_o_size
        self._task_space = task_space
        # A systems.robust_adaptation.RobustAdaptation modifying K 15, or None.
        self._robust = robust
        self._period = float(period)
        self._gains = gains
        initial_estimate = np.asarray(initial_estimate, dtype=float)
        for name, value, size in (("K_o", gains.K, m), ("Gamma_o", gains.Gamma, p),
                                  ("initial_estimate", initial_estimate, p)):
            if value.shape != (size,):
                raise ValueError(f"{task_space}: {name} must have {size} entries, not shape {value.shape}")
        self._adapt = bool(adapt)
        self._feedback = bool(feedback)
        self._gravity = float(gravity)
        state_size = task_space.object_state_size
        self._desired_state = self.DeclareVectorInputPort("desired_state", state_size)
        self._desired_acceleration = self.DeclareVectorInputPort("desired_acceleration", m)
        self._object_state = self.DeclareVectorInputPort("object.estimated_state", state_size)
        self._sigma = self.DeclareDiscreteState(initial_estimate)
        # The object's motion once per plant sample (benchmarks/README.md).
        self._object_motion = self.DeclareCacheEntry(
            "object motion", ValueProducer(allocate=Value[object]().Clone, calc=self._calc_object_motion),
            {self._object_state.ticket()})
        # The desired motion once per tick: the terms are evaluated twice a
        # tick, for the update and again for the outputs (docs/drake_notes.md).
        self._desired_motion = self.DeclareCacheEntry(
            "desired motion", ValueProducer(allocate=Value[object]().Clone, calc=self._calc_desired_motion),
            {self._desired_state.ticket()})
        self._terms = self.DeclareCacheEntry(
            "object reference terms",
            ValueProducer(allocate=Value[object]().Clone, calc=self._calc_terms),
            {self.all_input_ports_ticket(), self.xd_ticket(), self._object_motion.ticket(),
             self._desired_motion.ticket()},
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
        self._composite = composite
        if composite is not None:
            self._wrenches = [self.DeclareVectorInputPort(f"{name}.wrench_measured", m) for name in composite.arm_names]
            self._filters = self.DeclareDiscreteState(filter_state_vector(initial_filter_state(task_space)))
        if self._adapt:
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    def task_space(self):
        """The task space (PLANAR or SPATIAL) of the ports."""
        return self._task_space

    def gains(self):
        """The ObjectGains (rho, K_o, Gamma_o) this system runs with: what a
        report (V of K 35) must use."""
        return self._gains

    def composite(self):
        """The CompositeLaw this system runs with, or None (K 15)."""
        return self._composite

    def _calc_object_motion(self, context, value):
        value.set_value(self._task_space.split_object_state(np.array(self._object_state.Eval(context))))

    def _calc_desired_motion(self, context, value):
        value.set_value(self._task_space.split_object_state(np.array(self._desired_state.Eval(context))))

    def _calc_terms(self, context, value):
        ts, g = self._task_space, self._gains
        value.set_value(object_reference_terms(
            ts, self._object_motion.Eval(context),
            self._desired_motion.Eval(context), self._desired_acceleration.Eval(context),
            context.get_discrete_state().get_value(self._sigma),
            rho=g.rho, K_o=g.K, gravity=self._gravity, feedback=self._feedback))

    def _output(self, field):
        def calc(context, output):
            output.SetFromVector(getattr(self._terms.Eval(context), field))
        return calc

    def _update(self, context, discrete_state):
        sigma = context.get_discrete_state().get_value(self._sigma)
        # Explicit Euler of K 15: the rate of the step's gain h Gamma_o, the
        # increment -(h Gamma_o) Y_o^T s_o in one product, as it always was.
        terms = self._terms.Eval(context)
        if self._composite is None:
            increment = object_adaptation_rate(self._period * self._gains.Gamma, terms)
        else:
            ts = self._task_space
            increment, filters = composite_increment(
                self._composite, ts, self._object_motion.Eval(context), [p.Eval(context) for p in self._wrenches],
                split_filter_state(ts, context.get_discrete_state().get_value(self._filters)), terms.Y_o,
                terms.s_o, sigma, Gamma=self._gains.Gamma, period=self._period, gravity=self._gravity)
            discrete_state.set_value(self._filters, filter_state_vector(filters))
        if self._robust is None:
            sigma_next = sigma + increment
        else:
            sigma_next = self._robust.step(sigma, increment, self._period, Gamma=self._gains.Gamma)
        discrete_state.set_value(self._sigma, sigma_next)
