"""Choi's controller (C 8-12, docs/choi.md): the user's gains and the system that applies the law.

- ``ChoiGains``: the scenario's numbers (arm, self-motion and object gains,
  the decoupling), checked against a chain by ``check_chain``.
- ``ChoiDecouplingController``: u = -K_1(x) x' - K_2(x) x + C_hat (C 8) for
  two arms as a ``TemplateSystem`` (any scalar: it is converted for Drake's
  ``Linearize``), the gains recomputed from P and R at every evaluation by
  the pure functions of systems/choi/decoupling.py (whose docstring says
  which blocks the gains make), with its model plant's context in a cache
  entry (``plant_context_cache``, as Drake's ``InverseDynamics``).
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi.decoupling import control

DECOUPLINGS = ("arm_arm", "arm_object")


class GainError(ValueError):
    """Gains that cannot be used, or not on a chain: ``field`` (a ChoiGains
    attribute), ``value`` and why."""

    def __init__(self, field, value, why):
        super().__init__(f"{field} = {value!r}: {why}")
        self.field, self.value, self.why = field, value, why


@dc.dataclass(frozen=True)
class ChoiGains:
    """The user's numbers (systems/choi/decoupling.py says the blocks they make).

    Attributes:
        arm_damping: diagonal of k_11 = k_22 (N m s/rad), one per joint.
        arm_stiffness: diagonal of g_11 = g_22 (N m/rad).
        object_damping: D_o, m entries (the task space's wrench order: force
            rows first).
        object_stiffness: K_o, m entries.
        decoupling: "arm_arm" (C 10-11) or "arm_object" (C 12).
        self_motion_damping, self_motion_stiffness: k_s of a redundant arm's
            self-motion gains, one per joint, or empty (zero). Arms with
            n = m have no self-motion: they must be empty there
            (``check_chain``).

    Any finite values are accepted, negative ones too: the stability
    analysis crosses the boundary on purpose. Their sizes are checked
    against a chain by ``check_chain``.

    Raises:
        GainError: a gain is not finite numbers, the arm gains are empty or
            not of one length, the object gains likewise, a self-motion gain
            neither empty nor of the arm gains' length, or the decoupling is
            not one of ``DECOUPLINGS``.
    """

    arm_damping: tuple = (0.3, 0.3, 0.3)
    arm_stiffness: tuple = (2.0, 2.0, 2.0)
    object_damping: tuple = (80.0, 80.0, 1.0)
    object_stiffness: tuple = (500.0, 500.0, 5.0)
    decoupling: str = "arm_arm"
    self_motion_damping: tuple = ()
    self_motion_stiffness: tuple = ()

    def __post_init__(self):
        for name in ("arm_damping", "arm_stiffness", "object_damping", "object_stiffness",
                     "self_motion_damping", "self_motion_stiffness"):
            value = getattr(self, name)
            try:
                value = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise GainError(name, value, "must be finite numbers") from None
            if not all(math.isfinite(v) for v in value):
                raise GainError(name, value, "must be finite numbers")
            # Frozen: store the checked tuple of floats.
            object.__setattr__(self, name, value)
        for pair in (("arm_damping", "arm_stiffness"), ("object_damping", "object_stiffness")):
            lengths = [len(getattr(self, name)) for name in pair]
            if lengths[0] == 0 or lengths[0] != lengths[1]:
                raise GainError(pair[0], getattr(self, pair[0]),
                                f"{' and '.join(pair)} must be of one length, not empty: {lengths}")
        for name in ("self_motion_damping", "self_motion_stiffness"):
            if len(getattr(self, name)) not in (0, self.size):
                raise GainError(name, getattr(self, name), f"must be empty or one per joint ({self.size})")
        if self.decoupling not in DECOUPLINGS:
            raise GainError("decoupling", self.decoupling, f"must be one of {DECOUPLINGS}")

    @property
    def size(self):
        """The number of joints per arm the gains are for."""
        return len(self.arm_damping)

    def check_chain(self, arm_sizes, m):
        """Raises GainError unless the gains fit arms of ``arm_sizes`` joints
        in an m-dimensional task space: the arm gains one per joint of each
        arm, the object gains m; self-motion gains only for redundant arms
        (n_i > m; for n = m they must be empty: there is no self-motion);
        ``arm_object`` only for square arms (systems/choi/decoupling.py)."""
        for n in arm_sizes:
            if n != self.size:
                raise GainError("arm_damping", self.arm_damping,
                                    f"the arms have {' and '.join(map(str, arm_sizes))} joints: one gain per joint")
        if len(self.object_damping) != m:
            raise GainError("object_damping", self.object_damping, f"one per task-space direction ({m})")
        redundant = any(n > m for n in arm_sizes)
        for name in ("self_motion_damping", "self_motion_stiffness"):
            if getattr(self, name) and not redundant:
                raise GainError(name, getattr(self, name),
                                    f"must be empty: the arms have n = m = {m} joints (no self-motion)")
        if redundant and self.decoupling != "arm_arm":
            raise GainError("decoupling", self.decoupling,
                                "the arm_object decoupling (C 12) needs non-redundant arms (p_32 is m x n_2)")


@TemplateSystem.define("ChoiDecouplingController_")
def ChoiDecouplingController_(T):
    """Choi's controller as a stateless (feed-through) system, for any T."""

    class Impl(LeafSystem_[T]):
        """u = -K_1(x) x' - K_2(x) x + C_hat (C 8) for two arms.

        .. pydrake_system::

            name: ChoiDecouplingController
            input_ports:
            - {arm_1}.estimated_state
            - {arm_2}.estimated_state
            - object.estimated_state
            - desired_state
            output_ports:
            - {arm_1}.actuation
            - {arm_2}.actuation

        ``{arm}.estimated_state`` is (q_i, q_i') (2 n_i), ``object.estimated_state``
        the object state in the task space's layout (its pose vector and
        twist), ``desired_state`` (x_d, x_d') in Choi's order
        (2 (n_1 + n_2 + m); the object part is ignored on the open chain). The numeric
        parameter ``closed_chain`` (1: grasped, closed-chain gains; 0: free
        arms, open-chain gains) is what a grasp switches. No state: the
        system is feed-through, so a diagram with it and a SAP plant built
        with ``use_sampled_output_ports = False`` is single-rate and can be
        linearized (docs/drake_notes.md).

        The controller's own model (a MultibodyPlant of the same arms and
        object, converted to T) is evaluated in a context held by the cache
        entry ``plant_context_cache`` (one per context of this system, its
        prerequisites the state inputs), as Drake's ``InverseDynamics`` does.
        """

        def _construct(self, plant, layout, gains, closed=True, model_owner=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            # Whatever owns ``plant`` (e.g. its Diagram), kept alive with us.
            self._model_owner = model_owner
            self._plant_double = plant
            self._plant = plant if T is float else plant.ToScalarType[T]()
            self._layout = layout
            self._gains = gains
            self._closed_default = bool(closed)
            gains.check_chain(layout.arm_sizes, layout.m)
            self._arm_ports = [
                self.DeclareVectorInputPort(f"{name}.estimated_state", 2 * n)
                for name, n in zip(layout.arm_names, layout.arm_sizes)
            ]
            self._object_port = self.DeclareVectorInputPort("object.estimated_state",
                                                            layout.task_space.object_state_size)
            self._desired_port = self.DeclareVectorInputPort("desired_state", 2 * layout.size())
            self._closed_index = self.DeclareNumericParameter(
                BasicVector_[T]([1.0 if closed else 0.0])
            )
            state_tickets = {port.ticket() for port in self._arm_ports + [self._object_port]}
            self._plant_context_cache = self.DeclareCacheEntry(
                description="plant_context_cache",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(self._plant.CreateDefaultContext()),
                    calc=self._calc_plant_context,
                ),
                prerequisites_of_calc=state_tickets,
            )
            self._u_cache = self.DeclareCacheEntry(
                description="choi_actuation",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(object()), calc=self._calc_u
                ),
                prerequisites_of_calc={self._plant_context_cache.ticket(), self._desired_port.ticket(),
                                       self.all_parameters_ticket()},
            )
            o = layout.offsets(closed=False)
            for i, name in enumerate(layout.arm_names):
                self.DeclareVectorOutputPort(
                    f"{name}.actuation", layout.arm_sizes[i],
                    lambda context, output, i=i: output.SetFromVector(
                        self._u_cache.Eval(context)[o[i] : o[i + 1]]
                    ),
                    prerequisites_of_calc={self._u_cache.ticket()},
                )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self, other._plant_double, other._layout, other._gains,
                closed=other._closed_default, model_owner=other._model_owner, converter=converter,
            )

        @property
        def gains(self):
            return self._gains

        @property
        def layout(self):
            return self._layout

        def is_closed(self, context):
            """Whether ``context`` has the closed-chain gains."""
            value = context.get_numeric_parameter(self._closed_index).GetAtIndex(0)
            value = value if isinstance(value, float) else value.value()
            return value > 0.5

        def set_closed(self, context, closed):
            """Switches the gains (the grasp closes or opens)."""
            context.get_mutable_numeric_parameter(self._closed_index).SetAtIndex(
                0, 1.0 if closed else 0.0
            )

        def _calc_plant_context(self, context, abstract_value):
            layout, plant = self._layout, self._plant
            pose_size = layout.task_space.pose_size
            plant_context = abstract_value.get_mutable_value()
            q = np.array(plant.GetPositions(plant_context))
            v = np.array(plant.GetVelocities(plant_context))
            for port, qi, vi in zip(self._arm_ports, layout.arm_q, layout.arm_v):
                s = port.Eval(context)
                q[qi], v[vi] = s[: len(qi)], s[len(qi) :]
            s = self._object_port.Eval(context)
            q[layout.object_q], v[layout.object_v] = s[:pose_size], s[pose_size:]
            plant.SetPositions(plant_context, q)
            plant.SetVelocities(plant_context, v)

        def plant_context_cache(self):
            """The CacheEntry holding the model plant's context."""
            return self._plant_context_cache

        def chain_terms(self, context):
            """ChainTerms of the model at the measured state in ``context``."""
            plant_context = self._plant_context_cache.Eval(context)
            return cc.chain_terms(self._plant, plant_context, self._layout, closed=self.is_closed(context))

        def _calc_u(self, context, abstract_value):
            terms = self.chain_terms(context)
            d = self._desired_port.Eval(context)
            size, k = self._layout.size(), len(terms.x)
            u = control(terms, self._gains, d[:k], d[size : size + k])
            # A new array each time: cache values of cloned contexts may share
            # the holder object, never the array.
            abstract_value.set_value(np.array(u))

    return Impl


ChoiDecouplingController = ChoiDecouplingController_[None]
