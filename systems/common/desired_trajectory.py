"""The desired object motion r_o^d(t) and its derivatives (docs/scenarios.md, K A3).

Planar: ``CircleReference``, the paper's circle (docs/scenarios.md), r = (x, z, theta).
Spatial: ``SpatialCircleReference``, the spatial reference scenario's circle in the world's x-z
plane with a yaw about the world z axis; its configuration is
(p, roll, pitch, yaw), its twist and acceleration (v, omega) and
(v', omega') in the world, linear first: the object-state layout of
systems/kawasaki/terms.py.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from coopmanip.systems.common.task_space import PLANAR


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
    """p^d = p_0 + R (cos phi - 1, sin phi), theta^d = theta_0 + A sin phi (docs/scenarios.md).

    phi rises 0 -> 2 pi in each revolution of ``period`` seconds along a
    minimum-jerk profile, so the motion is C^2 and rests between revolutions.
    After ``revolutions`` the reference rests at the start. The paper's path
    keeps theta^d = theta_0 (A = 0); a turn A != 0 gives the block an angular
    acceleration, which excites its inertia (docs/identification.md).
    """

    start: tuple
    radius: float
    period: float
    revolutions: int
    turn_amplitude: float = 0.0

    def __call__(self, t):
        """(r^d, r'^d, r''^d) at time t."""
        x0, z0, theta0 = self.start
        if t >= self.period * self.revolutions or (self.radius == 0.0 and self.turn_amplitude == 0.0):
            return np.array(self.start, dtype=float), np.zeros(3), np.zeros(3)
        tau = math.fmod(t, self.period) / self.period
        s, ds, dds = minimum_jerk(tau)
        phi = 2.0 * math.pi * s
        dphi = 2.0 * math.pi * ds / self.period
        ddphi = 2.0 * math.pi * dds / self.period**2
        c, sn, R, A = math.cos(phi), math.sin(phi), self.radius, self.turn_amplitude
        r = np.array([x0 + R * (c - 1.0), z0 + R * sn, theta0 + A * sn])
        rd = np.array([-R * sn * dphi, R * c * dphi, A * c * dphi])
        rdd = np.array([
            -R * (sn * ddphi + c * dphi * dphi),
            R * (c * ddphi - sn * dphi * dphi),
            A * (c * ddphi - sn * dphi * dphi),
        ])
        return r, rd, rdd


@dc.dataclass(frozen=True)
class SpatialCircleReference:
    """The spatial reference of the spatial reference scenario (docs/scenarios.md).

    p^d = p_0 + R (cos phi - 1, 0, sin phi): a circle of radius R in the
    world's x-z plane through the start, and R^d = R_z(psi) R_0 with
    psi = yaw_amplitude sin phi, a yaw about the world z axis (so the
    rotational parameters are excited): with R_0 = R_z(y_0) R_y(p_0) R_x(r_0),
    R^d has the angles (r_0, p_0, y_0 + psi); omega^d = psi' e_z and
    omega'^d = psi'' e_z in the world. phi rises 0 -> 2 pi in each
    revolution of ``period`` seconds along the minimum-jerk profile of
    CircleReference, so the motion is C^2, rests between revolutions and
    returns to the start pose (psi = 0 at phi = 0 and 2 pi). After
    ``revolutions`` it rests at the start.

    Attributes:
        start_position: p_0 (3), the object centre at the start.
        radius, period, revolutions: as CircleReference (the spatial reference scenario (docs/scenarios.md): 0.05 m,
            4 s, 3).
        yaw_amplitude: the amplitude of psi (rad; the spatial reference scenario (docs/scenarios.md): 0.2).
        start_rpy: R_0 as (roll, pitch, yaw) (rad).
    """

    start_position: tuple
    radius: float
    period: float
    revolutions: int
    yaw_amplitude: float = 0.2
    start_rpy: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ("start_position", "start_rpy"):
            if np.shape(getattr(self, name)) != (3,):
                raise ValueError(f"{name} must have 3 entries, not {getattr(self, name)!r}")

    def __call__(self, t):
        """((p^d, rpy^d), (v^d, omega^d), (v'^d, omega'^d)) at time t: 6, 6, 6."""
        p0 = np.asarray(self.start_position, dtype=float)
        rpy0 = np.asarray(self.start_rpy, dtype=float)
        if t >= self.period * self.revolutions or (self.radius == 0.0 and self.yaw_amplitude == 0.0):
            return np.concatenate([p0, rpy0]), np.zeros(6), np.zeros(6)
        tau = math.fmod(t, self.period) / self.period
        s, ds, dds = minimum_jerk(tau)
        phi = 2.0 * math.pi * s
        dphi = 2.0 * math.pi * ds / self.period
        ddphi = 2.0 * math.pi * dds / self.period**2
        c, sn, R, A = math.cos(phi), math.sin(phi), self.radius, self.yaw_amplitude
        psi = A * sn
        dpsi = A * c * dphi
        ddpsi = A * (c * ddphi - sn * dphi * dphi)
        x = np.concatenate([p0 + [R * (c - 1.0), 0.0, R * sn], rpy0 + [0.0, 0.0, psi]])
        twist = np.array([-R * sn * dphi, 0.0, R * c * dphi, 0.0, 0.0, dpsi])
        acceleration = np.array([
            -R * (sn * ddphi + c * dphi * dphi), 0.0, R * (c * ddphi - sn * dphi * dphi), 0.0, 0.0, ddpsi,
        ])
        return x, twist, acceleration


class DesiredObjectTrajectory(LeafSystem):
    """Publishes the desired object motion as a function of time.

    .. pydrake_system::

        name: DesiredObjectTrajectory
        output_ports:
        - desired_state
        - desired_acceleration

    ``desired_state`` is (r_o^d, r'_o^d) in the object-state layout of
    ``task_space`` (planar 6, spatial 12: (p, roll, pitch, yaw, v, omega));
    ``desired_acceleration`` is r''_o^d (m).

    Args:
        reference: a callable t -> (configuration, twist, acceleration) such
            as CircleReference (planar) or SpatialCircleReference (spatial).
        task_space: systems.task_space.PLANAR (default) or SPATIAL.

    Raises:
        ValueError: the reference's values at t = 0 do not have the sizes of
            the task space.
    """

    def __init__(self, reference, task_space=PLANAR):
        super().__init__()
        self._reference = reference
        m = task_space.m
        size = task_space.object_state_size
        r, rd, rdd = reference(0.0)
        if len(r) + len(rd) != size or len(rdd) != m:
            raise ValueError(f"{task_space}: the reference gives {len(r)} + {len(rd)} state and {len(rdd)} "
                             f"acceleration entries; the task space needs {size} and {m}")
        time_only = {self.time_ticket()}
        self.DeclareVectorOutputPort("desired_state", BasicVector(size), self._calc_state,
                                     prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("desired_acceleration", BasicVector(m), self._calc_acceleration,
                                     prerequisites_of_calc=time_only)

    def _calc_state(self, context, output):
        r, rd, _ = self._reference(context.get_time())
        output.SetFromVector(np.concatenate([r, rd]))

    def _calc_acceleration(self, context, output):
        output.SetFromVector(self._reference(context.get_time())[2])
