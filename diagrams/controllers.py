"""Wires the scenario's controller between the station's ports.

Every arm controller is connected to its own arm's ports only (the
decentralization of K §3; ``tests/test_decentralization.py`` walks the wiring).
"""

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource

from coopmanip.systems.arm_regressor import ArmRegressor
from coopmanip.systems.grasp import distribute_wrench, rotate_planar
from coopmanip.systems.hold_controller import HoldController


def static_wrench_distribution(scenario, gravity):
    """F_i^d holding the object still at its start pose: K 17 with F_o^d = g_o."""
    theta = scenario.object.initial_pose[2]
    p_ocs = [rotate_planar(theta, arm.grasp.position) for arm in scenario.arms]
    F_o = np.array([0.0, scenario.object.mass * gravity, 0.0])
    return distribute_wrench(F_o, p_ocs, scenario.controller.internal_force or None)


def AddControllers(builder, scenario, station, model):
    """Adds the scenario's controllers; returns {name: system} of what it added."""
    c = scenario.controller
    added = {}
    if c.type == "none":
        for arm in scenario.arms:
            n = model.plant.num_actuated_dofs(model.arm_instances[arm.name])
            zero = builder.AddNamedSystem(f"{arm.name}.controller", ConstantVectorSource(np.zeros(n)))
            builder.Connect(zero.get_output_port(), station.GetInputPort(f"{arm.name}.actuation"))
            added[f"{arm.name}.controller"] = zero
    elif c.type == "hold":
        gravity = -model.plant.gravity_field().gravity_vector()[2]
        F_d = static_wrench_distribution(scenario, gravity)
        for i, arm in enumerate(scenario.arms):
            controller = builder.AddNamedSystem(
                f"{arm.name}.controller",
                HoldController(
                    regressor=ArmRegressor.from_arm_config(arm),
                    kinematics=model.arm_kinematics[arm.name],
                    wrench_desired=F_d[i],
                    q0=model.initial_positions[arm.name],
                    stiffness=c.hold_stiffness,
                    damping=c.hold_damping,
                ),
            )
            builder.Connect(station.GetOutputPort(f"{arm.name}.state_estimated"),
                            controller.GetInputPort("estimated_state"))
            builder.Connect(controller.GetOutputPort("actuation"),
                            station.GetInputPort(f"{arm.name}.actuation"))
            added[f"{arm.name}.controller"] = controller
    elif c.type == "kawasaki":
        from coopmanip.diagrams.kawasaki import AddKawasakiControllers

        added.update(AddKawasakiControllers(builder, scenario, station, model))
    elif c.type == "choi":
        from coopmanip.diagrams.choi import AddChoiController

        added.update(AddChoiController(builder, scenario, station, model))
    else:  # pragma: no cover - validate() admits only known types
        raise NotImplementedError(c.type)
    return added
