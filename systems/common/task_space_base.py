"""What the planar and the spatial task space share (systems/common/task_space.py says what a task space is)."""

from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity


class ObjectMotion(NamedTuple):
    """One object state read through its task space."""

    pose: object  # planar r (3,); spatial (p, R)
    twist: np.ndarray  # (v, ω), m entries
    R: object  # planar θ; spatial R (3 × 3)
    omega: object  # planar θ̇; spatial ω (3,)


def _coefficients(x):
    """The 6 coefficients (angular first) of a Drake spatial vector or array."""
    if isinstance(x, (SpatialVelocity, SpatialForce)):
        return x.get_coeffs()
    return np.asarray(x, dtype=float).reshape(6)


class TaskSpace:
    """What the two instances share: the Drake conversion through S, the
    grasp matrix, the state layout's checks and the batched errors."""

    name = ""
    m = 0
    pose_size = 0
    position_size = 0
    orientation_size = 0
    grasp_orientation_size = 0
    grasp_point_size = 0
    base_size = 0
    sigma_o_size = 0
    pose_names = ()
    twist_names = ()
    wrench_names = ()
    object_parameter_names = ()
    # S, m x 6: twist = S V_drake (Drake's (ω, v)), J_task = S J_drake.
    _S = np.zeros((0, 6))
    # A compiled (numba) form of ``arm_reference_motion`` that the compiled
    # law takes inside its one call (systems/kawasaki/law_kernel.py
    # ``square_step``), or None.
    arm_reference_kernel = None

    def __repr__(self):
        return f"{self.name.upper()}"

    @property
    def object_state_size(self):
        """Entries of an object state: the pose vector and the twist."""
        return self.pose_size + self.m

    @property
    def position_names(self):
        return self.pose_names[: self.position_size]

    @property
    def selection(self):
        """S (m × 6): task twist = S (ω, v) of Drake; a copy."""
        return self._S.copy()

    # --- the object-state layout --------------------------------------------

    def split_object_state(self, x):
        """The ObjectMotion of an object state in this layout.

        Raises:
            ValueError: x does not have ``object_state_size`` entries.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.object_state_size,):
            raise ValueError(f"{self}: an object state has {self.object_state_size} entries, "
                             f"not shape {x.shape}")
        return self._motion(x)

    def poses(self, states):
        """The pose vectors (…, pose_size) of object states (…, object_state_size)."""
        return np.asarray(states)[..., : self.pose_size]

    # --- many poses at once, in the world -------------------------------------

    def world_pose(self, pose_vector):
        """The RigidTransform of a pose vector."""
        p, R = self.world_positions(pose_vector), self.world_rotations(pose_vector)
        return RigidTransform(RotationMatrix(R), p)

    def frame_poses(self, pose_vectors, X_OF):
        """The world poses of a frame F fixed in the object (X_OF) at object
        pose vectors (N × pose_size): ``from_drake_pose(world_pose(r) @ X_OF)``
        of each, stacked (the planar task space does it in one pass)."""
        return [self.from_drake_pose(self.world_pose(r) @ X_OF) for r in np.asarray(pose_vectors, dtype=float)]

    def pose_errors(self, desired, actual):
        """(distance, angle) between pose vectors (N × pose_size, or one):
        |p^d − p| (m) and the rotation angle of R^d Rᵀ (rad, in [0, π])."""
        desired, actual = np.asarray(desired, dtype=float), np.asarray(actual, dtype=float)
        d = desired[..., : self.position_size] - actual[..., : self.position_size]
        return np.linalg.norm(d, axis=-1), self._angle_errors(desired, actual)

    # --- grasp ----------------------------------------------------------------

    def arm_reference_motion(self, measured, desired, desired_acceleration, p_object, rho):
        """(W_iᵀ ṙ_or, W_iᵀ r̈_or + Ẇ_iᵀ ṙ_or): the object part of K 23 and
        its rate for the grasp point ``p_object`` (object frame), with
        (ṙ_or, r̈_or) of ``object_reference_motion`` and W_i at the measured
        orientation, turning at the measured ω."""
        _, rd_or, rdd_or = self.object_reference_motion(measured, desired, desired_acceleration, rho)
        p = self.grasp_vector(measured.R, p_object)
        rd_r = self.grasp_twist(p, rd_or)
        return rd_r, self.grasp_twist(p, rdd_or) + self.grasp_twist_rate(p, measured.omega, rd_or)

    def grasp_block(self, p_oc):
        """W_i (K 4) for the grasp vector p_oc (m × m)."""
        p = np.asarray(p_oc, dtype=float)
        if p.shape != (self.grasp_point_size,):
            raise ValueError(f"{self.name}: p_oc must have {self.grasp_point_size} entries, not shape {p.shape}")
        return self._grasp_block(p)

    def grasp_matrix(self, p_ocs):
        """W = [W_1 … W_k] (K 5), m × mk."""
        return np.hstack([self.grasp_block(p) for p in p_ocs])

    def grasp_matrix_at(self, R, grasp_points):
        """W at the object orientation R, the grasp points given in the object frame."""
        return self.grasp_matrix([self.grasp_vector(R, p) for p in grasp_points])

    # --- Drake ----------------------------------------------------------------

    def select(self, J6):
        """The task Jacobian from a Drake Jacobian (6 × n, rows (ω, v), in the world)."""
        return self._S @ np.asarray(J6, dtype=float)

    def from_drake_spatial_velocity(self, V):
        """The task twist of a Drake ``SpatialVelocity`` (or its 6 coefficients), in the world."""
        return self._S @ _coefficients(V)

    def to_drake_spatial_velocity(self, twist):
        """The Drake ``SpatialVelocity`` of a task twist (planar: zero out of the plane)."""
        return SpatialVelocity(self._S.T @ np.asarray(twist, dtype=float))

    def from_drake_spatial_force(self, F):
        """The task wrench of a Drake ``SpatialForce`` (or its 6 coefficients), in the world."""
        return self._S @ _coefficients(F)

    def to_drake_spatial_force(self, wrench):
        """The Drake ``SpatialForce`` of a task wrench."""
        return SpatialForce(self._S.T @ np.asarray(wrench, dtype=float))

    # --- the object -----------------------------------------------------------

    def object_parameter_entries(self, sigma_o):
        """σ_o as named entries, for the summary."""
        return {name: float(v) for name, v in zip(self.object_parameter_names, sigma_o)}
