"""The force distributor: F^d = W^+ F_o^d + (I - W^+ W) f_int^d (K 17-18)."""

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from systems.grasp import distribute_wrench, rotate_planar


class ForceDistributor(LeafSystem):
    """Splits the desired object wrench among the arms (planar).

    .. pydrake_system::

        name: ForceDistributor
        input_ports:
        - wrench_desired
        - object_state
        - internal_force
        output_ports:
        - {arm}.wrench_desired (one per arm)

    The grasp vectors p_oci = R(theta_o) p_oci^O follow the measured object
    orientation. ``internal_force`` is f_int^d (3 k).

    Args:
        arm_names: the arms, in the order of f_int^d.
        grasp_points: p_oci^O of each arm, in the object frame.
    """

    def __init__(self, *, arm_names, grasp_points):
        super().__init__()
        self._arm_names = list(arm_names)
        self._grasp_points = [np.asarray(p, dtype=float).copy() for p in grasp_points]
        k = len(self._arm_names)
        self._F_o = self.DeclareVectorInputPort("wrench_desired", 3)
        self._object_state = self.DeclareVectorInputPort("object_state", 6)
        self._f_int = self.DeclareVectorInputPort("internal_force", 3 * k)
        self._distribution = self.DeclareCacheEntry(
            "F^d", ValueProducer(allocate=Value[object]().Clone, calc=self._calc_distribution),
            {self.all_input_ports_ticket()},
        )
        for i, name in enumerate(self._arm_names):
            self.DeclareVectorOutputPort(f"{name}.wrench_desired", BasicVector(3), self._output(i),
                                         prerequisites_of_calc={self._distribution.ticket()})

    def _calc_distribution(self, context, value):
        theta = self._object_state.Eval(context)[2]
        p_ocs = [rotate_planar(theta, p) for p in self._grasp_points]
        value.set_value(distribute_wrench(self._F_o.Eval(context), p_ocs, self._f_int.Eval(context)))

    def _output(self, i):
        def calc(context, output):
            output.SetFromVector(self._distribution.Eval(context)[i])
        return calc
