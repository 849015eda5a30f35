"""A fixed-base arm of revolute joints as a product of exponentials, for any scalar (C 3-4, K 20).

What Choi's chain needs of a spatial arm (systems/choi/arm_chains.py), written
once for float, AutoDiffXd (numpy ``object`` arrays: the controller is
converted for Drake's ``Linearize``) and stacks of configurations (leading
axes: the stability analysis evaluates grids in one pass). Pinocchio, which
the station's ``SpatialArm`` uses, is float only; so the arm is taken as a
product of exponentials (Brockett), read once from the station's own
kinematics object:

    X_WG(q) = exp(xi_1 q_1) ... exp(xi_n q_n) X_WG(0),

xi_j the unit twist of revolute joint j at q = 0: its world axis a_j and a
point o_j on it, read from the geometric Jacobian at q = 0 (column j is
(a_j x (p_G - o_j), a_j), linear first). At q, joint j's axis and point are
those of q = 0 moved by the first j - 1 exponentials, and

    J_j = (a_j x (p - o_j), a_j),
    J'_j = (a_j' x (p - o_j) + a_j x (p' - o_j'), a_j'),

with a_j' = w_{j-1} x a_j, o_j' = w_{j-1} x o_j - sum_{k<j} (a_k x o_k) q_k',
p' = w_n x p - sum_k (a_k x o_k) q_k' and w_j = sum_{k<=j} a_k q_k' (the
angular velocity of link j). Any number of joints (a redundant arm's too).
tests/test_spatial_choi.py checks pose, J and J' against Pinocchio.
"""

import dataclasses as dc

import numpy as np

from coopmanip.systems.common.rotations import cross, hat


@dc.dataclass(frozen=True)
class ProductOfExponentials:
    """A fixed-base arm of revolute joints as a product of exponentials (module docstring).

    Attributes:
        axes: a_j (n x 3), unit joint axes in the world at q = 0.
        points: o_j (n x 3), a point on each axis (the one nearest the origin).
        rotation: R_WG(0) (3 x 3).
        position: p_WG(0) (3).
    """

    axes: np.ndarray
    points: np.ndarray
    rotation: np.ndarray
    position: np.ndarray

    @classmethod
    def from_kinematics(cls, kinematics):
        """From an arm's kinematics object (``pose(q)`` a RigidTransform,
        ``jacobian(q)`` 6 x n linear first, ``num_joints``), at q = 0."""
        q0 = np.zeros(kinematics.num_joints)
        X = kinematics.pose(q0)
        J = np.asarray(kinematics.jacobian(q0), dtype=float)
        p = X.translation()
        axes = J[3:].T.copy()
        if not np.allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-12):
            raise ValueError("every joint must be revolute (unit angular Jacobian columns)")
        # Column j is (a_j x (p - o_j), a_j): u = o_j x a_j = v_j - a_j x p,
        # and a_j x u is o_j's component across the axis.
        u = J[:3].T - np.cross(axes, p)
        points = np.cross(axes, u)
        axes.setflags(write=False)
        points.setflags(write=False)
        return cls(axes=axes, points=points, rotation=X.rotation().matrix().copy(), position=p.copy())

    @property
    def num_joints(self):
        return len(self.axes)

    def _frames(self, q):
        """(a (..., n, 3), o (..., n, 3), R_WG (..., 3, 3), p_WG (..., 3)) at q (..., n)."""
        q = np.asarray(q)
        s, c = np.sin(q), np.cos(q)
        R = None
        t = None
        axes, points = [], []
        for j in range(self.num_joints):
            a, o = self.axes[j], self.points[j]
            if R is None:
                axes.append(np.broadcast_to(a, q.shape[:-1] + (3,)) + 0.0 * q[..., j, None])
                points.append(np.broadcast_to(o, q.shape[:-1] + (3,)) + 0.0 * q[..., j, None])
            else:
                axes.append(R @ a)
                points.append(R @ o + t)
            K = hat(a)
            K2 = K @ K
            sj, cj = s[..., j, None, None], c[..., j, None, None]
            Rj = np.eye(3) + sj * K + (1.0 - cj) * K2
            # exp(xi q) turns about the line through o: t_j = (I - R_j) o.
            tj = -(sj[..., 0] * (K @ o) + (1.0 - cj[..., 0]) * (K2 @ o))
            if R is None:
                R, t = Rj, tj
            else:
                R, t = R @ Rj, (R @ tj[..., None])[..., 0] + t
        return (np.stack(axes, axis=-2), np.stack(points, axis=-2),
                R @ self.rotation, (R @ self.position[:, None])[..., 0] + t)

    def pose(self, q):
        """(R_WG (..., 3, 3), p_WG (..., 3)) at q."""
        _, _, R, p = self._frames(q)
        return R, p

    def pose_and_jacobian(self, q):
        """(R_WG, p_WG, J (..., 6, n)): the grasp frame's twist (v, w) = J q'."""
        a, o, R, p = self._frames(q)
        J = np.concatenate([cross(a, p[..., None, :] - o), a], axis=-1)
        return R, p, np.swapaxes(J, -1, -2)

    def jacobian_and_dot(self, q, v):
        """(J, J') (..., 6, n) at q along the joint rates v (module docstring)."""
        a, o, _, p = self._frames(q)
        v = np.asarray(v)
        av = a * v[..., None]
        w_all = np.cumsum(av, axis=-2)
        w_prev = w_all - av
        ao = cross(a, o) * v[..., None]
        ao_all = np.cumsum(ao, axis=-2)
        ao_prev = ao_all - ao
        a_dot = cross(w_prev, a)
        o_dot = cross(w_prev, o) - ao_prev
        p_dot = cross(w_all[..., -1, :], p) - ao_all[..., -1, :]
        r = p[..., None, :] - o
        J = np.concatenate([cross(a, r), a], axis=-1)
        Jdot = np.concatenate([cross(a_dot, r) + cross(a, p_dot[..., None, :] - o_dot), a_dot], axis=-1)
        return np.swapaxes(J, -1, -2), np.swapaxes(Jdot, -1, -2)

