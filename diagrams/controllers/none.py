"""The ``none`` controller: zero torque on every joint (the chain falls)."""

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource

from coopmanip.diagrams.controllers.base import Controller


class NoTorque(Controller):
    """Zero torque, one source per arm."""

    def add_systems(self, builder, scenario, station, model):
        added = {}
        for arm in scenario.arms:
            n = model.plant.num_actuated_dofs(model.arm_instances[arm.name])
            zero = builder.AddNamedSystem(f"{arm.name}.controller", ConstantVectorSource(np.zeros(n)))
            builder.Connect(zero.get_output_port(), station.GetInputPort(f"{arm.name}.actuation"))
            added[f"{arm.name}.controller"] = zero
        return added


NONE = NoTorque()
