"""Baseline controller: hold the grasp still with a static force distribution.

tau = -tau_g(q) + J^T F_i^d + K_p (q_0 - q) - K_d q'

in either task space (m = 3 planar, m = 6 spatial; n joints): -tau_g =
Y_q(q, 0, 0, 0) sigma from the arm's own regressor and true parameters
(its arm kind's: systems/arms/arm_regressor.py for the planar arms, the same
model the Kawasaki "known" variant uses; systems/arms/pinocchio_regressor.py for
the others), J the
m x n Jacobian of the grasp frame (twist linear first, world frame) from the
arm's kinematics (its arm kind's, systems/arms/arm_kind.py), F_i^d the
arm's share of the object weight plus the internal force (K 17) computed once
from the start pose, an m-vector (f, n) in the world. No adaptation; the
joint-space spring-damper about the start only removes the neutral drift of
a pure feedforward hold.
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

    def __init__(self, *, regressor, kinematics, wrench_desired, q0, stiffness, damping):
        super().__init__()
        self._regressor = regressor
        self._sigma = regressor.true_parameters()
        self._kinematics = kinematics
        self._F_d = np.asarray(wrench_desired, dtype=float).copy()
        self._q0 = np.asarray(q0, dtype=float).copy()
        self._kp = float(stiffness)
        self._kd = float(damping)
        n = kinematics.num_joints
        self._n = n
        self._zero = np.zeros(n)
        self._state = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.DeclareVectorOutputPort("actuation", BasicVector(n), self._calc_actuation)

    def _calc_actuation(self, context, output):
        x = self._state.Eval(context)
        q, v = x[: self._n], x[self._n :]
        z = self._zero
        gravity_hold = self._regressor.joint_regressor(q, z, z, z) @ self._sigma
        J = self._kinematics.jacobian(q)
        tau = gravity_hold + J.T @ self._F_d + self._kp * (self._q0 - q) - self._kd * v
        output.SetFromVector(tau)
