"""Joint encoders of finite resolution."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


def quantize(q, resolution):
    """resolution * round(q / resolution) (round half to even)."""
    return resolution * np.round(np.asarray(q) / resolution)


class QuantizedEncoder(LeafSystem):
    """An arm's state (q, v) with q quantized to the encoder resolution.

    .. pydrake_system::

        name: QuantizedEncoder
        input_ports:
        - state
        output_ports:
        - state_measured

    The velocities pass unchanged (a separate velocity measurement).

    Args:
        num_joints: n (the state has 2 n entries).
        resolution: encoder step (rad), > 0.

    Raises:
        ValueError: num_joints < 1 or resolution not finite and positive.
    """

    def __init__(self, *, num_joints, resolution):
        super().__init__()
        self._n = int(num_joints)
        self._resolution = float(resolution)
        if self._n < 1 or not (np.isfinite(self._resolution) and self._resolution > 0.0):
            raise ValueError(f"QuantizedEncoder needs num_joints >= 1 and a positive resolution, not "
                             f"{num_joints} and {resolution}")
        self._state = self.DeclareVectorInputPort("state", 2 * self._n)
        self.DeclareVectorOutputPort("state_measured", BasicVector(2 * self._n), self._calc,
                                     prerequisites_of_calc={self._state.ticket()})

    def _calc(self, context, output):
        x = self._state.Eval(context).copy()
        x[: self._n] = quantize(x[: self._n], self._resolution)
        output.SetFromVector(x)
