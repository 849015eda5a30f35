"""The Slotine–Li regressor of one arm, derived from its model file (docs/kawasaki.md, K 8–9, K 25, K 29).

An arm's controller needs, at 2 kHz, the joint-space regressor Y_q with

    Y_q(q, v, v_r, a_r) σ = H(q) a_r + C(q, v) v_r − τ_g(q) + D v_r + F_c sign(v),

C the Christoffel-consistent Coriolis matrix (so Ḣ − 2C is skew, K P2), D the
viscous and F_c the Coulomb joint friction, and its task-space form
Y_i = J^{-T} Y_q (K 9, K 25).

``ArmRegressor`` derives Y_q once, symbolically, from the arm's own
``MultibodyPlant`` (docs/kawasaki.md):

1. ``plant.ToSymbolic()``; in the symbolic context every *link* (the child
   body of a joint with degrees of freedom, together with the bodies welded to
   it, such as the massless wrist sensor) gets a symbolic mass m, centre of
   mass c and unit inertia G about its body origin, and every actuator a
   symbolic reflected rotor inertia Jr (set as rotor inertia with gear ratio 1).
2. The Slotine–Li torque from inverse dynamics ID(q, v, a) = H a + C v − τ_g
   (Drake's ``CalcInverseDynamics`` with no applied forces minus
   ``CalcGravityGeneralizedForces``: it excludes gravity *and* joint damping,
   checked on drake 1.51.1):

       H a_r + C(q, v) v_r − τ_g = ID(q, 0, a_r) + [ID(q, v + v_r, 0) − ID(q, v − v_r, 0)] / 4.

   The velocity part of ID is the quadratic form v ↦ C(q, v) v whose symmetric
   bilinear form is the Christoffel C(q, v) w, and the polarization identity
   above extracts exactly that form, so C is Christoffel-consistent.
3. ``pydrake.symbolic.DecomposeLumpedParameters`` factors this into
   W(q, v, v_r, a_r) α(m, c, G, Jr) with lumped parameters α.
4. The entries of W are polynomials in (sin q, cos q, v, v_r, a_r). Reduced
   modulo sin² q_j + cos² q_j = 1 (sin q_j kept to degree ≤ 1) they are in a
   normal form in which distinct monomials are linearly independent functions,
   so the columns of W are linearly dependent as functions exactly when their
   coefficient vectors are. The lumped set is rank deficient (a 3-link planar
   arm: 13 lumped parameters with rotor inertias, rank 11; without them 11,
   rank 9, as docs/drake_notes.md records): the masses of the
   distal links enter only through combinations with the first moments and
   inertias of the proximal links (the classical base-parameter regrouping of
   Gautier and Khalil). We keep a basis of columns, preferring lumped
   parameters of higher degree in (m, c, G, Jr), so the pure-mass columns are
   the ones regrouped, and fold every dropped column into the kept ones:
   W α = W_B (α_B + K α_D) with W_D = W_B K. The base parameters are
   β = α_B + K α_D.
5. The coefficient tensor of W_B is the compiled form evaluated at run time:
   the monomials of (sin q, cos q) and of (v, v_r, a_r) by gathered products,
   then one matrix-vector product (about 12 µs a call for 3 joints).

The friction columns follow the base parameters, n viscous then n Coulomb:

- viscous diag(v_r), on the reference velocity. The arm's true friction
  D v = D v_r + D s with s = v − v_r, so with Y σ̂ − K s the error equation
  stays in s, H s' + (C + D) s = Y Δσ − K s: the unmodelled part is the
  passive damping D s, which only adds −sᵀ D s to the Lyapunov derivative
  (K 35–36). The regressor stays a function of the reference, as K 25 has it.
- Coulomb diag(sign v), on the actual velocity. The friction F_c sign(v) is
  then matched exactly by Y σ. A column on sign(v_r) would be valid too: its
  residue F_c (sign v − sign v_r) is passive, since sign is monotone and so
  (v − v_r)(sign v − sign v_r) ≥ 0. The price of sign(v) is that the
  commanded torque jumps with the sign of the measured velocity: near rest,
  encoder or velocity noise flips it from sample to sample and the torque
  chatters by ±F̂_c (docs/kawasaki.md).

Drake's ``CalcInverseDynamics`` excludes joint damping (checked on drake
1.51.1; the damping is a force element, with gravity), so the "true"
parameters carry the model's damping in the viscous entries and zero Coulomb.

The task-space map (K 9, K 25, K 29) is a set of pure functions of the
kinematics at the bottom of this module.
"""

from typing import NamedTuple

import numpy as np
from pydrake.multibody.tree import MultibodyForces_, SpatialInertia_, UnitInertia_
from pydrake.symbolic import (
    DecomposeLumpedParameters,
    Expression,
    ExpressionKind,
    MakeVectorVariable,
    Polynomial,
    Variable,
)

from coopmanip.systems.errors import RegressorDerivationError

# A coefficient of a reduced regressor entry this much smaller than the entry's
# largest is floating-point residue of a cancellation (sin² + cos² − 1 with
# coefficients that took different rounding paths), not physics.
_COEFFICIENT_RESIDUE = 1e-13
# A lumped column whose unit-norm coefficient vector leaves less than this
# outside the span of the kept columns is taken as dependent on them.
_DEPENDENCE_TOLERANCE = 1e-8
# Regrouping coefficients (in unit-norm column scaling) below this are
# least-squares noise and are set to zero, which keeps the names readable.
_REGROUPING_NOISE = 1e-9


class ArmRegressor:
    """The joint-space Slotine–Li regressor Y_q of one arm (docs/kawasaki.md, K 9, K 25).

    Y_q(q, v, v_r, a_r) @ σ = H(q) a_r + C(q, v) v_r − τ_g(q) + D v_r + F_c sign(v)

    with σ = (β, D, F_c): β the identifiable base inertial parameters derived
    from the plant (see the module docstring), then one viscous coefficient
    per joint, then one Coulomb coefficient per joint. The derivation runs
    once, at construction (about 0.2 s for a 3-link arm); evaluation is
    compiled numpy.

    Args:
        plant: a finalized ``MultibodyPlant`` (double) holding one arm and
            nothing else that moves; its base welded. Its default parameters
            are the arm "as modelled" (``true_parameters``).

    Raises:
        RegressorDerivationError: the plant has a joint whose positions are not
            its velocities, or an inertia the derivation did not parametrize.
    """

    def __init__(self, plant):
        self._plant = plant
        n = plant.num_velocities()
        if plant.num_positions() != n:
            raise RegressorDerivationError(
                f"the regressor needs q' = v; the plant has {plant.num_positions()} positions "
                f"and {n} velocities"
            )
        self._num_velocities = n
        self._links = _links_of(plant)
        self._actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
        self._joint_names = _joint_name_per_velocity(plant)

        sym_plant = plant.ToSymbolic()
        sym_context = sym_plant.CreateDefaultContext()
        self._link_variables = [_parametrize_link(sym_plant, sym_context, link) for link in self._links]
        self._rotor_variables = [_parametrize_rotor(sym_plant, sym_context, a) for a in self._actuators]
        physical = [x for link in self._link_variables for x in link.all()] + self._rotor_variables

        q = MakeVectorVariable(n, "q")
        v = MakeVectorVariable(n, "v")
        v_r = MakeVectorVariable(n, "v_r")
        a_r = MakeVectorVariable(n, "a_r")
        torque = _slotine_li_torque(sym_plant, sym_context, q, v, v_r, a_r)
        W, alpha, w0 = DecomposeLumpedParameters(torque, physical)
        for i, w in enumerate(w0):
            if not w.Expand().EqualTo(Expression(0.0)):
                raise RegressorDerivationError(
                    f"torque {i} has a part no parameter multiplies ({w}): an inertia of the "
                    "model is not on a link the derivation parametrized"
                )
        self._num_lumped = len(alpha)

        lumped = _PolynomialMatrix.from_expressions(W, q, np.concatenate([v, v_r, a_r]))
        degrees = [Polynomial(a, physical).TotalDegree() for a in alpha]
        kept, regrouping = _identifiable_basis(lumped.column_coefficients(), degrees)
        dropped = [j for j in range(len(alpha)) if j not in kept]
        regrouped = [
            [(regrouping[i, d], alpha[j]) for d, j in enumerate(dropped) if regrouping[i, d]]
            for i in range(len(kept))
        ]
        self._base_parameters = [
            alpha[k] + sum(factor * a for factor, a in terms) for k, terms in zip(kept, regrouped)
        ]
        # Drake prints constants to 17 digits; the regrouping factors are
        # products of link lengths and read better short.
        self._base_parameter_names = [
            " + ".join([str(alpha[k])] + [f"{factor:.10g} * {a}" for factor, a in terms])
            for k, terms in zip(kept, regrouped)
        ]
        self._inertial = lumped.select_columns(kept)
        self._num_inertial = len(kept)
        self._default_parameters = self.true_parameters(plant.CreateDefaultContext())
        self._default_parameters.flags.writeable = False

    @property
    def plant(self):
        """The plant the regressor was derived from (do not modify it)."""
        return self._plant

    @property
    def num_velocities(self):
        """n, the number of joints."""
        return self._num_velocities

    @property
    def num_parameters(self):
        """p = number of base inertial parameters + 2 n friction parameters."""
        return self._num_inertial + 2 * self._num_velocities

    @property
    def num_inertial_parameters(self):
        """The number of base inertial parameters (the first ones of σ)."""
        return self._num_inertial

    @property
    def num_lumped_parameters(self):
        """How many lumped parameters ``DecomposeLumpedParameters`` returned
        before the reduction to the identifiable basis."""
        return self._num_lumped

    def joint_regressor(self, q, v, v_r, a_r):
        """Y_q(q, v, v_r, a_r) (n x p), the joint-space form of K 25.

        Args:
            q: joint positions.
            v: actual joint velocities q' (in C(q, v) and in sign v).
            v_r: reference joint velocity q'_r.
            a_r: reference joint acceleration q''_r.

        Returns:
            Y with Y @ σ = H a_r + C(q, v) v_r − τ_g + D v_r + F_c sign(v).
            sign(0) = 0: a joint at rest gets no Coulomb column.
        """
        n = self._num_velocities
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        v_r = np.asarray(v_r, dtype=float)
        Y = np.zeros((n, self._num_inertial + 2 * n))
        Y[:, : self._num_inertial] = self._inertial(q, np.concatenate([v, v_r, a_r])).reshape(n, -1)
        friction = Y[:, self._num_inertial :]
        friction[:, :n].flat[:: n + 1] = v_r
        friction[:, n:].flat[:: n + 1] = np.sign(v)
        return Y

    def true_parameters(self, context=None):
        """σ of the arm as modelled: β at the plant's inertias, the joints'
        damping as viscous friction, zero Coulomb friction.

        Args:
            context: a context of ``plant``; its parameters (masses, centres
                of mass, inertias, rotor inertias and gear ratios, damping)
                are used. None: the model file's.

        Returns:
            σ (p), ordered as ``parameter_names``. A link's inertia is that of
            its child body and every body welded to it, composed by
            ``MultibodyPlant.CalcSpatialInertia``.
        """
        if context is None:
            return self._default_parameters.copy()
        plant = self._plant
        values = {}
        for link, variables in zip(self._links, self._link_variables):
            values.update(variables.values_from(plant, context, link))
        for actuator, Jr in zip(self._actuators, self._rotor_variables):
            values[Jr] = actuator.calc_reflected_inertia(context)
        beta = [b.Evaluate(values) for b in self._base_parameters]
        damping = np.zeros(self._num_velocities)
        for j in plant.GetJointIndices():
            joint = plant.get_joint(j)
            if joint.num_velocities():
                start = joint.velocity_start()
                damping[start : start + joint.num_velocities()] = joint.GetDampingVector(context)
        return np.concatenate([beta, damping, np.zeros(self._num_velocities)])

    def parameter_names(self):
        """What each entry of σ means.

        Base inertial parameters are written in the symbols of the derivation,
        per link L (the link's child body plus what is welded to it) and
        joint j: m_L mass, cx_L / cz_L centre of mass in the link's body
        frame, Gyy_L unit inertia about the body frame's origin (so m_L *
        Gyy_L is the link's inertia about its joint axis when, as in our
        models, the body origin is on the axis), Jr_j the reflected rotor
        inertia (rotor inertia times gear ratio squared). A base parameter
        that regroups others reads "kept + factor * regrouped", e.g.
        "(m_link1 * cx_link1) + 0.1039 * (m_link2 + m_link3)", the factors
        products of link lengths. Friction: viscous_j (N m s/rad) and
        coulomb_j (N m).
        """
        names = list(self._base_parameter_names)
        names += [f"viscous_{name}" for name in self._joint_names]
        names += [f"coulomb_{name}" for name in self._joint_names]
        return names


# --- The derivation ---------------------------------------------------------


class _Link(NamedTuple):
    """A rigid link: the child body of a joint with degrees of freedom and
    every body welded to it (whose inertia the link's parameters include)."""

    body: object
    welded: list


def _links_of(plant):
    links = []
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_velocities() == 0:
            continue
        body = joint.child_body()
        links.append(_Link(body, [b for b in plant.GetBodiesWeldedTo(body) if b.index() != body.index()]))
    return links


def _joint_name_per_velocity(plant):
    names = [None] * plant.num_velocities()
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        for k in range(joint.num_velocities()):
            suffix = f"_{k}" if joint.num_velocities() > 1 else ""
            names[joint.velocity_start() + k] = joint.name() + suffix
    return names


class _LinkVariables(NamedTuple):
    """The symbolic inertia of one link: mass, centre of mass, unit inertia
    about the body origin (the parametrization in which the spatial inertia
    m (c, G) is polynomial, so that DecomposeLumpedParameters can factor it)."""

    m: Variable
    c: list
    G: list  # xx, yy, zz, xy, xz, yz

    def all(self):
        return [self.m, *self.c, *self.G]

    def values_from(self, plant, context, link):
        """The link's (m, c, G) in a numeric context, welded bodies included."""
        bodies = [link.body.index()] + [b.index() for b in link.welded]
        M = plant.CalcSpatialInertia(context, link.body.body_frame(), bodies)
        m = M.get_mass()
        if m == 0.0:
            # c and G are undefined for a massless link, and enter only times m.
            c, G = np.zeros(3), np.zeros(6)
        else:
            unit = M.get_unit_inertia()
            c, G = M.get_com(), np.concatenate([unit.get_moments(), unit.get_products()])
        return {self.m: m, **dict(zip(self.c, c)), **dict(zip(self.G, G))}


def _parametrize_link(sym_plant, sym_context, link):
    name = link.body.name()
    m = Variable(f"m_{name}")
    c = [Variable(f"c{axis}_{name}") for axis in "xyz"]
    G = [Variable(f"G{axes}_{name}") for axes in ("xx", "yy", "zz", "xy", "xz", "yz")]
    sym_body = sym_plant.get_body(link.body.index())
    sym_body.SetSpatialInertiaInBodyFrame(
        sym_context,
        SpatialInertia_[Expression](
            Expression(m),
            np.array([Expression(x) for x in c]),
            UnitInertia_[Expression](*[Expression(x) for x in G]),
            skip_validity_check=True,
        ),
    )
    for body in link.welded:
        # Their inertia is in the link's parameters.
        sym_plant.get_body(body.index()).SetSpatialInertiaInBodyFrame(
            sym_context, SpatialInertia_[Expression].Zero()
        )
    return _LinkVariables(m, c, G)


def _parametrize_rotor(sym_plant, sym_context, actuator):
    # Drake's reflected inertia is rotor_inertia * gear_ratio²; with ratio 1
    # the variable is the reflected inertia itself, the one physical number.
    Jr = Variable(f"Jr_{actuator.joint().name()}")
    sym_actuator = sym_plant.get_joint_actuator(actuator.index())
    sym_actuator.SetGearRatio(sym_context, Expression(1.0))
    sym_actuator.SetRotorInertia(sym_context, Expression(Jr))
    return Jr


def _slotine_li_torque(sym_plant, sym_context, q, v, v_r, a_r):
    """H a_r + C(q, v) v_r − τ_g by the polarization identity of docs/kawasaki.md."""
    sym_plant.SetPositions(sym_context, q)
    zero = np.array([Expression(0.0)] * len(q))
    no_forces = MultibodyForces_[Expression](sym_plant)

    def inverse_dynamics(velocity, acceleration):
        # ID = H a + C v − τ_g: CalcInverseDynamics applies no gravity itself.
        sym_plant.SetVelocities(sym_context, velocity)
        return sym_plant.CalcInverseDynamics(sym_context, acceleration, no_forces) - (
            sym_plant.CalcGravityGeneralizedForces(sym_context)
        )

    # numpy's object-array loops report floating-point flags that Drake's
    # symbolic arithmetic leaves behind; they mean nothing for Expressions.
    with np.errstate(invalid="ignore"):
        velocity_part = (inverse_dynamics(v + v_r, zero) - inverse_dynamics(v - v_r, zero)) / 4
        return inverse_dynamics(zero, a_r) + velocity_part


class _PolynomialMatrix:
    """A matrix whose entries are polynomials in (sin q, cos q, q) and in rate
    variables z, stored as coefficients over products of monomials:

        entry[r] = Σ_ab T[r, a, b] φ_a(sin q, cos q, q) ψ_b(z).

    Entries are kept in the normal form modulo sin² q_j + cos² q_j = 1 with
    sin q_j of degree ≤ 1, where distinct monomials are independent functions.
    A monomial is evaluated as the product of a fixed number of factors picked
    from the atoms (sin q, cos q, q, 1) or (z, 1), the 1 padding lower
    degrees: one gather and one product, much faster than numpy powers.
    """

    def __init__(self, shape, coefficients, config_factors, rate_factors):
        self._shape = shape
        self._T = np.ascontiguousarray(coefficients.reshape(coefficients.shape[0], -1))
        self._num_config_monomials = coefficients.shape[1]
        self._config_factors = config_factors
        self._rate_factors = rate_factors

    @staticmethod
    def from_expressions(E, q, z):
        n = len(q)
        s = MakeVectorVariable(n, "sin_q")
        c = MakeVectorVariable(n, "cos_q")
        trig = {qj.get_id(): (sj, cj) for qj, sj, cj in zip(q, s, c)}
        # Atom order: sin q, cos q, q, then z.
        atoms = list(s) + list(c) + list(q) + list(z)
        atom_index = {x.get_id(): i for i, x in enumerate(atoms)}
        num_config = 3 * n

        entries = []
        for e in np.asarray(E).ravel():
            polynomial = Polynomial(_sin_cos_as_variables(e, trig), atoms)
            terms = {}
            for monomial, coefficient in polynomial.monomial_to_coefficient_map().items():
                exponents = [0] * len(atoms)
                for x, power in monomial.get_powers().items():
                    exponents[atom_index[x.get_id()]] = power
                terms[tuple(exponents)] = terms.get(tuple(exponents), 0.0) + coefficient.Evaluate()
            entries.append(_reduce_sin_squares(terms, n))

        config_monomials, rate_monomials = {}, {}
        for terms in entries:
            for exponents in terms:
                config_monomials.setdefault(exponents[:num_config], len(config_monomials))
                rate_monomials.setdefault(exponents[num_config:], len(rate_monomials))
        T = np.zeros((len(entries), len(config_monomials), len(rate_monomials)))
        for r, terms in enumerate(entries):
            for exponents, coefficient in terms.items():
                a = config_monomials[exponents[:num_config]]
                b = rate_monomials[exponents[num_config:]]
                T[r, a, b] = coefficient
        return _PolynomialMatrix(
            np.shape(E), T, _factor_indices(list(config_monomials)), _factor_indices(list(rate_monomials))
        )

    def column_coefficients(self):
        """For a matrix (rows x cols): one coefficient vector per column
        (the columns of the returned 2-d array)."""
        rows, cols = self._shape
        return self._T.reshape(rows, cols, -1).transpose(0, 2, 1).reshape(-1, cols)

    def select_columns(self, columns):
        rows, cols = self._shape
        T = self._T.reshape(rows, cols, self._num_config_monomials, -1)[:, columns]
        return _PolynomialMatrix(
            (rows, len(columns)), T.reshape(rows * len(columns), *T.shape[2:]),
            self._config_factors, self._rate_factors,
        )

    def __call__(self, q, z):
        """The entries (flattened, row-major) at q and rate variables z."""
        config = np.concatenate([np.sin(q), np.cos(q), q, _ONE])
        phi = config[self._config_factors].prod(axis=1)
        psi = np.concatenate([z, _ONE])[self._rate_factors].prod(axis=1)
        return self._T @ np.outer(phi, psi).ravel()


_ONE = np.ones(1)


def _factor_indices(monomials):
    """For exponent tuples over k atoms: a (monomials x max degree) array of
    atom indices whose products are the monomials, padded with index k (the
    atom 1)."""
    num_atoms = len(monomials[0])
    degree = max(sum(e) for e in monomials)
    factors = np.full((len(monomials), max(degree, 1)), num_atoms, dtype=np.intp)
    for row, exponents in enumerate(monomials):
        picks = np.repeat(np.arange(num_atoms), exponents)
        factors[row, : len(picks)] = picks
    return factors


def _sin_cos_as_variables(e, trig):
    """e with every sin(q_j), cos(q_j) replaced by the variable standing for it."""
    kind = e.get_kind()
    if kind in (ExpressionKind.Sin, ExpressionKind.Cos):
        (argument,) = e.Unapply()[1]
        if argument.get_kind() != ExpressionKind.Var:
            raise RegressorDerivationError(f"{e}: trigonometry of something other than one joint angle")
        (x,) = argument.Unapply()[1]
        s, c = trig[x.get_id()]
        return Expression(s if kind == ExpressionKind.Sin else c)
    if kind in (ExpressionKind.Constant, ExpressionKind.Var):
        return e
    function, arguments = e.Unapply()
    return function(*[_sin_cos_as_variables(a, trig) if isinstance(a, Expression) else a for a in arguments])


def _reduce_sin_squares(terms, n):
    """Rewrites sin² q_j = 1 − cos² q_j until no sin q_j has degree > 1, and
    drops the residue of the cancellations this produces."""
    pending = dict(terms)
    reduced = {}
    while pending:
        exponents, coefficient = pending.popitem()
        j = next((j for j in range(n) if exponents[j] >= 2), None)
        if j is None:
            reduced[exponents] = reduced.get(exponents, 0.0) + coefficient
            continue
        lowered = list(exponents)
        lowered[j] -= 2
        with_cos = list(lowered)
        with_cos[n + j] += 2
        for key, value in ((tuple(lowered), coefficient), (tuple(with_cos), -coefficient)):
            if key in reduced:
                # Already reduced: add there, it needs no more rewriting.
                reduced[key] += value
            else:
                pending[key] = pending.get(key, 0.0) + value
    largest = max((abs(x) for x in reduced.values()), default=0.0)
    return {k: x for k, x in reduced.items() if abs(x) > _COEFFICIENT_RESIDUE * largest}


def _identifiable_basis(columns, degrees):
    """A basis of the columns' span, and how the others regroup onto it.

    Args:
        columns: one coefficient vector per lumped parameter (as columns).
        degrees: the degree of each lumped parameter in the physical ones;
            higher degree is kept first (the pure-mass sums are regrouped).

    Returns:
        (kept, K): kept column indices in their original order, and K with
        columns[:, dropped] = columns[:, kept] @ K, dropped the others in order.
    """
    norms = np.linalg.norm(columns, axis=0)
    if np.any(norms == 0):
        raise RegressorDerivationError("a lumped parameter has an all-zero regressor column")
    unit = columns / norms
    order = sorted(range(columns.shape[1]), key=lambda j: -degrees[j])
    basis = np.zeros((columns.shape[0], 0))
    kept = []
    for j in order:
        residual = unit[:, j] - basis @ (basis.T @ unit[:, j])
        size = np.linalg.norm(residual)
        if size > _DEPENDENCE_TOLERANCE:
            kept.append(j)
            basis = np.column_stack([basis, residual / size])
    kept.sort()
    dropped = [j for j in range(columns.shape[1]) if j not in kept]
    K_unit, *_ = np.linalg.lstsq(unit[:, kept], unit[:, dropped], rcond=None)
    misfit = np.abs(unit[:, kept] @ K_unit - unit[:, dropped]).max(initial=0.0)
    if misfit > 1e3 * _DEPENDENCE_TOLERANCE:
        raise RegressorDerivationError(f"dependent lumped columns do not regroup (misfit {misfit:.2e})")
    K_unit[np.abs(K_unit) < _REGROUPING_NOISE] = 0.0
    K = K_unit * norms[dropped][None, :] / norms[kept][:, None]
    return kept, K


# --- The task-space map (K 9, K 25, K 29) -------------------------------------


class JointReferences(NamedTuple):
    """The joint-space reference motion of a task-space reference (K 25)."""

    qd_r: np.ndarray  # q'_r = J^{-1} r'_ir
    qdd_r: np.ndarray  # q''_r = J^{-1} (r''_ir − J' q'_r)
    J: np.ndarray  # the task Jacobian at q


def task_space_references(kinematics, q, v, rd_r, rdd_r):
    """q'_r and q''_r of the task reference velocity r'_ir and acceleration
    r''_ir (K 23, K 25; docs/kawasaki.md).

    From r'_ir = J q'_r, differentiated along the actual motion:
    r''_ir = J q''_r + J'(q, q') q'_r. The arm is non-redundant (K A1): J is
    square (n x n, any n) and must be invertible.

    Args:
        kinematics: has ``jacobian(q)`` and ``jacobian_dot(q, v)`` (e.g.
            ``PlanarArm``).
        q, v: actual joint positions and velocities.
        rd_r, rdd_r: task reference velocity and acceleration.
    """
    J = np.asarray(kinematics.jacobian(q), dtype=float)
    if J.shape[0] != J.shape[1]:
        raise ValueError(f"the task Jacobian must be square (non-redundant arm, K A1); it is {J.shape}")
    qd_r = np.linalg.solve(J, rd_r)
    qdd_r = np.linalg.solve(J, np.asarray(rdd_r, dtype=float) - kinematics.jacobian_dot(q, v) @ qd_r)
    return JointReferences(qd_r, qdd_r, J)


def task_space_regressor(J, Y_q):
    """Y_i = J^{-T} Y_q (K 9, K 25; docs/kawasaki.md): with q'_r, q''_r from
    ``task_space_references``, Y_i σ = M_i r''_ir + C_i r'_ir + g_i + J^{-T}
    (friction), the task-space reference model of K 25."""
    return np.linalg.solve(np.asarray(J).T, Y_q)


def joint_torques(J, u):
    """τ_i = J^T u_i (K 29)."""
    return np.asarray(J).T @ u
