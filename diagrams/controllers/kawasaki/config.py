"""The Kawasaki et al. controllers' section of the scenario (``controller.kawasaki``)
and the one list of their variants (K §3-§5 and the paper's force-sensorless
comparison). The registry entry (diagrams/controllers/kawasaki/wiring.py)
carries ``KawasakiConfig``; its values are checked by validation.py beside it.
"""

import dataclasses as dc

from coopmanip.diagrams.config.controller import M_ENTRIES, SIGMA_O_ENTRIES


@dc.dataclass
class RobustAdaptationConfig:
    # "none" (the paper's laws K 15, K 28), "sigma_modification"
    # (sigma^' = -Gamma (Y^T s + sigma_gain (sigma^ - sigma^(0)))) or
    # "projection" (each estimate clipped into a box after every update);
    # systems/kawasaki/robust_adaptation.py.
    type: str = "none"
    # sigma-modification gains for sigma_o = (m, I), in units of Y^T s per
    # unit of parameter: Gamma_o * object_sigma_gain is the leakage rate
    # (1/s). The mass gain biases m^ low by the factor
    # 1 / (1 + sigma_m K_o / g^2) (0.9 % for 0.3 with K_o = 3); the inertia,
    # which the circle does not excite, needs a larger one.
    object_sigma_gain: list[float] = dc.field(default_factory=lambda: [0.3, 100.0])
    # sigma-modification gain for every arm's sigma_i; Gamma_i times it is
    # the leakage rate (1/s).
    arm_sigma_gain: float = 1.0
    # Projection box of sigma_o = (m, I): lower and upper bounds (kg, kg m^2).
    object_lower: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    object_upper: list[float] = dc.field(default_factory=lambda: [1.0, 1e-4])
    # Projection box of every arm parameter: within +-arm_bound of its
    # initial estimate (the parameters' units differ: kg m^2, kg m, N m s, N m).
    arm_bound: float = 0.1


@dc.dataclass
class CompositeAdaptationConfig:
    # Slotine & Li's composite law for sigma_o (docs/identification.md): K 15
    # plus the prediction error Y_f^T R (Y_f sigma_o^ - F_f) of the filtered
    # Newton-Euler regressor and the filtered measured object wrench W F.
    # Off by default (the paper's K 15). On, the object layer reads every
    # arm's wrist wrench, which the paper's object layer does not.
    enabled: bool = False
    # Cutoff lambda (1/s) of the first-order filter of Y_f and W F.
    cutoff: float = 20.0
    # Diagonal of R, one entry per row of W F (m); empty: the scene's
    # COMPOSITE_WEIGHT (diagrams/station/{planar,spatial}_scene.py).
    weight: list[float] = dc.field(default_factory=list)


@dc.dataclass(frozen=True)
class KawasakiVariant:
    """What a variant of the Kawasaki et al. scheme adapts and uses."""

    adapt_object: bool
    adapt_arms: bool
    use_force: bool
    object_feedback: bool


# The values of ``controller.kawasaki.null_space_projector``.
NULL_SPACE_PROJECTORS = ("dynamically_consistent", "moore_penrose")

# The variants of ``controller.kawasaki.variant``: the one list of them.
KAWASAKI_VARIANTS = {
    # K §3: arm and object parameters unknown.
    "adaptive": KawasakiVariant(adapt_object=True, adapt_arms=True, use_force=True, object_feedback=True),
    # K §4: arm parameters known.
    "adaptive_object": KawasakiVariant(adapt_object=True, adapt_arms=False, use_force=True,
                                       object_feedback=True),
    # K §5 (K 40): everything known, F_o^d = Y_o sigma_o with no K_o s_o term.
    "known": KawasakiVariant(adapt_object=False, adapt_arms=False, use_force=True, object_feedback=False),
    # The paper's comparison (its ref. 15): K 23 without Omega dF + Psi eta.
    "sensorless": KawasakiVariant(adapt_object=True, adapt_arms=True, use_force=False, object_feedback=True),
}


@dc.dataclass
class KawasakiConfig:
    # Variant: "adaptive" (K §3), "adaptive_object" (K §4), "known" (K §5),
    # "sensorless" (K §3 without the force terms of K 23, the paper's ref. 15).
    variant: str = "adaptive"
    # Arm feedback gain K_i (K 26), task-space diagonal (x, z, theta).
    arm_gain: list[float] = dc.field(default_factory=lambda: [500.0, 500.0, 5.0], metadata=M_ENTRIES)
    # Reference-velocity gain rho (K 13, K 23).
    rho: float = 100.0
    # Object feedback gain K_o (K 14) on the object's sliding variable s_o,
    # diagonal (x, z, theta) in N s/m, N s/m, N m s/rad; not in the paper.
    object_gain: list[float] = dc.field(default_factory=lambda: [3.0, 3.0, 0.03], metadata=M_ENTRIES)
    # Object adaptation gain Gamma_o (K 15), diagonal for sigma_o = (m, I).
    object_adaptation_gain: list[float] = dc.field(default_factory=lambda: [0.01, 0.001],
                                                  metadata=SIGMA_O_ENTRIES)
    # Arm adaptation gain Gamma_i (K 28): every diagonal element.
    arm_adaptation_gain: float = 0.001
    # Force gain Omega_i (K 23), diagonal (x, z, theta), in (m/s)/N.
    force_gain: list[float] = dc.field(default_factory=lambda: [1e-3, 1e-3, 0.1], metadata=M_ENTRIES)
    # Force-integral gain Psi_i (K 23), diagonal, in (m/s)/(N s).
    force_integral_gain: list[float] = dc.field(default_factory=lambda: [1.0, 1.0, 10.0], metadata=M_ENTRIES)
    # Time constant (s) of the first-order filter giving dF/dt for K 23.
    force_filter_time_constant: float = 0.005
    # Initial object estimate sigma_o^(0) = (m, I) in kg and kg m^2. Empty: the
    # paper's zeros for the adaptive variants, the true values for "known".
    # Given, every variant starts from it ("known" then keeps a wrong model).
    object_initial_estimate: list[float] = dc.field(default_factory=list, metadata=SIGMA_O_ENTRIES)
    # Robust modification of the adaptation laws K 15 and K 28 (off by
    # default, as in the paper).
    robust: RobustAdaptationConfig = dc.field(default_factory=RobustAdaptationConfig)
    # Redundant arms (more joints n than the task's m; docs/redundant_arms.md,
    # systems/kawasaki/redundancy.py): q'_r = J^+ r'_ir + N nu and the torque
    # term -N_W^T K_n s_n. An arm with n = m runs K 25-29 and takes none of these.
    # Null-space damping K_n (N m s/rad) on the self-motion residual
    # s_n = N_W s_q, one entry per joint of the arm, keyed by arm name; "all"
    # applies to every redundant arm not named; none given: K_n = 0.
    null_space_damping: dict[str, list[float]] = dc.field(default_factory=dict)
    # Posture gain k_nu (1/s): nu = -k_nu grad Phi(q) pulls the self-motion to
    # the middle of the joint ranges (the arm kind's nominal posture); 0: nu = 0,
    # the plain pseudo-inverse.
    posture_gain: float = 0.0
    # delta (rad): the joint-limit barrier of Phi starts this far inside each limit.
    posture_margin: float = 0.3
    # kappa (1/rad^2): the weight of that barrier; 0: none.
    posture_barrier: float = 5.0
    # N_W of the null-space torque: "dynamically_consistent" (N-bar = I - J-bar J
    # with H of the arm's own model: no task-space acceleration, so on a rigid
    # grasp no change of the contact wrench) or "moore_penrose" (N = I - J^+ J:
    # no static task-space wrench only).
    null_space_projector: str = "dynamically_consistent"
    # Composite adaptation of sigma_o (off by default, as in the paper).
    composite: CompositeAdaptationConfig = dc.field(default_factory=CompositeAdaptationConfig)
