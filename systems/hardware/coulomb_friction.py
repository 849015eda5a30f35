"""Unmodelled joint Coulomb friction of the simulated arms.

Real joints have dry friction that no model file carries. This system adds it
to the plant as an applied generalized force (the plant's
``applied_generalized_force`` input, which the station exports), so the
controllers meet it as a disturbance:

    tau_f,j = -F_c,j tanh(v_j / v_s)

a smoothed sign with velocity scale v_s. The plant applies input forces
explicitly over a step, so the slope F_c / v_s acts like an explicit damper:
with the reflected inertia I of docs/scenarios.md a step h is stable for
h F_c / (v_s I) < 2 (for F_c = 0.05 N m, v_s = 0.01 rad/s, I = 0.02 kg m^2,
h = 0.5 ms: 0.125).
"""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


def coulomb_torque(v, coulomb, velocity_scale):
    """-F_c tanh(v / v_s), elementwise."""
    return -np.asarray(coulomb) * np.tanh(np.asarray(v) / velocity_scale)


class CoulombJointFriction(LeafSystem):
    """Coulomb friction of every arm's joints as one generalized force.

    .. pydrake_system::

        name: CoulombJointFriction
        input_ports:
        - {arm}.state (one per arm)
        output_ports:
        - generalized_force

    Args:
        arms: [(name, velocity indices in the plant's velocity vector,
            Coulomb friction per joint)], in arm order.
        num_velocities: size of the plant's velocity vector.
        velocity_scale: v_s (rad/s).

    Raises:
        ValueError: an arm's friction does not have one entry per index, an
            index is outside the velocity vector or repeats, or v_s is not
            positive.
    """

    def __init__(self, *, arms, num_velocities, velocity_scale):
        super().__init__()
        self._nv = int(num_velocities)
        self._v_s = float(velocity_scale)
        if not (np.isfinite(self._v_s) and self._v_s > 0.0):
            raise ValueError(f"velocity_scale must be finite and positive, not {velocity_scale}")
        self._arms = []
        taken = set()
        for name, indices, coulomb in arms:
            indices = np.asarray(indices, dtype=int)
            coulomb = np.asarray(coulomb, dtype=float)
            if coulomb.shape != indices.shape or indices.ndim != 1:
                raise ValueError(f"arm {name}: {coulomb.size} friction values for {indices.size} joints")
            fresh = set(indices.tolist())
            outside = np.any(indices < 0) or np.any(indices >= self._nv)
            if outside or len(fresh) != indices.size or taken & fresh:
                raise ValueError(f"arm {name}: velocity indices {indices.tolist()} outside "
                                 f"0..{self._nv - 1}, repeated, or shared with another arm")
            taken |= fresh
            port = self.DeclareVectorInputPort(f"{name}.state", 2 * indices.size)
            self._arms.append((port, indices, coulomb))
        self.DeclareVectorOutputPort("generalized_force", BasicVector(self._nv), self._calc,
                                     prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc(self, context, output):
        tau = np.zeros(self._nv)
        for port, indices, coulomb in self._arms:
            x = port.Eval(context)
            tau[indices] = coulomb_torque(x[len(indices):], coulomb, self._v_s)
        output.SetFromVector(tau)
