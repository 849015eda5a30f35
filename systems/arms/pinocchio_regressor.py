"""The Slotine–Li regressor of a 6-DOF arm from Pinocchio (docs/kawasaki.md, K 8–9, K 25, K 29).

The symbolic derivation of systems/arms/arm_regressor.py does not scale to a
6-DOF arm (docs/drake_notes.md: one UR5 torque expression is over a million
characters and ``DecomposeLumpedParameters`` does not finish). Pinocchio gives
the joint torque regressor R(q, v, a) numerically,

    R(q, v, a) π = H(q) a + C(q, v) v + g(q),

with π the 10 standard parameters per link (m, m c_x, m c_y, m c_z, I_xx,
I_xy, I_yy, I_xz, I_yz, I_zz about the joint frame's origin, Pinocchio's
``Inertia.toDynamicParameters`` order), and the Slotine–Li form follows from
the polarization identity of docs/kawasaki.md (three calls):

    Y(q, v, v_r, a_r) π = R(q, 0, a_r) + [R(q, v + v_r, 0) − R(q, v − v_r, 0)] / 4
                        = H a_r + C(q, v) v_r + g,

C the Christoffel-consistent Coriolis matrix (Ḣ − 2C skew, K P2): the
velocity part of R is the quadratic form v ↦ C(q, v) v, and the identity
extracts its symmetric bilinear form (gravity cancels in the difference).
g = −τ_g with Drake's τ_g = ``CalcGravityGeneralizedForces``, so Y π is the
same torque as arm_regressor.ArmRegressor's H a_r + C v_r − τ_g.

The identifiable base parameters are found numerically (Gautier's method):
R stacked at random states (a fixed seed, so the result is reproducible) has
rank b < 10 n; a QR factorization with column pivoting of the stacked columns
(each scaled to unit norm, so the choice is scale-free) picks b independent
columns B, and the others regroup onto them, R_D = R_B K (least squares,
checked exact to round-off). Then R π = R_B β with the base parameters
β = π_B + K π_D. The Slotine–Li form has the same linear relations among its
columns (Y(q, v, v, a) = R(q, v, a), and Y is built from values of R), so
Y π = Y_B β too.

Reflected rotor inertias (the model's ``armature``, where Drake's actuators
have them) add one column diag(a_r) each before the reduction. Friction columns follow the base parameters, as in
arm_regressor.py: n viscous on v_r, then n Coulomb on sign(v). The true
viscous coefficients are the URDF's joint damping (Drake's plant applies it
as a force element, outside ``CalcInverseDynamics``), the true Coulomb ones
zero (Drake does not model the URDF's ``friction``).

The model must hold what the plant has at the arm: it is built from the
arm's own Drake plant (systems/arms/pinocchio_model.py), wrist sensor body and
welded parts included. The base may be rotated in the world (``R_WB``):
gravity is then expressed in the base frame.

Evaluation uses one Pinocchio ``Data`` workspace per regressor: not for
concurrent use from several threads.
"""

import numpy as np
import pinocchio

from coopmanip.systems.common.errors import RegressorDerivationError
from coopmanip.systems.common.object_model import STANDARD_GRAVITY

# Random states for the rank: q uniform on the circle, rates unit normals.
_NUM_SAMPLES = 100
_SEED = 20240611
# A unit-norm column with less than this left after projection on the kept
# ones is dependent on them. The UR5's singular values below it are ~1e-15
# and its smallest kept one 0.50 (measured: the next is 2e-15), a wide gap.
_RANK_TOLERANCE = 1e-8
# Residual sizes within this relative margin of the largest are a tie (the
# same model read by two routes differs by 1e-16 in its numbers).
_TIE = 1e-9
# Regrouping coefficients (unit-norm scaling) below this are least-squares
# round-off; zeroing them keeps the names readable.
_REGROUPING_NOISE = 1e-10
# A column this much smaller than the largest is zero up to round-off.
_ZERO_COLUMN = 1e-12
_STANDARD_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


class PinocchioArmRegressor:
    """The joint-space Slotine–Li regressor Y_q of one arm (K 9, K 25), from Pinocchio.

    Y_q(q, v, v_r, a_r) @ σ = H(q) a_r + C(q, v) v_r − τ_g(q) + D v_r + F_c sign(v)

    with σ = (β, D, F_c): β the identifiable base parameters (module
    docstring), then one viscous and one Coulomb coefficient per joint. The
    interface is that of arm_regressor.ArmRegressor.

    Args:
        model: the arm's Pinocchio model, rooted at its base frame
            (systems/arms/pinocchio_model.py, from the arm's Drake plant);
            copied, not modified. Where it has reflected rotor inertias
            (``armature``, from Drake's actuators), rotor columns diag(a_r)
            join the regressor, with these true values; its ``damping`` is
            the true viscous friction.
        R_WB: rotation of the arm's base in the world (3 × 3); gravity is
            −g e_z in the world.
    """

    def __init__(self, model, *, R_WB=None, gravity=STANDARD_GRAVITY):
        model = pinocchio.Model(model)
        n = model.nv
        if model.nq != n:
            raise RegressorDerivationError(
                f"the regressor needs q' = v; the model has {model.nq} positions and {n} velocities")
        R_WB = np.eye(3) if R_WB is None else np.asarray(R_WB, dtype=float)
        model.gravity.linear = R_WB.T @ np.array([0.0, 0.0, -float(gravity)])
        self._with_rotors = bool(np.any(np.asarray(model.armature) != 0.0))
        self._model = model
        self._data = model.createData()
        self._n = n
        self._zero = np.zeros(n)
        self._link_names = [_link_name(model, j) for j in range(1, model.njoints)]
        self._joint_names = [model.names[j] for j in range(1, model.njoints)]

        self._standard = self.standard_parameters()
        self._standard.flags.writeable = False
        stacked = np.vstack([self._full_torque_regressor(*state) for state in _random_states(n)])
        self._kept, self._regrouping = _base_columns(stacked)
        self._dropped = np.array([j for j in range(stacked.shape[1]) if j not in set(self._kept)], dtype=int)
        self._num_inertial = len(self._kept)
        p = self.num_parameters
        self._viscous_entries = np.arange(n) * (p + 1) + self._num_inertial
        self._coulomb_entries = self._viscous_entries + n
        self._true = np.concatenate([self.base_parameters(self._standard), model.damping, np.zeros(n)])
        self._true.flags.writeable = False

    @property
    def model(self):
        """The Pinocchio model (do not modify it)."""
        return self._model

    @property
    def num_velocities(self):
        """n, the number of joints."""
        return self._n

    @property
    def num_parameters(self):
        """p = number of base parameters + 2 n friction parameters."""
        return self._num_inertial + 2 * self._n

    @property
    def num_inertial_parameters(self):
        """b, the number of base parameters (the first ones of σ)."""
        return self._num_inertial

    @property
    def num_standard_parameters(self):
        """10 n standard parameters, plus n rotor inertias if modelled."""
        return 10 * self._n + (self._n if self._with_rotors else 0)

    def standard_parameters(self):
        """π: the model's 10 standard parameters per link, then its rotor inertias (if modelled)."""
        pi = [self._model.inertias[j].toDynamicParameters() for j in range(1, self._model.njoints)]
        if self._with_rotors:
            pi.append(np.array(self._model.armature))
        return np.concatenate(pi)

    def base_parameters(self, standard):
        """β = π_B + K π_D for any standard parameter vector π (module docstring)."""
        standard = np.asarray(standard, dtype=float)
        return standard[self._kept] + self._regrouping @ standard[self._dropped]

    def true_parameters(self):
        """σ of the arm as modelled: β of the URDF's inertias (sensor body
        included), its joint damping as viscous friction, zero Coulomb."""
        return self._true.copy()

    def parameter_names(self):
        """What each entry of σ means: a base parameter reads "kept + factor *
        regrouped" in the standard names (m, mc_x, …, I_zz of a link about
        its joint frame, Jr of a joint's rotor), then viscous_j, coulomb_j."""
        standard = [f"{name}_{link}" for link in self._link_names for name in _STANDARD_NAMES]
        if self._with_rotors:
            standard += [f"Jr_{joint}" for joint in self._joint_names]
        names = []
        for i, k in enumerate(self._kept):
            terms = [f"{factor:.10g} * {standard[d]}" for factor, d in zip(self._regrouping[i], self._dropped)
                     if factor]
            names.append(" + ".join([standard[k]] + terms))
        names += [f"viscous_{joint}" for joint in self._joint_names]
        names += [f"coulomb_{joint}" for joint in self._joint_names]
        return names

    def joint_regressor(self, q, v, v_r, a_r):
        """Y_q(q, v, v_r, a_r) (n × p), the joint-space form of K 25.

        Args:
            q: joint positions.
            v: actual joint velocities q' (in C(q, v) and in sign v).
            v_r: reference joint velocity q'_r.
            a_r: reference joint acceleration q''_r.

        Returns:
            Y with Y @ σ = H a_r + C(q, v) v_r − τ_g + D v_r + F_c sign(v);
            sign(0) = 0.
        """
        n, b = self._n, self._num_inertial
        v = np.asarray(v, dtype=float)
        Y = np.zeros((n, b + 2 * n))
        Y[:, :b] = self.standard_regressor(q, v, v_r, a_r).take(self._kept, axis=1)
        # np.put on precomputed flat indices: a third of the cost of
        # Y[rows, columns] = ... on this 6 x 48 array.
        np.put(Y, self._viscous_entries, v_r)
        np.put(Y, self._coulomb_entries, np.sign(v))
        return Y

    def standard_regressor(self, q, v, v_r, a_r):
        """Y(q, v, v_r, a_r) on the standard parameters π (n × 10 n [+ n]), by polarization."""
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        v_r = np.asarray(v_r, dtype=float)
        a_r = np.asarray(a_r, dtype=float)
        model, data, zero = self._model, self._data, self._zero
        Y = pinocchio.computeJointTorqueRegressor(model, data, q, v + v_r, zero)
        Y -= pinocchio.computeJointTorqueRegressor(model, data, q, v - v_r, zero)
        Y *= 0.25
        Y += pinocchio.computeJointTorqueRegressor(model, data, q, zero, a_r)
        if self._with_rotors:
            Y = np.hstack([Y, np.diag(a_r)])
        return Y

    def _full_torque_regressor(self, q, v, a):
        """R(q, v, a) on π (rotor columns diag(a))."""
        R = pinocchio.computeJointTorqueRegressor(self._model, self._data, q, v, a)
        return np.hstack([R, np.diag(a)]) if self._with_rotors else R


def _link_name(model, joint):
    """The name of the first body frame carried by a joint (its URDF child link)."""
    for frame in model.frames:
        if frame.parentJoint == joint and frame.type == pinocchio.FrameType.BODY:
            return frame.name
    return model.names[joint]


def _random_states(n):
    rng = np.random.default_rng(_SEED)
    for _ in range(_NUM_SAMPLES):
        yield rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n)


def _base_columns(stacked):
    """Kept columns B (ascending) and K with stacked[:, D] = stacked[:, B] @ K.

    QR with column pivoting (Businger–Golub, by Gram–Schmidt with
    re-orthogonalization) on unit-norm columns; it stops when no remaining
    column has more than ``_RANK_TOLERANCE`` outside the kept span. Zero
    columns are dropped and regroup onto nothing.
    """
    norms = np.linalg.norm(stacked, axis=0)
    # A parameter that moves no torque (e.g. the first link's mass) has a
    # zero column, up to round-off: it is dropped with no regrouping.
    zero = norms <= _ZERO_COLUMN * norms.max()
    norms = np.where(zero, 1.0, norms)
    unit = np.where(zero, 0.0, stacked / norms)
    # Modified Gram–Schmidt, one rank-1 update a step; the chosen column is
    # re-orthogonalized against the kept ones first ("twice is enough").
    # Everything is matrix–vector work: numpy's threaded LAPACK least squares
    # took seconds here on a loaded 2-core machine, for a 600 x 36 problem.
    residual = unit.copy()
    Q = np.zeros((unit.shape[0], 0))
    order = []
    for _ in range(unit.shape[1]):
        sizes = np.linalg.norm(residual, axis=0)
        sizes[order] = -1.0
        # Of columns left equally large (symmetric links tie exactly), the
        # first: a choice that rounding in the model's numbers cannot flip.
        j = int(np.flatnonzero(sizes >= sizes.max() * (1.0 - _TIE))[0])
        if sizes[j] <= _RANK_TOLERANCE:
            break
        r = residual[:, j] - Q @ (Q.T @ residual[:, j])
        q = r / np.linalg.norm(r)
        Q = np.column_stack([Q, q])
        order.append(j)
        residual -= np.outer(q, q @ residual)
    kept = sorted(order)
    dropped = [j for j in range(unit.shape[1]) if j not in kept]
    # unit[:, kept] = Q T with T = Qᵀ unit[:, kept] square: K = T⁻¹ Qᵀ unit[:, dropped].
    K_unit = np.linalg.solve(Q.T @ unit[:, kept], Q.T @ unit[:, dropped])
    misfit = np.abs(unit[:, kept] @ K_unit - unit[:, dropped]).max(initial=0.0)
    if misfit > 1e3 * _RANK_TOLERANCE:
        raise RegressorDerivationError(f"dependent columns do not regroup (misfit {misfit:.2e})")
    K_unit[np.abs(K_unit) < _REGROUPING_NOISE] = 0.0
    return np.array(kept, dtype=int), K_unit * norms[dropped][None, :] / norms[kept][:, None]
