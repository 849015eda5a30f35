"""Kinematics of a planar revolute arm in the x-z plane (docs/conventions.md).

The task pose of an arm is r = (x, z, phi) of its wrist sensor frame, phi the
sum of the joint angles (joints turn about -y, counter-clockwise in the x-z
view). These closed forms are what the controllers evaluate at 2 kHz; tests
check them against Drake's own kinematics of the model file and against the
arm's Pinocchio kinematics (``link_lengths_from_plant`` reads the lengths
from the plant, so the model file stays the one source of the numbers).

``PlanarArm`` has the interface of every arm's kinematics
(systems/arms/pinocchio_kinematics.py): the arm kind (systems/arms/arm_kind.py)
injects it in place of the Pinocchio implementation for a planar arm whose
joints all turn about -y with the links along x. Its inverse kinematics is
the closed form on the arm's elbow branch (``elbow``), so it takes no guess.
"""

import dataclasses as dc
import itertools
import math

import numpy as np

from coopmanip.systems.common.errors import KinematicsError
from coopmanip.systems.common.linear_algebra import inverse_3x3
from coopmanip.systems.common.task_space import PLANAR


@dc.dataclass(frozen=True)
class PlanarArm:
    """A planar serial arm with revolute joints about -y.

    Attributes:
        base: (x, z) of joint 1 in the world.
        lengths: distances from joint j to joint j+1; the last one ends at the
            wrist sensor frame (the grasp point).
        elbow: the branch of ``inverse_kinematics`` (3 joints): "up" puts the
            elbow above the base-to-wrist line, "down" below it.
        lower, upper: joint limits (rad; None: none).
    """

    base: tuple
    lengths: tuple
    elbow: str = "up"
    lower: tuple = None
    upper: tuple = None

    @property
    def num_joints(self):
        return len(self.lengths)

    @property
    def task_space(self):
        return PLANAR

    @property
    def position_limits(self):
        """(lower, upper) joint limits (±inf where none), copies."""
        n = self.num_joints
        return (np.full(n, -np.inf) if self.lower is None else np.array(self.lower, dtype=float),
                np.full(n, np.inf) if self.upper is None else np.array(self.upper, dtype=float))

    def pose(self, q):
        """X_WG, the wrist sensor frame in the world (a RigidTransform)."""
        return PLANAR.to_drake_pose(self.forward(np.asarray(q, dtype=float)))

    def _angles(self, q):
        return np.cumsum(q, axis=-1)

    def forward(self, q):
        """Task pose r = (x, z, phi) of the wrist sensor frame.

        ``q`` may be one configuration (n) or a batch (N x n).
        """
        phi = self._angles(np.asarray(q, dtype=float))
        L = np.asarray(self.lengths)
        return np.stack([
            self.base[0] + np.cos(phi) @ L,
            self.base[1] + np.sin(phi) @ L,
            phi[..., -1],
        ], axis=-1)

    def world_poses(self, q):
        """The wrist sensor frame in the world at every configuration of q
        (N x n): positions (N, 3), (x, 0, z), and rotations (N, 3, 3), phi
        about -y."""
        r = self.forward(np.atleast_2d(np.asarray(q, dtype=float)))
        c, s = np.cos(r[:, 2]), np.sin(r[:, 2])
        R = np.zeros((len(r), 3, 3))
        R[:, 0, 0], R[:, 0, 2], R[:, 1, 1], R[:, 2, 0], R[:, 2, 2] = c, -s, 1.0, s, c
        return np.column_stack([r[:, 0], np.zeros(len(r)), r[:, 1]]), R

    def joint_positions(self, q):
        """(x, z) of every joint and of the wrist, shape (n + 1, 2)."""
        phi = self._angles(q)
        steps = np.asarray(self.lengths)[:, None] * np.column_stack([np.cos(phi), np.sin(phi)])
        return np.vstack([self.base, self.base + np.cumsum(steps, axis=0)])

    @staticmethod
    def inverse(J):
        """J^-1 in closed form, refused near a singularity (``inverse_3x3``)."""
        return inverse_3x3(J)

    def jacobian(self, q):
        """J with r' = J q' (3 x n): column j is (-(z_t - z_j), x_t - x_j, 1)."""
        return self.jacobian_and_derivative(q, [0.0] * len(self.lengths))[0]

    def jacobian_dot(self, q, v):
        """dJ/dt at (q, v) (3 x n)."""
        return self.jacobian_and_derivative(q, v)[1]

    def jacobian_and_derivative(self, q, v):
        """(J, dJ/dt) at (q, v), from one pass over the links (floats).

        Link k, at the absolute angle phi_k = q_1 + ... + q_k, spans
        l_k (cos phi_k, sin phi_k); joint j turns the links j..n between it
        and the wrist, so column j of J is (-dz_j, dx_j, 1) with (dx_j, dz_j)
        the sum of those spans. With phi_k' = q_1' + ... + q_k', a span's
        rate is l_k phi_k' (-sin phi_k, cos phi_k).

        This runs several times a control tick. For a handful of joints a
        loop over Python floats costs a fraction of the same sums done with
        numpy, whose every call on a 3-vector costs about a microsecond.
        """
        n = len(self.lengths)
        q = q.tolist() if isinstance(q, np.ndarray) else q
        v = v.tolist() if isinstance(v, np.ndarray) else v
        dx, dz, dx_dot, dz_dot = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n
        phi = phi_dot = 0.0
        for k in range(n):
            phi += q[k]
            phi_dot += v[k]
            lc, ls = self.lengths[k] * math.cos(phi), self.lengths[k] * math.sin(phi)
            dx[k], dz[k], dx_dot[k], dz_dot[k] = lc, ls, -ls * phi_dot, lc * phi_dot
        for k in range(n - 2, -1, -1):  # sums from link k to the wrist
            dx[k] += dx[k + 1]
            dz[k] += dz[k + 1]
            dx_dot[k] += dx_dot[k + 1]
            dz_dot[k] += dz_dot[k + 1]
        J = np.array([[-d for d in dz], dx, [1.0] * n])
        J_dot = np.array([[-d for d in dz_dot], dx_dot, [0.0] * n])
        return J, J_dot

    def inverse_kinematics(self, X_WG, *, guess=None):
        """Joint angles placing the wrist sensor frame at X_WG (a RigidTransform
        in the x-z plane), on the arm's elbow branch: the closed form of
        ``closed_form_inverse``; ``guess`` is not needed (the interface of
        every arm's kinematics takes it)."""
        return self.closed_form_inverse(PLANAR.from_drake_pose(X_WG), elbow=self.elbow)

    def closed_form_inverse(self, pose, *, elbow="up", min_sin_elbow=0.05):
        """Joint angles placing the wrist sensor frame at ``pose`` (3 joints).

        Args:
            pose: (x, z, phi) wanted for the wrist sensor frame.
            elbow: "up" puts the elbow above the base-to-wrist line.
            min_sin_elbow: |sin q_2| below this is refused as near-singular.

        Raises:
            KinematicsError: out of reach, or too close to the stretched or
                folded singularity.
        """
        if self.num_joints != 3:
            raise KinematicsError(f"closed-form inverse kinematics needs 3 joints, not {self.num_joints}")
        l1, l2, l3 = self.lengths
        x, z, phi = pose
        wx = x - l3 * math.cos(phi) - self.base[0]
        wz = z - l3 * math.sin(phi) - self.base[1]
        d2 = wx * wx + wz * wz
        c2 = (d2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        if abs(c2) > 1.0:
            raise KinematicsError(
                f"wrist point {math.sqrt(d2):.4f} m from the base is out of reach "
                f"({abs(l1 - l2):.4f} to {l1 + l2:.4f} m)"
            )
        s2_abs = math.sqrt(max(0.0, 1.0 - c2 * c2))
        if s2_abs < min_sin_elbow:
            raise KinematicsError(
                f"pose is {'stretched' if c2 > 0 else 'folded'} near a singularity "
                f"(|sin q2| = {s2_abs:.3f} < {min_sin_elbow})"
            )
        candidates = []
        for s2 in (s2_abs, -s2_abs):
            q2 = math.atan2(s2, c2)
            q1 = math.atan2(wz, wx) - math.atan2(l2 * s2, l1 + l2 * c2)
            q3 = phi - q1 - q2
            elbow_point = np.array([l1 * math.cos(q1), l1 * math.sin(q1)])
            # Height of the elbow over the base-to-wrist line, at the elbow's x.
            cross = wx * elbow_point[1] - wz * elbow_point[0]
            above = cross * np.sign(wx if abs(wx) > 1e-12 else 1.0) > 0
            candidates.append((above, np.array([q1, q2, _wrap(q3)])))
        for above, q in candidates:
            if above == (elbow == "up"):
                return q
        raise KinematicsError(f"no '{elbow}' elbow solution")  # pragma: no cover

    def closed_form_inverse_many(self, poses, *, elbow="up", min_sin_elbow=0.05):
        """``closed_form_inverse`` at every pose of ``poses`` (N x 3) in one
        pass of numpy (the stability grid): (Q (N x 3), ok (N)), ``ok`` False
        (and the row NaN) where the one-pose form raises. The same formulas,
        on arrays instead of Python floats: equal to it to rounding
        (tests/test_fast_paths.py)."""
        if self.num_joints != 3:
            raise KinematicsError(f"closed-form inverse kinematics needs 3 joints, not {self.num_joints}")
        l1, l2, l3 = self.lengths
        x, z, phi = np.asarray(poses, dtype=float).reshape(-1, 3).T
        wx = x - l3 * np.cos(phi) - self.base[0]
        wz = z - l3 * np.sin(phi) - self.base[1]
        c2 = (wx * wx + wz * wz - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        s2_abs = np.sqrt(np.maximum(0.0, 1.0 - c2 * c2))
        ok = (np.abs(c2) <= 1.0) & (s2_abs >= min_sin_elbow)
        side = np.sign(np.where(np.abs(wx) > 1e-12, wx, 1.0))
        Q = np.full((len(x), 3), np.nan)
        chosen = np.zeros(len(x), dtype=bool)
        for s2 in (s2_abs, -s2_abs):
            q2 = np.arctan2(s2, c2)
            q1 = np.arctan2(wz, wx) - np.arctan2(l2 * s2, l1 + l2 * c2)
            q3 = phi - q1 - q2
            above = (wx * (l1 * np.sin(q1)) - wz * (l1 * np.cos(q1))) * side > 0
            take = ok & ~chosen & (above == (elbow == "up"))
            Q[take] = np.column_stack([q1, q2, np.arctan2(np.sin(q3), np.cos(q3))])[take]
            chosen |= take
        return Q, ok & chosen


def _wrap(angle):
    return math.atan2(math.sin(angle), math.cos(angle))


def planar_pose_of(X):
    """(x, z, theta) of a RigidTransform whose rotation is about -y."""
    R = X.rotation().matrix()
    p = X.translation()
    # Rotation about -y by theta maps x to (cos, 0, sin).
    return np.array([p[0], p[2], math.atan2(R[2, 0], R[0, 0])])


def link_lengths_from_plant(plant, model_instance, *, sensor_frame="wrist_sensor"):
    """Reads the base position and link lengths of a planar arm from its plant.

    Checks the structure the closed forms assume: revolute joints about -y,
    each joint frame offset from the previous one along the link's x axis.
    """
    from pydrake.multibody.tree import RevoluteJoint

    joints = [plant.get_joint(j) for j in plant.GetJointIndices(model_instance)]
    revolute = [j for j in joints if isinstance(j, RevoluteJoint)]
    origins = [j.frame_on_parent() for j in revolute] + [plant.GetFrameByName(sensor_frame, model_instance)]
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, model_instance, np.zeros(plant.num_positions(model_instance)))
    lengths = []
    for joint in revolute:
        if not np.allclose(joint.revolute_axis(), [0, -1, 0]):
            raise KinematicsError(f"joint {joint.name()} turns about {joint.revolute_axis()}, not -y")
    world = plant.world_frame()
    points = [planar_pose_of(f.CalcPose(context, world)) for f in origins]
    base = tuple(points[0][:2])
    for a, b in itertools.pairwise(points):
        step = b[:2] - a[:2]
        if abs(step[1]) > 1e-12 or step[0] <= 0:
            raise KinematicsError("arm links must lie along +x at zero joint angles")
        lengths.append(float(step[0]))
    return base, tuple(lengths)
