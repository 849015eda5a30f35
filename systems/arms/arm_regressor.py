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

The derivation's machinery is in systems/arms/regressor_derivation.py; the
task-space map (K 9, K 25, K 29) is in the controller's own terms
(systems/kawasaki/terms.py, systems/kawasaki/planar.py).
"""


import numpy as np
from pydrake.symbolic import (
    DecomposeLumpedParameters,
    Expression,
    MakeVectorVariable,
    Polynomial,
)

from coopmanip.systems.arms import regressor_kernel
from coopmanip.systems.arms.regressor_derivation import (
    PolynomialMatrix,
    identifiable_basis,
    joint_name_per_velocity,
    links_of,
    parametrize_link,
    parametrize_rotor,
    slotine_li_torque,
)
from coopmanip.systems.common.errors import RegressorDerivationError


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
        self._links = links_of(plant)
        self._actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
        self._joint_names = joint_name_per_velocity(plant)

        sym_plant = plant.ToSymbolic()
        sym_context = sym_plant.CreateDefaultContext()
        self._link_variables = [parametrize_link(sym_plant, sym_context, link) for link in self._links]
        self._rotor_variables = [parametrize_rotor(sym_plant, sym_context, a) for a in self._actuators]
        physical = [x for link in self._link_variables for x in link.all()] + self._rotor_variables

        q = MakeVectorVariable(n, "q")
        v = MakeVectorVariable(n, "v")
        v_r = MakeVectorVariable(n, "v_r")
        a_r = MakeVectorVariable(n, "a_r")
        torque = slotine_li_torque(sym_plant, sym_context, q, v, v_r, a_r)
        W, alpha, w0 = DecomposeLumpedParameters(torque, physical)
        for i, w in enumerate(w0):
            if not w.Expand().EqualTo(Expression(0.0)):
                raise RegressorDerivationError(
                    f"torque {i} has a part no parameter multiplies ({w}): an inertia of the "
                    "model is not on a link the derivation parametrized"
                )
        self._num_lumped = len(alpha)

        lumped = PolynomialMatrix.from_expressions(W, q, np.concatenate([v, v_r, a_r]))
        degrees = [Polynomial(a, physical).TotalDegree() for a in alpha]
        kept, regrouping = identifiable_basis(lumped.column_coefficients(), degrees)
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
        self._compiled = regressor_kernel.CompiledRegressor(self._inertial.sparse(), self._num_inertial)
        self._default_parameters = self.true_parameters(plant.CreateDefaultContext())
        self._default_parameters.flags.writeable = False

    @property
    def plant(self):
        """The plant the regressor was derived from (do not modify it)."""
        return self._plant

    @property
    def compiled(self):
        """The CompiledRegressor of systems/arms/regressor_kernel.py: what the
        compiled control law (systems/kawasaki/law_kernel.py) evaluates Y_q
        from."""
        return self._compiled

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
        """Y_q(q, v, v_r, a_r) (n x p), the joint-space form of K 25, compiled
        (systems/arms/regressor_kernel.py; ``numpy_joint_regressor`` is the
        same in numpy, the form the kernel is tested against).

        Args:
            q: joint positions.
            v: actual joint velocities q' (in C(q, v) and in sign v).
            v_r: reference joint velocity q'_r.
            a_r: reference joint acceleration q''_r.

        Returns:
            Y with Y @ σ = H a_r + C(q, v) v_r − τ_g + D v_r + F_c sign(v).
            sign(0) = 0: a joint at rest gets no Coulomb column.
        """
        return regressor_kernel.joint_regressor(self._compiled, q, v, v_r, a_r)

    def numpy_joint_regressor(self, q, v, v_r, a_r):
        """``joint_regressor`` in numpy: the polynomial matrix evaluated as
        written (regressor_derivation.py ``PolynomialMatrix``)."""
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
