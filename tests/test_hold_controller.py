"""Contract of HoldController: tau = -tau_g + J^T F^d + K_p (q0 - q) - K_d v."""

import numpy as np

from coopmanip.diagrams.config.scenario import Scenario
from coopmanip.diagrams.station.arms import MakeArmPlant, arm_kind
from coopmanip.systems.arms.planar_arm import PlanarArm, link_lengths_from_plant
from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.hold.controller import HoldController


def test_contract_and_output():
    arm = Scenario().arms[0]
    plant = MakeArmPlant(arm, PLANAR)
    kin = PlanarArm(*link_lengths_from_plant(plant, plant.GetModelInstanceByName(arm.name)))
    q0 = np.array([2.0, -1.7, -0.4])
    F_d = np.array([0.3, 0.25, 0.01])
    controller = HoldController(regressor=arm_kind(arm, PLANAR).regressor, kinematics=kin,
                                wrench_desired=F_d, q0=q0,
                                stiffness=5.0, damping=0.5)
    assert controller.GetInputPort("estimated_state").size() == 6
    assert controller.GetOutputPort("actuation").size() == 3
    context = controller.CreateDefaultContext()
    q, v = q0 + [0.01, -0.02, 0.03], np.array([0.1, 0.2, -0.3])
    controller.GetInputPort("estimated_state").FixValue(context, np.concatenate([q, v]))
    tau = controller.GetOutputPort("actuation").Eval(context)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, q)
    tau_g = plant.CalcGravityGeneralizedForces(plant_context)
    expected = -tau_g + kin.jacobian(q).T @ F_d + 5.0 * (q0 - q) - 0.5 * v
    np.testing.assert_allclose(tau, expected, atol=1e-12)
