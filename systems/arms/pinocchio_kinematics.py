"""Task-space kinematics of one 6-DOF arm's grasp frame from Pinocchio (K 8–9, K 25, K 29).

What the adaptive arm controller needs of an arm (``jacobian(q)``,
``jacobian_dot(q, v)``), for the spatial case of docs/conventions.md: the
geometric Jacobian J of the grasp frame G with ṙ_i = J q̇, ṙ_i = (v, ω)
linear first in the world frame (v the velocity of G's origin), and
J̇(q, q̇), so that r̈_ir = J q̈_r + J̇ q̇_r (K 25). Drake gives J (through
systems/common/task_space.py's ``SPATIAL.select``) but only the product J̇ q̇, not
the matrix J̇ that multiplies q̇_r ≠ q̇; Pinocchio gives the matrix.

Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian is exactly this layout in
the arm's base frame B (linear first, the frame origin's velocity, axes of
B); the world's is blockdiag(R_WB, R_WB) of it, the base being fixed.

Each instance holds one Pinocchio ``Data`` workspace: not for concurrent use
from several threads.
"""

import numpy as np
import pinocchio
from pydrake.math import RigidTransform, RotationMatrix

from coopmanip.systems.arms.ur5_model import SENSOR_BODY
from coopmanip.systems.common.linear_algebra import checked_inverse

_LWA = pinocchio.ReferenceFrame.LOCAL_WORLD_ALIGNED


class PinocchioArmKinematics:
    """Pose, Jacobian and Jacobian rate of one frame of a fixed-base arm, in the world.

    Args:
        urdf_text: the arm's URDF (e.g. ur5_model.ur5_urdf_text()).
        frame: the grasp frame's name in the URDF (a link or joint).
        X_WB: pose of the arm's base (the URDF's root link) in the world.
    """

    def __init__(self, urdf_text, *, frame=SENSOR_BODY, X_WB=None):
        self._model = pinocchio.buildModelFromXML(urdf_text)
        self._data = self._model.createData()
        if not self._model.existFrame(frame):
            raise ValueError(f"the model has no frame {frame!r}")
        self._frame = self._model.getFrameId(frame)
        self._X_WB = RigidTransform() if X_WB is None else X_WB
        R = self._X_WB.rotation().matrix()
        self._R6 = np.kron(np.eye(2), R)

    @property
    def num_velocities(self):
        return self._model.nv

    @property
    def X_WB(self):
        return self._X_WB

    def pose(self, q):
        """X_WG, the grasp frame in the world."""
        pinocchio.framesForwardKinematics(self._model, self._data, np.asarray(q, dtype=float))
        X_BG = self._data.oMf[self._frame]
        return self._X_WB @ RigidTransform(RotationMatrix(X_BG.rotation), X_BG.translation)

    def world_poses(self, q):
        """The grasp frame in the world at every configuration of q (N x n):
        positions (N, 3) and rotations (N, 3, 3)."""
        poses = [self.pose(row) for row in np.atleast_2d(np.asarray(q, dtype=float))]
        return (np.array([X.translation() for X in poses]).reshape(-1, 3),
                np.array([X.rotation().matrix() for X in poses]).reshape(-1, 3, 3))

    def jacobian(self, q):
        """J (6 × n): ṙ_i = (v, ω) of the grasp frame in the world = J q̇."""
        J_B = pinocchio.computeFrameJacobian(
            self._model, self._data, np.asarray(q, dtype=float), self._frame, _LWA)
        return self._R6 @ J_B

    def jacobian_and_derivative(self, q, v):
        """(J, J̇) at (q, q̇), from one pass (Pinocchio's Jacobians and their
        time variation are computed together)."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        pinocchio.computeJointJacobiansTimeVariation(self._model, self._data, q, v)
        pinocchio.updateFramePlacements(self._model, self._data)
        J = pinocchio.getFrameJacobian(self._model, self._data, self._frame, _LWA)
        J_dot = pinocchio.getFrameJacobianTimeVariation(self._model, self._data, self._frame, _LWA)
        return self._R6 @ J, self._R6 @ J_dot

    @staticmethod
    def inverse(J):
        """J⁻¹, refused near a singularity (``checked_inverse``)."""
        return checked_inverse(J)

    def jacobian_dot(self, q, v):
        """J̇(q, q̇) (6 × n), the time derivative of ``jacobian`` along q̇."""
        pinocchio.computeJointJacobiansTimeVariation(
            self._model, self._data, np.asarray(q, dtype=float), np.asarray(v, dtype=float))
        pinocchio.updateFramePlacements(self._model, self._data)
        return self._R6 @ pinocchio.getFrameJacobianTimeVariation(self._model, self._data, self._frame, _LWA)
