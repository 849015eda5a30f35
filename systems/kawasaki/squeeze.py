"""The squeeze of a friction grasp, chosen each tick from the friction cones (docs/friction_grasp.md).

Kawasaki's distributor (K 17) gives each pad i its share of the desired
object wrench and an internal part:

    F^d = W⁺ F_o^d + (I − W⁺ W) f_int^d.

For a friction grasp f_int^d is what holds the object. The rule here takes
it along one fixed internal direction e, scaled by the squeeze λ ≥ 0:
f_int^d = λ e, with e ∈ null(W) (so (I − W⁺ W) e = e: the squeeze adds no
net wrench) and each pad's block of e a pure push along its inward normal,
e_i = (α_i n_i, 0) with α_i > 0. Two facing pads (n_2 = −n_1, the grasp
points on one line along n_1) have e = (n_1, 0, −n_1, 0), α = (1, 1): the
internal force f_int,1 = −f_int,2 = λ n_1 of the grasp axis.

With (f_i, τ_i) = (W⁺ F_o^d)_i, the pad's share (τ_i about its grasp point),
N_i⁰ = f_i·n_i, the squeeze changes the normal force alone,
N_i = N_i⁰ + α_i λ: the tangential force f_i − N_i⁰ n_i, the torsional
moment τ_i·n_i and the moment across the normal n_i × τ_i do not change
(the push acts at the grasp point, along n_i). Each condition of
systems/common/friction_cone.py with its coefficient scaled by a margin
c < 1 is then a lower bound on N_i:

    tangential   N_i ≥ ‖f_i − N_i⁰ n_i‖ / (c μ),
    torsional    c μ_t(N_i) N_i ≥ |τ_i·n_i|,
    combined     c N_i ≥ √((‖f_i − N_i⁰ n_i‖ / μ)² + (τ_i·n_i / μ_t(N_i))²),
    tilt         N_i ≥ b(n_i × τ_i) / c, b the pad's ``cop_bound`` (the centre
                 of pressure within c of the pad's extent),

and the smallest squeeze meeting all of them, with a floor λ_0 for the
loads the model does not know, is

    λ = max(λ_0, max_i (N_i* − N_i⁰) / α_i),

N_i* the largest of pad i's bounds. The combined condition is the
ellipsoidal approximation of the patch's limit surface (Howe & Cutkosky,
IJRR 15(6), 1996): a patch that carries a tangential force and a torsional
moment at once slips before either reaches its own limit. The first two
conditions alone (``limit="separate"``) are not safe then: on the two-UR5
prototype with disk pads (docs/friction_grasp.md), a hold whose
tangential and torsional shares each ask for the same squeeze λ₁ kept
slipping up to 1.57 λ₁ (the exact limit surface of the pads' contact
polygons: 1.569 λ₁; of a uniform disk: 1.512 λ₁); the ellipse asks for
√2 λ₁ = 1.41 λ₁, and the margin c covers the rest. The tangential,
combined (constant μ_t) and tilt bounds are in closed form. With a
load-dependent μ_t (a rounded pad whose patch grows with N, Hertz:
a ∝ N^(1/3)) the torsional and combined bounds are found by bisection on
N, which needs μ_t(N) N nondecreasing.

What is from the literature: the friction cone and the soft-finger
torsional limit (Murray, Li & Sastry 1994, ch. 5), the internal force as the
grasping force in the null space of the grasp matrix (Yoshikawa & Nagai,
"Manipulating and grasping forces in manipulation by multifingered robot
hands", IEEE Trans. Robotics and Automation 7(1), 1991; Kerr & Roth,
"Analysis of multifingered hands", IJRR 4(4), 1986). What is the project's:
the scalar rule on top of K 17's W⁺ split, its margin and floor, the
choice of the ellipse from the prototype's measurements, and
computing it in the force distributor from F_o^d and the object's
orientation alone (no arm's signal). With k > 2 pads the rule holds for
any e of the form above (for instance pads whose normals' lines meet in
one point, with Σ α_i n_i = 0); otherwise the least squeeze is a second-order
cone programme over all of null(W) (Buss, Hashimoto & Moore, "Dextrous hand
grasping force optimization", IEEE Trans. Robotics and Automation 12(3),
1996), which this module does not solve: ``SqueezeRule`` refuses such a
grasp.
"""

import math
from typing import NamedTuple

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.kawasaki.force_distributor import ObjectFrameDistribution

# Bisection on N stops when the bracket is this small relative to it.
_RELATIVE_TOLERANCE = 1e-10
_ABSOLUTE_TOLERANCE = 1e-12
_MAX_DOUBLINGS = 200


class SqueezeBound(NamedTuple):
    """The squeeze λ and what set it."""

    # λ = max(floor, tangential, torsional, combined, tilt) (N).
    squeeze: float
    # Each condition's smallest λ, the largest over the pads (N; −inf when
    # the condition is not checked: combined with limit="separate", tilt
    # without a pad shape).
    tangential: float
    torsional: float
    combined: float
    tilt: float
    # The pad that set λ, or −1 for the floor.
    limiting_pad: int


def _smallest_normal(holds, scale):
    """The smallest N ≥ 0 with holds(N), for a predicate false below and true
    above one N (bisection; ``scale`` a first guess of its size)."""
    if holds(0.0):
        return 0.0
    hi = max(1.0, scale)
    for _ in range(_MAX_DOUBLINGS):
        if holds(hi):
            break
        hi *= 2.0
    else:
        raise ValueError(f"no normal force meets the friction condition (load of size {scale})")
    lo = 0.0
    # A bound at N → 0 (a vanishing load) ends on the absolute tolerance.
    while hi - lo > _RELATIVE_TOLERANCE * hi and hi > _ABSOLUTE_TOLERANCE:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    return hi


def _normal_bounds(t, tau_n, mu, mu_t, margin, combined):
    """N* of the torsional and the combined condition (module docstring) for
    a tangential force t and a torsional moment τ_n (−inf when not checked)."""
    tau_n = abs(float(tau_n))
    if not callable(mu_t):
        torsional = tau_n / (margin * mu_t)
        ellipse = math.hypot(t / mu, tau_n / mu_t) / margin if combined else -math.inf
        return torsional, ellipse
    torsional = _smallest_normal(lambda N: margin * mu_t(N) * N >= tau_n, tau_n)
    if not combined:
        return torsional, -math.inf
    ellipse = _smallest_normal(lambda N: N > 0 and margin * N >= math.hypot(t / mu, tau_n / mu_t(N)),
                               t / mu + tau_n)
    return torsional, ellipse


LIMITS = ("ellipse", "separate")


def _check_coefficients(mu, mu_t, margin, floor, limit):
    if limit not in LIMITS:
        raise ValueError(f"limit must be one of {LIMITS}, not {limit!r}")
    if not 0.0 < margin <= 1.0:
        raise ValueError(f"the margin c must lie in (0, 1], not {margin}")
    if not (mu > 0 and floor >= 0 and (callable(mu_t) or mu_t > 0)):
        raise ValueError(f"mu > 0, mu_t > 0 and floor >= 0 are required, not {mu}, {mu_t}, {floor}")


def smallest_squeeze(shares, pad_rotations, *, mu, mu_t, margin, floor, alphas=None, pad=None,
                     limit="ellipse"):
    """λ of the module docstring from the pads' shares of F_o^d.

    Args:
        shares: (W⁺ F_o^d)_i, one (f, τ) per pad (k × 6), τ about the grasp
            point, in any one frame (the conditions do not depend on it).
        pad_rotations: each pad's rotation (k × 3 × 3) in the frame of the
            shares (world or object); its z column is the inward normal.
        mu: μ (> 0).
        mu_t: μ_t (m): a number, or a function of the normal force N.
        margin: c, 0 < c ≤ 1.
        floor: λ_0 ≥ 0 (N).
        alphas: α_i > 0 of the internal direction (default all 1).
        pad: the pad shape (systems/common/friction_cone.py) for the tilt
            bound, or None to leave it out.
        limit: "ellipse" checks the combined condition too; "separate" the
            tangential and torsional ones alone.

    Returns:
        SqueezeBound.
    """
    _check_coefficients(mu, mu_t, margin, floor, limit)
    shares = np.asarray(shares, dtype=float).reshape(-1, 6)
    R = np.asarray(pad_rotations, dtype=float).reshape(-1, 3, 3)
    k = len(shares)
    alphas = np.ones(k) if alphas is None else np.asarray(alphas, dtype=float)
    if R.shape[0] != k or alphas.shape != (k,) or np.any(alphas <= 0):
        raise ValueError(f"one pad rotation and one positive alpha per share: {k} shares, "
                         f"{R.shape[0]} rotations, alphas {alphas.tolist()}")
    need = np.full((4, k), -math.inf)
    N0 = np.empty(k)
    for i in range(k):
        f, tau, n = shares[i, :3], shares[i, 3:], R[i, :, 2]
        N0[i] = f @ n
        t = float(np.linalg.norm(f - N0[i] * n))
        need[0, i] = t / (margin * mu)
        need[1, i], need[2, i] = _normal_bounds(t, tau @ n, mu, mu_t, margin, limit == "ellipse")
        if pad is not None:
            tau_P = R[i].T @ tau
            need[3, i] = float(pad.cop_bound([-tau_P[1], tau_P[0]])) / margin
    bounds = (need - N0) / alphas
    by_condition = bounds.max(axis=1)
    worst = float(by_condition.max())
    if worst > floor:
        limiting = int(np.unravel_index(np.argmax(bounds), bounds.shape)[1])
        squeeze = worst
    else:
        limiting, squeeze = -1, float(floor)
    return SqueezeBound(squeeze=squeeze, tangential=float(by_condition[0]), torsional=float(by_condition[1]),
                        combined=float(by_condition[2]), tilt=float(by_condition[3]), limiting_pad=limiting)


class SqueezeRule:
    """f_int^d = λ e from F_o^d and the object's orientation (module docstring).

    Holds what the force distributor holds (the grasp points and pad frames
    in the object frame, μ, μ_t, c, λ_0) and reads nothing of any arm.

    Args:
        grasp_points: p_oci^O of each pad (k × 2 planar, k × 3 spatial).
        pad_rotations: R_OP of each pad in the object frame (k × 3 × 3), z
            the inward normal (the grasp frame's orientation); planar: in the
            3-D object frame of docs/conventions.md (the plane is x–z).
        mu, mu_t, margin, floor, alphas, pad, limit: as ``smallest_squeeze``.
        task_space: systems/common/task_space.py's PLANAR or SPATIAL.

    Raises:
        ValueError: e is not internal (W e ≠ 0) or a pad is not pressed.
    """

    def __init__(self, grasp_points, pad_rotations, *, mu, mu_t, margin, floor, alphas=None, pad=None,
                 limit="ellipse", task_space=PLANAR):
        _check_coefficients(mu, mu_t, margin, floor, limit)
        k = len(grasp_points)
        self._task_space = task_space
        self._distribute = ObjectFrameDistribution(grasp_points, task_space)
        self._R_OP = np.asarray(pad_rotations, dtype=float).reshape(k, 3, 3)
        self._alphas = np.ones(k) if alphas is None else np.asarray(alphas, dtype=float)
        self._options = {"mu": mu, "mu_t": mu_t, "margin": margin, "floor": floor,
                         "alphas": self._alphas, "pad": pad, "limit": limit}
        # e in the object frame, lifted to Drake's (τ, f) and back to the task layout.
        S = task_space.selection
        e_drake = np.zeros((k, 6))
        e_drake[:, 3:] = self._alphas[:, None] * self._R_OP[:, :, 2]
        self._e_object = e_drake @ S.T
        W = task_space.grasp_matrix([np.asarray(p, dtype=float) for p in grasp_points])
        lost = e_drake - self._e_object @ S
        residual = W @ self._e_object.ravel()
        if np.abs(residual).max() > 1e-9 * max(1.0, np.abs(W).max()) or np.abs(lost).max() > 1e-12:
            raise ValueError(
                f"the squeeze direction is not internal to this grasp (W e = {residual.round(9).tolist()}, "
                f"or a normal leaves the task space): the rule needs pads whose normals' lines meet and "
                f"balance (docs/friction_grasp.md)")
        self._S = S

    @property
    def num_pads(self):
        return len(self._R_OP)

    def __call__(self, R, F_o):
        """(SqueezeBound, f_int^d (m k, task frame), the shares W⁺ F_o^d (k × m, task frame)).

        The friction conditions do not depend on the frame they are written
        in: they are evaluated in the object frame, where the pad frames are
        fixed, so only the shares turn (the task space's wrench rotation Q).

        Args:
            R: the object's orientation (planar θ, spatial R_WO).
            F_o: F_o^d (m), task frame.
        """
        Q = self._task_space.wrench_rotation(R)
        shares = self._distribute(R, np.asarray(F_o, dtype=float))
        # Row-stacked wrenches turn into the object frame as w @ Q, then lift to Drake's (τ, f).
        lifted = (shares @ Q) @ self._S
        bound = smallest_squeeze(np.concatenate([lifted[:, 3:], lifted[:, :3]], axis=1), self._R_OP,
                                 **self._options)
        return bound, self.internal_force(R, bound.squeeze), shares

    def internal_force(self, R, squeeze):
        """f_int^d = λ e (m k, task frame) at the object orientation ``R``."""
        Q = self._task_space.wrench_rotation(R)
        return (squeeze * self._e_object @ Q.T).ravel()


# The entries of ``SqueezeSource``'s ``squeeze`` output.
SQUEEZE_ENTRIES = ("applied", "rule", "tangential", "torsional", "combined", "tilt", "limiting_pad")


class SqueezeSource(LeafSystem):
    """f_int^d of a friction grasp each tick, for the force distributor (K 17).

    .. pydrake_system::

        name: SqueezeSource
        input_ports:
        - wrench_desired
        - object.estimated_state
        output_ports:
        - internal_force
        - squeeze

    ``internal_force`` is λ e at the measured object orientation (m k, task
    frame): with ``value`` None λ is the rule's (``SqueezeRule``), else the
    fixed ``value`` (still along e, which turns with the object).
    ``squeeze`` is (λ applied, the rule's λ, its tangential, torsional,
    combined and tilt bounds, the pad that set it or −1 for the floor): the
    rule is evaluated for a fixed squeeze too, so a log shows how far the
    fixed one is from what the cones ask; a condition not checked is NaN.

    Reads F_o^d and the object state only, as the distributor does: no arm's
    signal (K's decentralization).
    """

    def __init__(self, rule, *, value=None, task_space=PLANAR):
        super().__init__()
        self._rule = rule
        self._value = None if value is None else float(value)
        self._task_space = task_space
        k = rule.num_pads
        self._F_o = self.DeclareVectorInputPort("wrench_desired", task_space.m)
        self._state = self.DeclareVectorInputPort("object.estimated_state", task_space.object_state_size)
        self._result = self.DeclareCacheEntry(
            "squeeze", ValueProducer(allocate=Value[object]().Clone, calc=self._calc),
            {self.all_input_ports_ticket()})
        self.DeclareVectorOutputPort("internal_force", BasicVector(task_space.m * k), self._internal_force,
                                     prerequisites_of_calc={self._result.ticket()})
        self.DeclareVectorOutputPort("squeeze", BasicVector(len(SQUEEZE_ENTRIES)), self._squeeze,
                                     prerequisites_of_calc={self._result.ticket()})

    def _calc(self, context, value):
        R = self._task_space.split_object_state(np.array(self._state.Eval(context))).R
        bound, f_int, _ = self._rule(R, np.array(self._F_o.Eval(context)))
        if self._value is not None:
            f_int = self._rule.internal_force(R, self._value)
        applied = bound.squeeze if self._value is None else self._value
        entries = [bound.tangential, bound.torsional, bound.combined, bound.tilt]
        report = [applied, bound.squeeze] + [x if math.isfinite(x) else math.nan for x in entries]
        value.set_value((f_int, np.array(report + [bound.limiting_pad], dtype=float)))

    def _internal_force(self, context, output):
        output.SetFromVector(self._result.Eval(context)[0])

    def _squeeze(self, context, output):
        output.SetFromVector(self._result.Eval(context)[1])
