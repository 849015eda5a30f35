"""The checks of ``controller.kawasaki``, the Kawasaki entry's validation.

Run when Kawasaki is the scenario's controller, with the lengths of its task
space (systems/common/task_space.py): every gain diagonal has m entries
(K_i, K_o, Omega_i, Psi_i), Gamma_o and sigma_o^(0) one per entry of sigma_o
(2 planar, 7 spatial), as the fields' metadata says
(diagrams/config/controller.py). The robust modification is sized for the
planar sigma_o = (m, I): off in 3-D. The redundant arms' null-space
damping has one entry per joint of its arm, which the loader does not know:
its lengths are checked when the controllers are wired (wiring.py,
``self_motion_gains``).
"""

from coopmanip.diagrams.config.checks import (
    finite_nonnegative,
    finite_positive,
    one_of,
    per_arm_map,
    require,
    task_space_length,
    vector,
)
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.controllers.kawasaki.config import (
    KAWASAKI_VARIANTS,
    NULL_SPACE_PROJECTORS,
    KawasakiConfig,
)
from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.kawasaki.robust_adaptation import NONE as NO_ROBUST_ADAPTATION
from coopmanip.systems.kawasaki.robust_adaptation import TYPES as ROBUST_ADAPTATION_TYPES

FIELD = "controller.kawasaki"
# The gain diagonals, each > 0 entry by entry.
_GAINS = ("arm_gain", "object_gain", "object_adaptation_gain", "force_gain", "force_integral_gain")
# The planar sigma_o = (m, I) the robust modification's bounds are sized for.
_ROBUST_SIZE = PLANAR.sigma_o_size


def validate_robust(r, field=f"{FIELD}.robust"):
    """``controller.kawasaki.robust``."""
    one_of(f"{field}.type", r.type, ROBUST_ADAPTATION_TYPES)
    vector(f"{field}.object_sigma_gain", r.object_sigma_gain, _ROBUST_SIZE, nonnegative=True)
    finite_nonnegative(f"{field}.arm_sigma_gain", r.arm_sigma_gain)
    vector(f"{field}.object_lower", r.object_lower, _ROBUST_SIZE)
    vector(f"{field}.object_upper", r.object_upper, _ROBUST_SIZE)
    require(all(lo <= up for lo, up in zip(r.object_lower, r.object_upper)), f"{field}.object_upper",
            r.object_upper, f"must be >= object_lower {r.object_lower}")
    finite_positive(f"{field}.arm_bound", r.arm_bound)


def validate_kawasaki(scenario, k):
    """Raises ScenarioError naming the first field of ``k`` (the scenario's
    KawasakiConfig) that cannot run in the scenario's task space."""
    task_space = task_space_of(scenario)
    what = f"in the {task_space.name} task space"
    one_of(f"{FIELD}.variant", k.variant, KAWASAKI_VARIANTS)
    for name in _GAINS:
        vector(f"{FIELD}.{name}", getattr(k, name), task_space_length(KawasakiConfig, name, task_space),
               positive=True, why=what)
    finite_positive(f"{FIELD}.rho", k.rho)
    finite_positive(f"{FIELD}.arm_adaptation_gain", k.arm_adaptation_gain)
    finite_positive(f"{FIELD}.force_filter_time_constant", k.force_filter_time_constant)
    if k.object_initial_estimate:
        vector(f"{FIELD}.object_initial_estimate", k.object_initial_estimate,
               task_space_length(KawasakiConfig, "object_initial_estimate", task_space), nonnegative=True,
               why=what)
    require(k.robust.type == NO_ROBUST_ADAPTATION or task_space.sigma_o_size == _ROBUST_SIZE,
            f"{FIELD}.robust.type", k.robust.type,
            f"must be '{NO_ROBUST_ADAPTATION}' {what} (its bounds are those of the planar sigma_o)")
    validate_robust(k.robust)
    per_arm_map(f"{FIELD}.null_space_damping", k.null_space_damping, scenario.arm_names(), None, nonnegative=True)
    finite_nonnegative(f"{FIELD}.posture_gain", k.posture_gain)
    finite_positive(f"{FIELD}.posture_margin", k.posture_margin)
    finite_nonnegative(f"{FIELD}.posture_barrier", k.posture_barrier)
    one_of(f"{FIELD}.null_space_projector", k.null_space_projector, NULL_SPACE_PROJECTORS)
    c = k.composite
    if c.enabled:
        require(KAWASAKI_VARIANTS[k.variant].adapt_object, f"{FIELD}.composite.enabled", c.enabled,
                f"needs a variant that adapts sigma_o, not '{k.variant}'")
        finite_positive(f"{FIELD}.composite.cutoff", c.cutoff)
        require(c.cutoff * scenario.controller.control_period <= 1.0, f"{FIELD}.composite.cutoff", c.cutoff,
                "times controller.control_period must be at most 1 (the discrete filter's step)")
        # The pose check gives every arm its own object layer on its own
        # checked pose; the composite law would make each read every arm's wrench.
        require(not scenario.faults.detection.pose_check, f"{FIELD}.composite.enabled", c.enabled,
                "cannot run with faults.detection.pose_check (each arm's own object layer reads no other arm)")
    if c.weight:
        vector(f"{FIELD}.composite.weight", c.weight, task_space.m, nonnegative=True, why=what)
