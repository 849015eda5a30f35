"""Choi's dynamic decoupling by full-state feedback (C 8-12, docs/choi.md).

    u = -K_1(x) x' - K_2(x) x + C_hat                                   (C 8)

with x the error from a desired configuration that satisfies alpha = 0, the
bottom block row of K_1 and K_2 zero (the object has no actuator), and the
closed loop (C 9, with the corrected x'' = P (u - C) - R x' of docs/choi.md)

    x'' + (P K_1 + R) x' + P K_2 x = 0.

The gains are recomputed from P and R at every evaluation.

Blocks, their sizes from the chain (systems/choi/closed_chain.py: n joints per
arm, m task dimensions, n = m: planar 3, spatial 6), x and x' in velocity
coordinates (spatial: the object's twist (v, w); its pose error
(p - p_d, log(R R_d^T)), world frame):

- Diagonal blocks, the user's ``arm_damping`` and ``arm_stiffness``, one
  per joint: k_11 = k_22 = diag(arm_damping), g_11 = g_22 = diag(arm_stiffness).
- Object-column blocks, from the user's ``object_damping`` D_o and
  ``object_stiffness`` K_o (m each), read as a task-space spring-damper on
  the object pose error (planar N/m, N/m, N m/rad and N s/m, N s/m,
  N m s/rad; spatial N/m along the world's x, y, z and N m/rad about the
  object's own x, y, z axes, likewise the damping: ``object_gain``): the
  object wrench -K_o e_o - D_o e_o' is distributed to the grasps by W^+
  (K 17-18) and mapped to joint torques by J_i^T, i.e.
  g_i3 = J_i^T (W^+)_i K_o and k_i3 = J_i^T (W^+)_i D_o
  ((W^+)_i the m x m block row of arm i).
- ``decoupling: arm_arm`` (C 10), off-diagonal arm blocks from C 11 as
  corrected by docs/choi.md:
  k_12 = -p_11^{-1}(p_12 k_22 + r_12), k_21 = -p_22^{-1}(p_21 k_11 + r_21),
  g_12 = -p_11^{-1} p_12 g_22,       g_21 = -p_22^{-1} p_21 g_11.
- ``decoupling: arm_object`` (C 12), zeroing (P K_1 + R)_13, (P K_1 + R)_31,
  (P K_2)_13 and (P K_2)_31 instead: the 13 blocks through arm 1's object
  column, k_13 = -p_11^{-1}(p_12 k_23 + r_13), g_13 = -p_11^{-1} p_12 g_23
  (k_23, g_23 from D_o, K_o as above); the 31 blocks do not involve the
  object column at all, (P K_1 + R)_31 = p_31 k_11 + p_32 k_21 + r_31, so they
  take k_21 = -p_32^{-1}(p_31 k_11 + r_31), g_21 = -p_32^{-1} p_31 g_11. This
  is why C 10 and C 12 cannot both hold: both need k_21. C 10 is not
  imposed in this mode (k_12 = g_12 = 0).
- Open chain (no object): x = (q_1, q_2), every off-diagonal block zero.

C_hat: the paper's C_hat = (c_1, c_2, 0) cannot cancel the object's own bias
C_0 (its weight), which then acts as a constant disturbance. Here the arms
also carry it through the grasp: C_hat = (C_1 + J_1^T F'_1, C_2 + J_2^T F'_2, 0)
with F' = W^+ C_0 (so W F' = C_0). Then C_hat - C = G F' lies in
range(G) = null(P), so P (C_hat - C) = 0 at every state and C 9 holds
exactly (with the exact model the controller has of the plant).

The gain functions are pure and T-generic (float or AutoDiffXd; the
matrix ones also take stacks of states, for the stability analysis);
``ChoiDecouplingController`` is the ``TemplateSystem`` around them, with its
model plant's context in a cache entry (``plant_context_cache``, as Drake's
``InverseDynamics``).
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from coopmanip.systems.choi import chain_kinematics as ck
from coopmanip.systems.choi import closed_chain as cc
from coopmanip.systems.choi.task_terms import configuration_error, object_gain

DECOUPLINGS = ("arm_arm", "arm_object")
# A @ B for float, AutoDiffXd (in C++) and stacks of matrices.
mm = ck.matmul


# Lengths a gain may have: one entry per joint (= per task dimension) of a
# planar or a spatial chain.
GAIN_LENGTHS = (3, 6)


@dc.dataclass(frozen=True)
class ChoiGains:
    """The user's numbers (see the module docstring for the blocks they make).

    Attributes:
        arm_damping: diagonal of k_11 = k_22 (N m s/rad), one per joint.
        arm_stiffness: diagonal of g_11 = g_22 (N m/rad).
        object_damping: D_o, m entries (planar N s/m, N s/m, N m s/rad;
            spatial force rows first).
        object_stiffness: K_o, m entries (planar N/m, N/m, N m/rad).
        decoupling: "arm_arm" (C 10-11) or "arm_object" (C 12).

    Any finite values are accepted, negative ones too: the stability
    analysis crosses the boundary on purpose.

    Raises:
        ValueError: a gain is not 3 (planar) or 6 (spatial) finite numbers,
            the four are not of one length, or the decoupling is not one of
            ``DECOUPLINGS``.
    """

    arm_damping: tuple = (0.3, 0.3, 0.3)
    arm_stiffness: tuple = (2.0, 2.0, 2.0)
    object_damping: tuple = (80.0, 80.0, 1.0)
    object_stiffness: tuple = (500.0, 500.0, 5.0)
    decoupling: str = "arm_arm"

    def __post_init__(self):
        names = ("arm_damping", "arm_stiffness", "object_damping", "object_stiffness")
        for name in names:
            value = getattr(self, name)
            try:
                value = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be {GAIN_LENGTHS} numbers, not {value!r}") from None
            if len(value) not in GAIN_LENGTHS or not all(math.isfinite(v) for v in value):
                raise ValueError(f"{name} must be 3 (planar) or 6 (spatial) finite numbers, not {value!r}")
            # Frozen: store the checked tuple of floats.
            object.__setattr__(self, name, value)
        if len({len(getattr(self, name)) for name in names}) != 1:
            raise ValueError(f"{', '.join(names)} must have one length (n = m), not "
                             f"{[len(getattr(self, name)) for name in names]}")
        if self.decoupling not in DECOUPLINGS:
            raise ValueError(f"decoupling must be one of {DECOUPLINGS}, not {self.decoupling!r}")

    @property
    def size(self):
        """The number of joints per arm (= task dimensions) the gains are for."""
        return len(self.arm_damping)


def _offsets(terms):
    """Start of each block of x: arm 1, arm 2, object, end (n, n, m)."""
    n, m = terms.sizes
    return (0, n, 2 * n, 2 * n + m)


def _block(A, i, j, offsets):
    return A[..., offsets[i] : offsets[i + 1], offsets[j] : offsets[j + 1]]


def _set_block(A, i, j, value, offsets):
    A[..., offsets[i] : offsets[i + 1], offsets[j] : offsets[j + 1]] = value


def _grasp_pinv_rows(terms):
    """(W^+)_i, i = 1, 2: the m x m block rows of W^+ = W^T (W W^T)^{-1} (K 18),
    W = [W_1 W_2] with the grasp vectors the chain terms use."""
    m = terms.sizes[1]
    return [terms.W_pinv[..., :m, :], terms.W_pinv[..., m:, :]]


def object_column(terms, task_gain):
    """[J_i^T (W^+)_i K] for both arms, K = ``object_gain(terms, task_gain)``:
    a task-space gain on the object pose error made into object-column joint
    blocks."""
    D = object_gain(terms, task_gain)
    return [mm(mm(ck.matrix_transpose(J), Wp), D) for J, Wp in zip(terms.J, _grasp_pinv_rows(terms))]


def _check_size(terms, gains):
    n, m = terms.sizes
    if gains.size != n or n != m:
        raise ValueError(f"the gains are for {gains.size} joints per arm; the chain has n = {n}, m = {m}")


def gain_matrices(terms, gains):
    """K_1, K_2 of C 8 at the state of ``terms`` ((2n + m) squared closed,
    2n open; stacks of states give stacks).

    Returns:
        (K_1, K_2), the last block row zero on the closed chain.

    Raises:
        ValueError: the gains are not of the chain's size.
    """
    _check_size(terms, gains)
    o = _offsets(terms)
    kd = np.diag(np.asarray(gains.arm_damping, dtype=float))
    kp = np.diag(np.asarray(gains.arm_stiffness, dtype=float))
    size = o[3] if terms.closed else o[2]
    shape = terms.P.shape[:-2] + (size, size)
    K1 = np.zeros(shape, dtype=terms.P.dtype)
    K2 = np.zeros(shape, dtype=terms.P.dtype)
    for i in range(2):
        _set_block(K1, i, i, kd, o)
        _set_block(K2, i, i, kp, o)
    if not terms.closed:
        return K1, K2
    P, R = terms.P, terms.R
    p = lambda i, j: _block(P, i - 1, j - 1, o)
    r = lambda i, j: _block(R, i - 1, j - 1, o)
    k_obj = object_column(terms, gains.object_damping)
    g_obj = object_column(terms, gains.object_stiffness)
    if gains.decoupling == "arm_arm":
        # C 11 (corrected, docs/choi.md).
        p11_inv, p22_inv = ck.matrix_inverse(p(1, 1)), ck.matrix_inverse(p(2, 2))
        _set_block(K1, 0, 1, -mm(p11_inv, mm(p(1, 2), kd) + r(1, 2)), o)
        _set_block(K1, 1, 0, -mm(p22_inv, mm(p(2, 1), kd) + r(2, 1)), o)
        _set_block(K2, 0, 1, -mm(mm(p11_inv, p(1, 2)), kp), o)
        _set_block(K2, 1, 0, -mm(mm(p22_inv, p(2, 1)), kp), o)
        for i in range(2):
            _set_block(K1, i, 2, k_obj[i], o)
            _set_block(K2, i, 2, g_obj[i], o)
    else:
        # C 12: zero the 13 blocks through arm 1's object column ...
        p11_inv = ck.matrix_inverse(p(1, 1))
        _set_block(K1, 1, 2, k_obj[1], o)
        _set_block(K2, 1, 2, g_obj[1], o)
        _set_block(K1, 0, 2, -mm(p11_inv, mm(p(1, 2), k_obj[1]) + r(1, 3)), o)
        _set_block(K2, 0, 2, -mm(mm(p11_inv, p(1, 2)), g_obj[1]), o)
        # ... and the 31 blocks through k_21, g_21.
        p32_inv = ck.matrix_inverse(p(3, 2))
        _set_block(K1, 1, 0, -mm(p32_inv, mm(p(3, 1), kd) + r(3, 1)), o)
        _set_block(K2, 1, 0, -mm(mm(p32_inv, p(3, 1)), kp), o)
    return K1, K2


def feedforward(terms):
    """C_hat (module docstring) at one state: the arms' bias plus, on the
    closed chain, the torques J_i^T F'_i that carry the object's bias C_0
    through the grasp."""
    o = _offsets(terms)
    C = terms.C
    if not terms.closed:
        return C.copy()
    C0 = C[o[2] :]
    rows = _grasp_pinv_rows(terms)
    out = np.zeros_like(C)
    for i in range(2):
        out[o[i] : o[i + 1]] = C[o[i] : o[i + 1]] + mm(terms.J[i].T, mm(rows[i], C0))
    return out


def closed_loop_matrices(terms, K1, K2):
    """(P K_1 + R, P K_2) of C 9."""
    return mm(terms.P, K1) + terms.R, mm(terms.P, K2)


def decoupling_residuals(terms, K1, K2):
    """Frobenius norms of the blocks C 10 and C 12 ask to vanish.

    Returns:
        {"K1_12": ||(P K_1 + R)_12||, "K1_21", "K2_12", "K2_21", "K1_13",
        "K1_31", "K2_13", "K2_31", and "scale": ||P K_1 + R|| + ||P K_2||}
        (floats, or arrays over a stack; the 13 and 31 entries only on the
        closed chain).
    """
    A1, A2 = closed_loop_matrices(terms, K1, K2)
    o = _offsets(terms)
    pairs = [(0, 1), (1, 0)] + ([(0, 2), (2, 0)] if terms.closed else [])
    out = {}
    for name, A in (("K1", A1), ("K2", A2)):
        for i, j in pairs:
            out[f"{name}_{i + 1}{j + 1}"] = np.linalg.norm(_block(A, i, j, o), axis=(-2, -1))
    out["scale"] = np.linalg.norm(A1, axis=(-2, -1)) + np.linalg.norm(A2, axis=(-2, -1))
    if A1.ndim == 2:
        out = {k: float(v) for k, v in out.items()}
    return out


def control(terms, gains, x_desired, xdot_desired):
    """u of C 8 for the arms (2n torques) at the state of ``terms``.

    Args:
        terms: ChainTerms at the measured state.
        gains: ChoiGains.
        x_desired, xdot_desired: the desired configuration and velocity in
            Choi's order, of the same length as terms.x.
    """
    K1, K2 = gain_matrices(terms, gains)
    e = configuration_error(terms, x_desired)
    edot = terms.xdot - xdot_desired
    u = -mm(K1, edot) - mm(K2, e) + feedforward(terms)
    return u[: 2 * terms.sizes[0]]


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

        ``{arm}.estimated_state`` is (q_i, q_i') (2n), ``object.estimated_state``
        (x_0, x_0') (2m: planar (x, z, theta) and its rates; spatial the
        station's (p, rpy, v, w)), ``desired_state`` (x_d, x_d') in Choi's
        order (2 (2n + m): 18 planar, 36 spatial; the object part is ignored
        on the open chain). The numeric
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
            if gains.size != layout.n:
                raise ValueError(f"the gains are for {gains.size} joints per arm, the chain's arms have {layout.n}")
            n, m = layout.n, layout.m
            self._arm_ports = [
                self.DeclareVectorInputPort(f"{name}.estimated_state", 2 * n) for name in layout.arm_names
            ]
            self._object_port = self.DeclareVectorInputPort("object.estimated_state", 2 * m)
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
            for i, name in enumerate(layout.arm_names):
                self.DeclareVectorOutputPort(
                    f"{name}.actuation", n,
                    lambda context, output, i=i: output.SetFromVector(
                        self._u_cache.Eval(context)[i * n : (i + 1) * n]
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
            n, m = layout.n, layout.m
            plant_context = abstract_value.get_mutable_value()
            q = np.array(plant.GetPositions(plant_context))
            v = np.array(plant.GetVelocities(plant_context))
            for port, qi, vi in zip(self._arm_ports, layout.arm_q, layout.arm_v):
                s = port.Eval(context)
                q[qi], v[vi] = s[:n], s[n:]
            s = self._object_port.Eval(context)
            q[layout.object_q], v[layout.object_v] = s[:m], s[m:]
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
