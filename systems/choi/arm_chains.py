"""Each arm's grasp-frame kinematics as Choi's chain needs them, one interface for every arm (C 3-4, K 20).

``grasp_pose_and_jacobian(q, v=None)`` gives, for joint positions q (n, or a
stack (..., n)) and optionally rates v,

    (R, p, J) or (R, p, J, J'),

the grasp frame's orientation R and position p in the world, in the arm's
task space's terms (systems/common/task_space.py: planar the angle phi and
(x, z), spatial R (3 x 3) and p), and its Jacobian J (m x n, the twist
(v, w) = J q', linear first) and J'. Float or AutoDiffXd (numpy ``object``
arrays: the controller is converted for Drake's ``Linearize``), stacks too
(the stability analysis evaluates grids in one pass).

- ``PlanarArmChain``: the closed forms of a planar arm (joints about -y,
  ``systems.arms.planar_arm.PlanarArm``): phi = sum q, p = base +
  sum_k l_k (cos phi_k, sin phi_k), column j of J (-(z_t - z_j), x_t - x_j, 1).
- ``SpatialArmChain``: a fixed-base arm of revolute joints, any number of
  them: float through the station's own kinematics object (Pinocchio,
  ``systems.arms.spatial_ik.SpatialArm``; a stack one state at a time),
  AutoDiffXd through its product of exponentials
  (systems/choi/product_of_exponentials.py), the same numbers to rounding.

``arm_chain(kinematics)`` makes the one of a station arm's kinematics
object. It is the stand-in for a method of the arm kind (systems/arms/,
"arms as data"): the arm kind that owns an arm's kinematics should give its
T-generic form itself, and this table goes.
"""

import dataclasses as dc

import numpy as np

from coopmanip.systems.arms.pinocchio_kinematics import PinocchioArmKinematics
from coopmanip.systems.arms.planar_arm import PlanarArm
from coopmanip.systems.choi.product_of_exponentials import ProductOfExponentials
from coopmanip.systems.common.arrays import element_type, stack_last

# tail.T for n joints: tail[j, k] = 1 for k >= j, so that column j of J
# sums the links j..n-1 (made once per n: this runs every control tick).
_TAIL_T = {}


def _tail_transpose(n):
    if n not in _TAIL_T:
        _TAIL_T[n] = np.tril(np.ones((n, n)))
    return _TAIL_T[n]


@dc.dataclass(frozen=True)
class PlanarArmChain:
    """A planar arm's wrist frame in closed form (module docstring).

    Attributes:
        base: (x, z) of joint 1.
        lengths: joint j to joint j + 1, the last to the wrist (grasp) frame.
    """

    base: tuple
    lengths: tuple

    @classmethod
    def from_arm(cls, arm):
        """From the station's ``PlanarArm``."""
        return cls(base=tuple(arm.base), lengths=tuple(arm.lengths))

    @property
    def num_joints(self):
        return len(self.lengths)

    def grasp_pose_and_jacobian(self, q, v=None):
        """(phi, (x, z), J) and J' with ``v`` (the closed forms of
        ``PlanarArm.forward``, ``jacobian`` and ``jacobian_dot``)."""
        phi = np.asarray(q).cumsum(axis=-1)
        L = np.asarray(self.lengths, dtype=float)
        lx, lz = L * np.cos(phi), L * np.sin(phi)
        tail_T = _tail_transpose(len(L))
        dtype = element_type(q) if v is None else element_type(q, v)
        J = np.empty(np.shape(q)[:-1] + (3, len(L)), dtype=dtype)
        J[..., 0, :], J[..., 1, :], J[..., 2, :] = -(lz @ tail_T), lx @ tail_T, 1.0
        position = stack_last([self.base[0] + np.cos(phi) @ L, self.base[1] + np.sin(phi) @ L])
        if v is None:
            return phi[..., -1], position, J
        w = np.asarray(v).cumsum(axis=-1)
        Jdot = np.empty(J.shape, dtype=dtype)
        Jdot[..., 0, :], Jdot[..., 1, :], Jdot[..., 2, :] = -((lx * w) @ tail_T), -((lz * w) @ tail_T), 0.0
        return phi[..., -1], position, J, Jdot


class SpatialArmChain:
    """A spatial arm's grasp frame (module docstring): Pinocchio for float,
    the product of exponentials for AutoDiffXd."""

    def __init__(self, kinematics):
        self._kinematics = kinematics
        self._poe = ProductOfExponentials.from_kinematics(kinematics)

    @property
    def product_of_exponentials(self):
        return self._poe

    @property
    def num_joints(self):
        return self._poe.num_joints

    def grasp_pose_and_jacobian(self, q, v=None):
        """(R_WG, p_WG, J) and J' with ``v``."""
        if element_type(q, v) is object:
            R, p, J = self._poe.pose_and_jacobian(q)
            return (R, p, J) if v is None else (R, p, *self._poe.jacobian_and_dot(q, v))
        q = np.asarray(q, dtype=float)
        if q.ndim > 1:
            qs = q.reshape(-1, q.shape[-1])
            vs = [None] * len(qs) if v is None else np.asarray(v, dtype=float).reshape(qs.shape)
            parts = [self.grasp_pose_and_jacobian(qk, vk) for qk, vk in zip(qs, vs)]
            return tuple(np.stack(c).reshape(q.shape[:-1] + c[0].shape) for c in zip(*parts))
        kin = self._kinematics
        X = kin.pose(q)
        R, p = X.rotation().matrix(), X.translation()
        J = kin.jacobian(q)
        return (R, p, J) if v is None else (R, p, J, kin.jacobian_dot(q, v))


# Station kinematics classes and the chain each makes (module docstring).
_CHAINS = ((PlanarArm, PlanarArmChain.from_arm), (PinocchioArmKinematics, SpatialArmChain))


def arm_chain(kinematics):
    """The grasp kinematics of Choi's chain for a station arm's kinematics object.

    Raises:
        TypeError: no chain is known for the object's class.
    """
    for kind, make in _CHAINS:
        if isinstance(kinematics, kind):
            return make(kinematics)
    raise TypeError(f"no grasp kinematics for Choi's chain of a {type(kinematics).__name__}")
