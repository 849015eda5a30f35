"""The checks of ``controller.choi``, the Choi entry's validation.

Run when Choi's scheme is the scenario's controller: two arms (C is written
for two); the object gains m entries and the goal a pose, as the task space
gives them (systems/common/task_space.py); the arm gains and the approach
offsets lists of finite numbers, their length one per joint checked when the
station is built and the arms' models say how many joints they have
(``ChoiGains.check_chain``; a redundant arm has more than m); the approach
offsets are checked where the mode uses them ("open", "switch"), the goal in
"switch" (the defaults are planar: a spatial "closed" needs neither).
"""

import math

from coopmanip.diagrams.config.checks import (
    finite_positive,
    one_of,
    require,
    task_space_length,
    vector,
)
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.config.validation import EVERY_ARM
from coopmanip.diagrams.controllers.choi.config import CHOI_MODES, ChoiConfig, ChoiScheduleConfig
from coopmanip.systems.choi.controller import DECOUPLINGS

FIELD = "controller.choi"


def validate_choi(scenario, c):
    """Raises ScenarioError naming the first field of ``c`` (the scenario's
    ChoiConfig), or the arms, that Choi's scheme cannot run."""
    require(len(scenario.arms) == 2, "arms", scenario.arm_names(), "Choi's scheme is for two arms")
    task_space = task_space_of(scenario)
    for name in ("arm_damping", "arm_stiffness", "self_motion_damping", "self_motion_stiffness"):
        _joint_gains(f"{FIELD}.{name}", getattr(c, name))
    for name in ("object_damping", "object_stiffness"):
        vector(f"{FIELD}.{name}", getattr(c, name), task_space_length(ChoiConfig, name, task_space),
               why="(one per task-space direction)")
    one_of(f"{FIELD}.decoupling", c.decoupling, DECOUPLINGS)
    one_of(f"{FIELD}.mode", c.mode, CHOI_MODES)
    w = c.schedule
    if c.mode != "closed":
        for key, value in w.approach_offset.items():
            require(key == EVERY_ARM or key in scenario.arm_names(), f"{FIELD}.schedule.approach_offset.{key}",
                    value, f"is not an arm (arms: {', '.join(scenario.arm_names())}; '{EVERY_ARM}' for every "
                    "arm not named)")
            _joint_gains(f"{FIELD}.schedule.approach_offset.{key}", value, empty=False)
    finite_positive(f"{FIELD}.schedule.approach_time", w.approach_time)
    finite_positive(f"{FIELD}.schedule.grasp_time", w.grasp_time)
    require(w.grasp_time >= w.approach_time, f"{FIELD}.schedule.grasp_time", w.grasp_time,
            "must not come before the approach ends (schedule.approach_time)")
    if c.mode == "switch":
        vector(f"{FIELD}.schedule.goal_pose", w.goal_pose,
               task_space_length(ChoiScheduleConfig, "goal_pose", task_space), why="(a pose)")
    require(math.isfinite(w.carry_start) and w.carry_start >= w.grasp_time, f"{FIELD}.schedule.carry_start", w.carry_start,
            "must be >= schedule.grasp_time")
    finite_positive(f"{FIELD}.schedule.carry_time", w.carry_time)


def _joint_gains(field, value, *, empty=True):
    """A list of finite numbers, one per joint (how many: the arm's model)."""
    require(isinstance(value, (list, tuple)), field, value, "must be a list (one entry per joint)")
    require(empty or len(value) >= 1, field, value, "must have one entry per joint")
    require(all(isinstance(v, (int, float)) and math.isfinite(v) for v in value), field, value,
            "entries must be finite numbers")
