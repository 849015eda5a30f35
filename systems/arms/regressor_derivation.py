"""The symbolic derivation behind ``ArmRegressor`` (systems/arms/arm_regressor.py,
docs/kawasaki.md): the arm's links and rotors parametrized on Drake's
symbolic plant, the Slotine-Li torque, its compiled polynomial form, and the
identifiable base parameters found from the lumped ones."""

from typing import NamedTuple

import numpy as np
from pydrake.multibody.tree import MultibodyForces_, SpatialInertia_, UnitInertia_
from pydrake.symbolic import Expression, ExpressionKind, MakeVectorVariable, Polynomial, Variable

from coopmanip.systems.arms.regressor_kernel import SparsePolynomial
from coopmanip.systems.common.errors import RegressorDerivationError

# A coefficient of a reduced regressor entry this much smaller than the entry's
# largest is floating-point residue of a cancellation (sin² + cos² − 1 with
# coefficients that took different rounding paths), not physics.
COEFFICIENT_RESIDUE = 1e-13
# A lumped column whose unit-norm coefficient vector leaves less than this
# outside the span of the kept columns is taken as dependent on them.
DEPENDENCE_TOLERANCE = 1e-8
# Regrouping coefficients (in unit-norm column scaling) below this are
# least-squares noise and are set to zero, which keeps the names readable.
REGROUPING_NOISE = 1e-9


class Link(NamedTuple):
    """A rigid link: the child body of a joint with degrees of freedom and
    every body welded to it (whose inertia the link's parameters include)."""

    body: object
    welded: list


def links_of(plant):
    links = []
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_velocities() == 0:
            continue
        body = joint.child_body()
        links.append(Link(body, [b for b in plant.GetBodiesWeldedTo(body) if b.index() != body.index()]))
    return links


def joint_name_per_velocity(plant):
    names = [None] * plant.num_velocities()
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        for k in range(joint.num_velocities()):
            suffix = f"_{k}" if joint.num_velocities() > 1 else ""
            names[joint.velocity_start() + k] = joint.name() + suffix
    return names


class LinkVariables(NamedTuple):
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


def parametrize_link(sym_plant, sym_context, link):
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
    return LinkVariables(m, c, G)


def parametrize_rotor(sym_plant, sym_context, actuator):
    # Drake's reflected inertia is rotor_inertia * gear_ratio²; with ratio 1
    # the variable is the reflected inertia itself, the one physical number.
    Jr = Variable(f"Jr_{actuator.joint().name()}")
    sym_actuator = sym_plant.get_joint_actuator(actuator.index())
    sym_actuator.SetGearRatio(sym_context, Expression(1.0))
    sym_actuator.SetRotorInertia(sym_context, Expression(Jr))
    return Jr


def slotine_li_torque(sym_plant, sym_context, q, v, v_r, a_r):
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


class PolynomialMatrix:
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
            polynomial = Polynomial(sin_cos_as_variables(e, trig), atoms)
            terms = {}
            for monomial, coefficient in polynomial.monomial_to_coefficient_map().items():
                exponents = [0] * len(atoms)
                for x, power in monomial.get_powers().items():
                    exponents[atom_index[x.get_id()]] = power
                terms[tuple(exponents)] = terms.get(tuple(exponents), 0.0) + coefficient.Evaluate()
            entries.append(reduce_sin_squares(terms, n))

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
        return PolynomialMatrix(
            np.shape(E), T, factor_indices(list(config_monomials)), factor_indices(list(rate_monomials))
        )

    def column_coefficients(self):
        """For a matrix (rows x cols): one coefficient vector per column
        (the columns of the returned 2-d array)."""
        rows, cols = self._shape
        return self._T.reshape(rows, cols, -1).transpose(0, 2, 1).reshape(-1, cols)

    def select_columns(self, columns):
        rows, cols = self._shape
        T = self._T.reshape(rows, cols, self._num_config_monomials, -1)[:, columns]
        return PolynomialMatrix(
            (rows, len(columns)), T.reshape(rows * len(columns), *T.shape[2:]),
            self._config_factors, self._rate_factors,
        )

    def sparse(self):
        """The entries as non-zero coefficients, for the compiled evaluation
        (systems/arms/regressor_kernel.py)."""
        return SparsePolynomial(self._T, self._num_config_monomials, self._config_factors, self._rate_factors)

    def __call__(self, q, z):
        """The entries (flattened, row-major) at q and rate variables z."""
        config = np.concatenate([np.sin(q), np.cos(q), q, _ONE])
        phi = config[self._config_factors].prod(axis=1)
        psi = np.concatenate([z, _ONE])[self._rate_factors].prod(axis=1)
        return self._T @ np.outer(phi, psi).ravel()


_ONE = np.ones(1)


def factor_indices(monomials):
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


def sin_cos_as_variables(e, trig):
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
    return function(*[sin_cos_as_variables(a, trig) if isinstance(a, Expression) else a for a in arguments])


def reduce_sin_squares(terms, n):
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
    return {k: x for k, x in reduced.items() if abs(x) > COEFFICIENT_RESIDUE * largest}


def identifiable_basis(columns, degrees):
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
        if size > DEPENDENCE_TOLERANCE:
            kept.append(j)
            basis = np.column_stack([basis, residual / size])
    kept.sort()
    dropped = [j for j in range(columns.shape[1]) if j not in kept]
    K_unit, *_ = np.linalg.lstsq(unit[:, kept], unit[:, dropped], rcond=None)
    misfit = np.abs(unit[:, kept] @ K_unit - unit[:, dropped]).max(initial=0.0)
    if misfit > 1e3 * DEPENDENCE_TOLERANCE:
        raise RegressorDerivationError(f"dependent lumped columns do not regroup (misfit {misfit:.2e})")
    K_unit[np.abs(K_unit) < REGROUPING_NOISE] = 0.0
    K = K_unit * norms[dropped][None, :] / norms[kept][:, None]
    return kept, K
