"""Choi's controller's section of the scenario (``controller.choi``) and the one
list of its modes. The registry entry (diagrams/controllers/choi/wiring.py)
carries ``ChoiConfig``; its values are checked by validation.py beside it.
"""

import dataclasses as dc

from coopmanip.diagrams.config.controller import M_ENTRIES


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
    # Self-motion damping and stiffness k_s of redundant arms (n > m), one per
    # joint: N^T diag(k_s) N on each arm's self-motion, N = I - J^+ J
    # (docs/redundant_arms.md). Empty: none (zero). Arms with n = m have no
    # self-motion: these must be empty (checked when the station is built).
    self_motion_damping: list[float] = dc.field(default_factory=list)
    self_motion_stiffness: list[float] = dc.field(default_factory=list)
    # Object damping D_o (N s/m, N s/m, N m s/rad), a task-space damper on the
    # object pose error; object-column blocks k_i3 = J_i^T (W^+)_i D_o.
    object_damping: list[float] = dc.field(default_factory=lambda: [80.0, 80.0, 1.0], metadata=M_ENTRIES)
    # Object stiffness K_o (N/m, N/m, N m/rad) on the object pose error;
    # g_i3 = J_i^T (W^+)_i K_o. Negative entries are accepted (the analysis
    # can cross the stability boundary); they make the loop unstable.
    object_stiffness: list[float] = dc.field(default_factory=lambda: [500.0, 500.0, 5.0], metadata=M_ENTRIES)
    # Timing of the free approach, the grasp and the carry.
    schedule: ChoiScheduleConfig = dc.field(default_factory=ChoiScheduleConfig)
