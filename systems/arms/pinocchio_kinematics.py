"""Grasp-frame kinematics of any serial arm from its Pinocchio model, in a task space (K 8–9, K 20, K 25, K 29).

What the controllers, the station and the checks ask of an arm's kinematics
(the interface ``planar_arm.PlanarArm`` offers in closed form): the pose of
the grasp frame G in the world, ``pose(q)`` (a RigidTransform) and
``world_poses(q)`` (batches); the task pose vector ``forward(q)``; the task
Jacobian J (m × n) with ṙ_i = J q̇ in the world, ``jacobian(q)``; the matrix
J̇(q, q̇) with r̈_ir = J q̈_r + J̇ q̇_r (K 25), ``jacobian_dot`` and, in one pass,
``jacobian_and_derivative``; ``inverse(J)``; ``inverse_kinematics`` (damped
least squares); ``num_joints`` and ``position_limits``. Drake gives J (through
the task space's ``select``) but only the product J̇ q̇, not the matrix J̇ that
multiplies q̇_r ≠ q̇; Pinocchio gives the matrix.

Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian J_B is the twist
(v, ω) of G, linear first, the velocity of G's origin, in the axes of the base
frame B; in the world it is blockdiag(R_WB, R_WB) J_B, the base being fixed.
The task space's Jacobian is its selection of that twist (Drake's order is
angular first, so the halves are swapped first): J = T J_B with
T = S P blockdiag(R_WB, R_WB), P the swap and S the task space's selection.
In 3-D, S P = I and J is the world twist itself; in the plane the rows of
v_x, v_z and −ω_y.

Inverse kinematics (damped least squares, Levenberg–Marquardt form): from a
guess q, repeat

    Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e,   e = the task space's pose error of X* against X(q),

(3-D: e = (p* − p, log(R* Rᵀ)), the world-frame rotation vector, so each step
is a damped Gauss–Newton step on |e|², J mapping q̇ to that twist). The step
is clipped to ``MAX_STEP`` (norm over the joints) so that a far guess walks
instead of jumping to another branch. A revolute joint's answer is taken in
(−π, π], or a turn away where that is inside its limits and (−π, π] is not.
The limits and the conditioning are checked by the arm kind
(systems/arms/arm_kind.py ``ArmKind.solve``), for every implementation alike.

Each instance holds one Pinocchio ``Data`` workspace: not for concurrent use
from several threads.
"""

import math

import numpy as np
import pinocchio
from pydrake.math import RigidTransform, RotationMatrix

from coopmanip.systems.common.errors import KinematicsError
from coopmanip.systems.common.linear_algebra import checked_inverse
from coopmanip.systems.common.rotations import wrap_angle

_LWA = pinocchio.ReferenceFrame.LOCAL_WORLD_ALIGNED
# Pinocchio's (v, ω) to Drake's (ω, v).
_SWAP = np.kron(np.array([[0.0, 1.0], [1.0, 0.0]]), np.eye(3))
# Largest joint step (rad, norm over the joints) of one iteration.
MAX_STEP = 0.2
# Damping λ of the least-squares step (units of J: m and 1): small against
# the UR5's smallest singular value at the spatial reference start (0.197), so
# the last steps are Gauss–Newton and converge quadratically.
DAMPING = 1e-3
# |e| (m and rad together) at which the solution is taken.
TOLERANCE = 1e-12
MAX_ITERATIONS = 200


class PinocchioArmKinematics:
    """Pose, task Jacobian and its rate of one frame of a fixed-base arm, in the world (module docstring).

    Args:
        model: the arm's Pinocchio model, rooted at its base frame B
            (systems/arms/pinocchio_model.py).
        frame: the grasp frame's name in the model.
        X_WB: pose of the arm's base in the world.
        task_space: systems/common/task_space.py's PLANAR or SPATIAL.
        pose_vector: X ↦ the task space's pose vector (planar (x, z, θ),
            spatial (x, y, z, roll, pitch, yaw)), for ``forward``.
    """

    def __init__(self, model, *, frame, X_WB, task_space, pose_vector):
        self._model = model
        self._data = model.createData()
        if not model.existFrame(frame):
            raise KinematicsError(f"the model has no frame {frame!r}")
        self._frame = model.getFrameId(frame)
        self._X_WB = RigidTransform() if X_WB is None else X_WB
        self._task_space = task_space
        self._pose_vector = pose_vector
        R = self._X_WB.rotation().matrix()
        self._T = task_space.select(_SWAP) @ np.kron(np.eye(2), R)
        self._eye = np.eye(task_space.m)
        self._revolute = np.array([j.shortname().startswith("JointModelR") for j in model.joints[1:]])
        self._lower = np.array(model.lowerPositionLimit)
        self._upper = np.array(model.upperPositionLimit)

    @property
    def num_joints(self):
        return self._model.nv

    @property
    def num_velocities(self):
        return self._model.nv

    @property
    def X_WB(self):
        return self._X_WB

    @property
    def task_space(self):
        return self._task_space

    @property
    def position_limits(self):
        """(lower, upper) joint limits of the model (±inf where it has none), copies."""
        return self._lower.copy(), self._upper.copy()

    def pose(self, q):
        """X_WG, the grasp frame in the world."""
        pinocchio.framesForwardKinematics(self._model, self._data, np.asarray(q, dtype=float))
        X_BG = self._data.oMf[self._frame]
        return self._X_WB @ RigidTransform(RotationMatrix(X_BG.rotation), X_BG.translation)

    def world_poses(self, q):
        """The grasp frame in the world at every configuration of q (N × n):
        positions (N, 3) and rotations (N, 3, 3)."""
        poses = [self.pose(row) for row in np.atleast_2d(np.asarray(q, dtype=float))]
        return (np.array([X.translation() for X in poses]).reshape(-1, 3),
                np.array([X.rotation().matrix() for X in poses]).reshape(-1, 3, 3))

    def forward(self, q):
        """The task pose vector of the grasp frame; ``q`` one configuration (n) or a batch (N × n)."""
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            return self._pose_vector(self.pose(q))
        return np.array([self._pose_vector(self.pose(row)) for row in q]).reshape(len(q), -1)

    def jacobian(self, q):
        """J (m × n): ṙ_i = J q̇ in the world, the task space's twist."""
        J_B = pinocchio.computeFrameJacobian(
            self._model, self._data, np.asarray(q, dtype=float), self._frame, _LWA)
        return self._T @ J_B

    def jacobian_and_derivative(self, q, v):
        """(J, J̇) at (q, q̇), from one pass (Pinocchio's Jacobians and their
        time variation are computed together)."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        pinocchio.computeJointJacobiansTimeVariation(self._model, self._data, q, v)
        pinocchio.updateFramePlacements(self._model, self._data)
        J = pinocchio.getFrameJacobian(self._model, self._data, self._frame, _LWA)
        J_dot = pinocchio.getFrameJacobianTimeVariation(self._model, self._data, self._frame, _LWA)
        return self._T @ J, self._T @ J_dot

    def jacobian_dot(self, q, v):
        """J̇(q, q̇) (m × n), the time derivative of ``jacobian`` along q̇."""
        return self.jacobian_and_derivative(q, v)[1]

    @staticmethod
    def inverse(J):
        """J⁻¹, refused near a singularity (``checked_inverse``)."""
        return checked_inverse(J)

    def inverse_kinematics(self, X_WG, *, guess):
        """Joint positions placing the grasp frame at X_WG (module docstring).

        Args:
            X_WG: the wanted pose of the grasp frame (RigidTransform).
            guess: the joint positions to start from (selects the branch).

        Raises:
            KinematicsError: a guess of the wrong size, or no convergence (out of reach).
        """
        q = np.asarray(guess, dtype=float).copy()
        if q.shape != (self.num_joints,):
            raise KinematicsError(f"the guess needs {self.num_joints} joint positions, not {len(q)}")
        space = self._task_space
        target = space.from_drake_pose(X_WG)
        error = math.inf
        for _ in range(MAX_ITERATIONS):
            e = space.pose_error(target, space.from_drake_pose(self.pose(q)))
            error = float(np.linalg.norm(e))
            if error < TOLERANCE:
                break
            J = self.jacobian(q)
            step = J.T @ np.linalg.solve(J @ J.T + DAMPING**2 * self._eye, e)
            size = np.linalg.norm(step)
            q += step * min(1.0, MAX_STEP / size)
        else:
            raise KinematicsError(
                f"no solution from the guess {np.round(guess, 3).tolist()}: the grasp frame stays "
                f"{error:.3g} (m and rad) from the target after {MAX_ITERATIONS} steps (out of reach?)")
        return self._representative(q)

    def _representative(self, q):
        """Revolute angles in (−π, π], or one turn away where only that is inside the limits."""
        wrapped = np.where(self._revolute, wrap_angle(q), q)
        for turn in (2 * np.pi, -2 * np.pi):
            outside = (wrapped < self._lower) | (wrapped > self._upper)
            shifted = wrapped + turn
            inside = (shifted >= self._lower) & (shifted <= self._upper)
            wrapped = np.where(self._revolute & outside & inside, shifted, wrapped)
        return wrapped
