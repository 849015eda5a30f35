"""The checks of ``controller.choi``, the Choi entry's validation.

Run when Choi's scheme is the scenario's controller: two arms (C is written
for two); the arm gains one entry per joint, the object gains m and the goal
a pose, as the task space gives them (systems/common/task_space.py); the
approach offsets are checked where the mode uses them ("open", "switch"),
the goal in "switch" (the defaults are planar: a spatial "closed" needs
neither).
"""

import math

from coopmanip.diagrams.config.checks import (
    finite_positive,
    one_of,
    per_arm_map,
    require,
    task_space_length,
    vector,
)
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.config.validation import sizes
from coopmanip.diagrams.controllers.choi.config import CHOI_MODES, ChoiConfig, ChoiScheduleConfig
from coopmanip.systems.choi.controller import DECOUPLINGS

FIELD = "controller.choi"


def validate_choi(scenario, c):
    """Raises ScenarioError naming the first field of ``c`` (the scenario's
    ChoiConfig), or the arms, that Choi's scheme cannot run."""
    require(len(scenario.arms) == 2, "arms", scenario.arm_names(), "Choi's scheme is for two arms")
    task_space = task_space_of(scenario)
    joints = sizes(scenario)["n"]  # the station checks the models' joints
    for name in ("arm_damping", "arm_stiffness"):
        vector(f"{FIELD}.{name}", getattr(c, name), joints, why="(one per joint)")
    for name in ("object_damping", "object_stiffness"):
        vector(f"{FIELD}.{name}", getattr(c, name), task_space_length(ChoiConfig, name, task_space),
               why="(one per task-space direction)")
    one_of(f"{FIELD}.decoupling", c.decoupling, DECOUPLINGS)
    one_of(f"{FIELD}.mode", c.mode, CHOI_MODES)
    w = c.schedule
    if c.mode != "closed":
        per_arm_map(f"{FIELD}.schedule.approach_offset", w.approach_offset, scenario.arm_names(), joints,
                    why="(one per joint)")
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
