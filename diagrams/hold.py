"""The ``hold`` controller: every arm holds the object still at its start.

Each arm compensates its gravity and carries its share of the object's weight
plus the internal force, F_i^d of K 17 with F_o^d = g_o at the start pose
(``systems/hold_controller.py``), with a joint spring-damper about the start
(``controller.hold``).
"""

import numpy as np

from coopmanip.diagrams.controller_base import Controller
from coopmanip.diagrams.scenario import stacked_per_arm
from coopmanip.diagrams.station import arm_regressor
from coopmanip.systems.grasp import distribute_wrench, rotate_planar
from coopmanip.systems.hold_controller import HoldController


def static_wrench_distribution(scenario, gravity):
    """F_i^d holding the object still at its start pose: K 17 with F_o^d = g_o."""
    theta = scenario.object.initial_pose[2]
    p_ocs = [rotate_planar(theta, arm.grasp.position) for arm in scenario.arms]
    F_o = np.array([0.0, scenario.object.mass * gravity, 0.0])
    f_int = stacked_per_arm(scenario.controller.internal_force, scenario.arm_names(), 3)
    return distribute_wrench(F_o, p_ocs, f_int)


class Hold(Controller):
    """Gravity compensation, static force distribution, joint spring-damper."""

    def add_systems(self, builder, scenario, station, model):
        gains = scenario.controller.hold
        gravity = -model.plant.gravity_field().gravity_vector()[2]
        F_d = static_wrench_distribution(scenario, gravity)
        added = {}
        for i, arm in enumerate(scenario.arms):
            controller = builder.AddNamedSystem(
                f"{arm.name}.controller",
                HoldController(
                    regressor=arm_regressor(arm),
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
