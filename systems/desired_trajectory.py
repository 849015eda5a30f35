"""The desired object motion r_o^d(t) and its derivatives (docs/scenarios.md, K A3)."""

import dataclasses as dc
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


def minimum_jerk(tau):
    """s(tau), s', s'' of the quintic 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1]."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    return (
        t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - 2.0 * tau + t2),
        60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
    )


@dc.dataclass(frozen=True)
class CircleReference:
    """p^d = p_0 + R (cos phi - 1, sin phi), theta^d = theta_0 (docs/scenarios.md).

    phi rises 0 -> 2 pi in each revolution of ``period`` seconds along a
    minimum-jerk profile, so the motion is C^2 and rests between revolutions.
    After ``revolutions`` the reference rests at the start.
    """

    start: tuple
    radius: float
    period: float
    revolutions: int

    def __call__(self, t):
        """(r^d, r'^d, r''^d) at time t."""
        x0, z0, theta0 = self.start
        if t >= self.period * self.revolutions or self.radius == 0.0:
            return np.array(self.start, dtype=float), np.zeros(3), np.zeros(3)
        tau = math.fmod(t, self.period) / self.period
        s, ds, dds = minimum_jerk(tau)
        phi = 2.0 * math.pi * s
        dphi = 2.0 * math.pi * ds / self.period
        ddphi = 2.0 * math.pi * dds / self.period**2
        c, sn, R = math.cos(phi), math.sin(phi), self.radius
        r = np.array([x0 + R * (c - 1.0), z0 + R * sn, theta0])
        rd = np.array([-R * sn * dphi, R * c * dphi, 0.0])
        rdd = np.array([
            -R * (sn * ddphi + c * dphi * dphi),
            R * (c * ddphi - sn * dphi * dphi),
            0.0,
        ])
        return r, rd, rdd


class DesiredObjectTrajectory(LeafSystem):
    """Publishes the desired object motion as a function of time.

    .. pydrake_system::

        name: DesiredObjectTrajectory
        output_ports:
        - desired_state
        - desired_acceleration

    ``desired_state`` is (r_o^d, r'_o^d); ``desired_acceleration`` is r''_o^d.

    Args:
        reference: a callable t -> (r, r', r'') such as CircleReference.
    """

    def __init__(self, reference, n=3):
        super().__init__()
        self._reference = reference
        self._n = n
        time_only = {self.time_ticket()}
        self.DeclareVectorOutputPort("desired_state", BasicVector(2 * n), self._calc_state,
                                     prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("desired_acceleration", BasicVector(n), self._calc_acceleration,
                                     prerequisites_of_calc=time_only)

    def _calc_state(self, context, output):
        r, rd, _ = self._reference(context.get_time())
        output.SetFromVector(np.concatenate([r, rd]))

    def _calc_acceleration(self, context, output):
        output.SetFromVector(self._reference(context.get_time())[2])
