"""Grasp-frame kinematics of a 6-DOF arm and its inverse kinematics (spatial case, K 8, K 20).

``SpatialArm`` is ``PinocchioArmKinematics`` (the pose, the 6 × n geometric
Jacobian J with ṙ_i = (v, ω) = J q̇ in the world, linear first, and J̇) plus
what the station, the hold controller and the grasp checks ask of an arm's
kinematics, the interface ``planar_arm.PlanarArm`` offers in the plane:
``num_joints``, ``forward(q)`` (task poses, one or a batch), ``jacobian``,
``jacobian_dot`` and ``inverse_kinematics``.

A spatial task pose as a vector is (x, y, z, roll, pitch, yaw): the position
and Drake's roll-pitch-yaw angles (R = R_z(yaw) R_y(pitch) R_x(roll)), the
layout of the spatial ``object.state_estimated`` (diagrams/station/station.py).
Errors are taken on rotation matrices, never on the angles.

Inverse kinematics (damped least squares, Levenberg–Marquardt form): from a
guess q, repeat

    Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e,   e = (p* − p, log(R* Rᵀ)),

e the pose error of systems/common/task_space.py (world frame, the rotation vector
of R* Rᵀ) and J the world-frame Jacobian that maps q̇ to that same twist, so
each step is a damped Gauss–Newton step on |e|². The step is clipped to
``MAX_STEP`` rad so that a far guess walks instead of jumping to another
branch. The answer is wrapped into (−π, π] per joint, checked against the
joint limits and the conditioning of J there.
"""

import math

import numpy as np

from coopmanip.systems.arms import ur5_model
from coopmanip.systems.arms.pinocchio_kinematics import PinocchioArmKinematics
from coopmanip.systems.common.errors import KinematicsError
from coopmanip.systems.common.rotations import pose_vector, wrap_angle
from coopmanip.systems.common.task_space import SPATIAL

# The scenario's URL of the one spatial arm model (diagrams/config/scenario.py).
UR5_MODEL_URL = f"package://{ur5_model.PACKAGE_NAME}/{ur5_model.UR5_URDF}"
# Elbow up (docs/scenarios.md, spatial reference scenario): shoulder lift
# -1 rad raises the upper arm, elbow 1.5 rad bends the forearm down, wrist 1
# -0.5 and wrist 2 pi/2 turn the tool z axis horizontal, sideways from the
# arm: at the reference start it converges in 9 steps to the grasp.
UR5_ELBOW_UP_GUESS = (0.0, -1.0, 1.5, -0.5, math.pi / 2, 0.0)
# Largest joint step (rad, norm over the joints) of one iteration.
MAX_STEP = 0.2
# Damping λ of the least-squares step (units of J: m and 1): small against
# the UR5's smallest singular value at the reference start (0.197), so the
# last steps are Gauss-Newton and converge quadratically.
DAMPING = 1e-3
# |e| (m and rad together) at which the solution is taken.
TOLERANCE = 1e-12
MAX_ITERATIONS = 200


class SpatialArm(PinocchioArmKinematics):
    """A fixed-base 6-DOF arm's grasp frame (module docstring).

    Args:
        urdf_text: the arm's URDF (ur5_model.ur5_urdf_text()).
        X_WB: pose of the arm's base in the world.
        lower, upper: joint position limits (n each), or None for none.
        frame: the grasp frame's name in the URDF.
    """

    def __init__(self, urdf_text, *, X_WB=None, lower=None, upper=None, frame=ur5_model.SENSOR_BODY):
        super().__init__(urdf_text, frame=frame, X_WB=X_WB)
        n = self.num_velocities
        self._lower = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=float)
        self._upper = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float)

    @property
    def num_joints(self):
        return self.num_velocities

    @property
    def position_limits(self):
        """(lower, upper) joint limits, copies."""
        return self._lower.copy(), self._upper.copy()

    def forward(self, q):
        """Task pose (x, y, z, roll, pitch, yaw) of the grasp frame; ``q`` one
        configuration (n) or a batch (N × n)."""
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            return pose_vector(self.pose(q))
        return np.array([pose_vector(self.pose(row)) for row in q]).reshape(len(q), 6)

    def inverse_kinematics(self, X_WG, *, guess, min_singular_value=0.0):
        """Joint angles placing the grasp frame at X_WG (module docstring).

        Args:
            X_WG: the wanted pose of the grasp frame (RigidTransform).
            guess: the joint positions to start from (selects the branch).
            min_singular_value: refuse a solution where the smallest singular
                value of J is below this.

        Returns:
            q (n), each angle in (−π, π].

        Raises:
            KinematicsError: no convergence (out of reach), a joint past its
                limit, or a near-singular solution.
        """
        q = np.asarray(guess, dtype=float).copy()
        if q.shape != (self.num_joints,):
            raise KinematicsError(f"the guess needs {self.num_joints} joint angles, not {q.shape}")
        eye = np.eye(6)
        error = math.inf
        for _ in range(MAX_ITERATIONS):
            e = SPATIAL.pose_error(X_WG, self.pose(q))
            error = float(np.linalg.norm(e))
            if error < TOLERANCE:
                break
            J = self.jacobian(q)
            step = J.T @ np.linalg.solve(J @ J.T + DAMPING**2 * eye, e)
            size = np.linalg.norm(step)
            q += step * min(1.0, MAX_STEP / size)
        else:
            raise KinematicsError(
                f"no solution from the guess {np.round(guess, 3).tolist()}: the grasp frame stays "
                f"{error:.3g} (m and rad) from the target after {MAX_ITERATIONS} steps (out of reach?)")
        q = wrap_angle(q)
        outside = np.flatnonzero((q < self._lower) | (q > self._upper))
        if len(outside):
            j = int(outside[0])
            raise KinematicsError(f"joint {j + 1} at {q[j]:.4f} rad is past its limits "
                                  f"[{self._lower[j]:.4f}, {self._upper[j]:.4f}]")
        singular = np.linalg.svd(self.jacobian(q), compute_uv=False)
        if singular[-1] < min_singular_value:
            raise KinematicsError(
                f"the solution is near-singular (smallest singular value of J {singular[-1]:.4f} < "
                f"{min_singular_value}, condition number {singular[0] / singular[-1]:.3g})")
        return q
