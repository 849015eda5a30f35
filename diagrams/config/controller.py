"""The controller section of the scenario (``controller``): ``type`` selects a
controller of the registry (``diagrams/controllers/registry.py``); each controller's
parameters live in the section named after it (``controller.kawasaki``, or
``controller.<name>`` for a controller a user registers) beside the shared
``control_period`` and ``internal_force``.

The sections are typed by the registry: each entry carries its configuration
dataclass and its own validation, and the loader
(``diagrams/run/scenarios.py``) reads ``controller.<name>`` into it. The
dataclasses of the shipped controllers' sections are written here, with the
lists of their allowed values (Kawasaki variants, Choi modes), so that a
``Scenario()`` made in code, without the loader, has them too
(``BUILT_IN_SECTIONS``; tests/test_registry.py checks that the registry's
entries carry the same types).

A field whose length is set by the task space says so in its metadata
(``size``: the task space's attribute, systems/common/task_space.py); the
loader's messages and the sections' checks read it.
"""

import dataclasses as dc

# Metadata of a list field with one entry per task-space direction (m) or
# per entry of the object's parameter vector sigma_o.
M_ENTRIES = {"size": "m"}
SIGMA_O_ENTRIES = {"size": "sigma_o_size"}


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


@dc.dataclass(frozen=True)
class KawasakiVariant:
    """What a variant of the Kawasaki et al. scheme adapts and uses."""

    adapt_object: bool
    adapt_arms: bool
    use_force: bool
    object_feedback: bool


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
class HoldConfig:
    # Joint damping (N m s/rad, every joint) about the start configuration.
    arm_damping: float = 0.5
    # Joint stiffness (N m/rad, every joint) about the start configuration.
    arm_stiffness: float = 5.0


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


@dc.dataclass
class ChoiScheduleConfig:
    # Joint offsets (rad) of each arm at t = 0 from its grasp configuration,
    # keyed by arm name (modes "open" and "switch": the arms start free).
    approach_offset: dict[str, list[float]] = dc.field(
        default_factory=lambda: {"arm_a": [0.25, -0.3, 0.2], "arm_b": [-0.25, 0.3, -0.2]}
    )
    # Time (s) of the minimum-jerk joint motion from the start to the grasp
    # configuration (modes "open" and "switch").
    approach_time: float = 1.0
    # Time (s) at which the grasp closes (mode "switch"): weld constraints on,
    # fixture released, closed-chain gains.
    grasp_time: float = 1.5
    # Object goal pose (x, z, theta) in m and rad (mode "switch").
    goal_pose: list[float] = dc.field(default_factory=lambda: [0.02, 0.135, 0.15], metadata=M_ENTRIES)
    # Start time (s) and duration (s) of the minimum-jerk carry to the goal.
    carry_start: float = 2.0
    carry_time: float = 1.5


# The values of ``controller.choi.mode``.
CHOI_MODES = ("closed", "open", "switch")


@dc.dataclass
class ChoiConfig:
    # "closed" (object grasped, closed-chain gains), "open" (free arms,
    # object in its fixture, off-diagonal gains zero), "switch" (free arms to
    # the grasp, grasp, carry; see `schedule`). "open" and "switch" start with
    # the grasp released (weld constraints off, the block in its fixture).
    mode: str = "closed"
    # "arm_arm" decouples the arms from each other (C 10-11), "arm_object"
    # decouples arm 1 from the object instead (C 12).
    decoupling: str = "arm_arm"
    # Diagonal joint damping of each arm, k_11 = k_22 = diag(arm_damping)
    # (N m s/rad), one per joint.
    arm_damping: list[float] = dc.field(default_factory=lambda: [0.3, 0.3, 0.3])
    # Diagonal joint stiffness g_11 = g_22 = diag(arm_stiffness) (N m/rad).
    arm_stiffness: list[float] = dc.field(default_factory=lambda: [2.0, 2.0, 2.0])
    # Object damping D_o (N s/m, N s/m, N m s/rad), a task-space damper on the
    # object pose error; object-column blocks k_i3 = J_i^T (W^+)_i D_o.
    object_damping: list[float] = dc.field(default_factory=lambda: [80.0, 80.0, 1.0], metadata=M_ENTRIES)
    # Object stiffness K_o (N/m, N/m, N m/rad) on the object pose error;
    # g_i3 = J_i^T (W^+)_i K_o. Negative entries are accepted (the analysis
    # can cross the stability boundary); they make the loop unstable.
    object_stiffness: list[float] = dc.field(default_factory=lambda: [500.0, 500.0, 5.0], metadata=M_ENTRIES)
    # Timing of the free approach, the grasp and the carry.
    schedule: ChoiScheduleConfig = dc.field(default_factory=ChoiScheduleConfig)


# The sections a ``Scenario()`` made in code starts with: those of the
# shipped controllers, as the registry's entries type them.
BUILT_IN_SECTIONS = {"hold": HoldConfig, "kawasaki": KawasakiConfig, "choi": ChoiConfig}


def built_in_sections():
    return {name: kind() for name, kind in BUILT_IN_SECTIONS.items()}


@dc.dataclass
class ControllerConfig:
    # Which controller: a name in the controller registry
    # (diagrams/controllers/registry.py): "none" (zero torque), "hold" (gravity and
    # object-weight compensation, static force distribution), "kawasaki"
    # (K), "choi" (C), or one a user registered. Its parameters are in the
    # section of the same name.
    type: str = "hold"
    # Control period (s) of the discrete controllers (the experiment's 0.5 ms).
    control_period: float = 5e-4
    # Desired internal force f_int^d (K 17) per arm, (f_x, f_z, n) keyed by
    # arm name; "all" applies to every arm not named; an arm not given has
    # none. Only its part in the null space of W acts.
    internal_force: dict[str, list[float]] = dc.field(default_factory=dict, metadata=M_ENTRIES)
    # The controllers' own sections, {name: its configuration dataclass},
    # written inline in YAML (``controller.kawasaki: {rho: 50}``) and read as
    # attributes (``scenario.controller.kawasaki.rho``). The shipped ones:
    # ``hold`` (the hold controller), ``kawasaki`` (the Kawasaki et al.
    # controllers, K 13-29), ``choi`` (Choi's decoupling controller, C 8-12,
    # systems/choi/controller.py).
    sections: dict = dc.field(default_factory=built_in_sections, metadata={"sections": True})

    def __getattr__(self, name):
        # Only called for what is not an attribute: a section, by its name.
        # (Reads __dict__ directly: copy and pickle call this on an object
        # not yet initialized.)
        sections = self.__dict__.get("sections")
        if sections is not None and not name.startswith("__") and name in sections:
            return sections[name]
        raise AttributeError(f"'controller' has no field or section '{name}'"
                             + (f" (sections: {', '.join(sections)})" if sections is not None else ""))

    def __setattr__(self, name, value):
        if name not in self.__dataclass_fields__ and name in self.__dict__.get("sections", {}):
            self.sections[name] = value
        else:
            object.__setattr__(self, name, value)
