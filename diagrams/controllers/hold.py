"""The ``hold`` controller: every arm holds the object still at its start.

Each arm compensates its gravity and carries its share of the object's weight
plus the internal force, F_i^d of K 17 with F_o^d = g_o at the start pose
(``systems/hold/controller.py``), with a joint spring-damper about the start
(``controller.hold``). One code path for both task spaces: the task space
(systems/common/task_space.py, PLANAR or SPATIAL) gives the grasp vectors
p_oci = R_o p_oci^O and g_o, the arm's regressor its gravity and its
kinematics J (m x n), both from its arm kind (``model.arm_kinds``).
"""

import dataclasses as dc

from coopmanip.diagrams.config.checks import finite_nonnegative
from coopmanip.diagrams.config.scenario import stacked_per_arm, task_space_of
from coopmanip.diagrams.controllers.base import Controller
from coopmanip.diagrams.station.pads import squeeze_rule
from coopmanip.systems.common.grasp import distribute_wrench
from coopmanip.systems.hold.controller import HoldController


@dc.dataclass
class HoldConfig:
    # Joint damping (N m s/rad, every joint) about the start configuration.
    arm_damping: float = 0.5
    # Joint stiffness (N m/rad, every joint) about the start configuration.
    arm_stiffness: float = 5.0


def static_wrench_distribution(scenario, gravity, squeeze=None):
    """F_i^d (k x m) holding the object still at its start pose: K 17 with
    F_o^d = g_o. f_int^d is ``controller.internal_force``, or with a
    friction grasp's ``squeeze`` (a SqueezeRule, diagrams/station/pads.py)
    lambda e: ``controller.squeeze.value`` ("fixed"), or the rule's lambda for
    g_o ("rule"), once."""
    task_space = task_space_of(scenario)
    R = task_space.orientation(scenario.object.initial_pose)
    W = task_space.grasp_matrix_at(R, [arm.grasp.position for arm in scenario.arms])
    # g_o reads the mass alone of sigma_o.
    F_o = task_space.object_gravity([scenario.object.mass], gravity)
    if squeeze is None:
        f_int = stacked_per_arm(scenario.controller.internal_force, scenario.arm_names(), task_space.m)
    elif scenario.controller.squeeze.mode == "fixed":
        f_int = squeeze.internal_force(R, scenario.controller.squeeze.value)
    else:
        f_int = squeeze(R, F_o)[1]
    return distribute_wrench(W, F_o, f_int)


class Hold(Controller):
    """Gravity compensation, static force distribution, joint spring-damper."""

    config_type = HoldConfig

    def validate(self, scenario, config):
        finite_nonnegative("controller.hold.arm_damping", config.arm_damping)
        finite_nonnegative("controller.hold.arm_stiffness", config.arm_stiffness)

    def add_systems(self, builder, scenario, station, model):
        gains = scenario.controller.hold
        gravity = -model.plant.gravity_field().gravity_vector()[2]
        F_d = static_wrench_distribution(scenario, gravity, squeeze_rule(scenario, model))
        added = {}
        for i, arm in enumerate(scenario.arms):
            controller = builder.AddNamedSystem(
                f"{arm.name}.controller",
                HoldController(
                    regressor=model.arm_kinds[arm.name].regressor,
                    kinematics=model.arm_kinematics[arm.name],
                    wrench_desired=F_d[i],
                    q0=model.initial_positions[arm.name],
                    stiffness=gains.arm_stiffness,
                    damping=gains.arm_damping,
                ),
            )
            builder.Connect(station.GetOutputPort(f"{arm.name}.state_estimated"),
                            controller.GetInputPort("estimated_state"))
            builder.Connect(controller.GetOutputPort("actuation"),
                            station.GetInputPort(f"{arm.name}.actuation"))
            added[f"{arm.name}.controller"] = controller
        return added


HOLD = Hold()
