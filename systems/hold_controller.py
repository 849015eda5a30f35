"""Baseline controller: hold the grasp still with a static force distribution.

tau = -tau_g(q) + J^T F_i^d + K_p (q_0 - q) - K_d q'

tau_g from the arm's own model (a plant of that arm alone), F_i^d the arm's
share of the object weight plus the internal force (K 17) computed once from
the start pose. No adaptation; the joint-space spring-damper about the start
only removes the neutral drift of a pure feedforward hold.
"""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class HoldController(LeafSystem):
    """.. pydrake_system::

        name: HoldController
        input_ports:
        - estimated_state
        output_ports:
        - actuation
    """

    def __init__(self, *, arm_plant, kinematics, wrench_desired, q0, stiffness, damping):
        super().__init__()
        self._plant = arm_plant
        self._plant_context = arm_plant.CreateDefaultContext()
        self._kinematics = kinematics
        self._F_d = np.asarray(wrench_desired, dtype=float).copy()
        self._q0 = np.asarray(q0, dtype=float).copy()
        self._kp = float(stiffness)
        self._kd = float(damping)
        n = arm_plant.num_positions()
        self._n = n
        self._state = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.DeclareVectorOutputPort("actuation", BasicVector(n), self._calc_actuation)

    def _calc_actuation(self, context, output):
        x = self._state.Eval(context)
        q, v = x[: self._n], x[self._n :]
        # The arm plant is this system's own model, not context state: setting
        # its positions is a scratch evaluation, like a cache.
        self._plant.SetPositions(self._plant_context, q)
        tau_g = self._plant.CalcGravityGeneralizedForces(self._plant_context)
        J = self._kinematics.jacobian(q)
        tau = -tau_g + J.T @ self._F_d + self._kp * (self._q0 - q) - self._kd * v
        output.SetFromVector(tau)
