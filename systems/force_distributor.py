"""The force distributor: F^d = W^+ F_o^d + (I - W^+ W) f_int^d (K 17-18)."""

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from coopmanip.systems.grasp import grasp_matrix, grasp_pseudo_inverse, internal_force_projector


class ObjectFrameDistribution:
    """K 17-18 (planar) as a function of the object's orientation, with the
    grasp matrix of the object frame computed once.

    The grasp vectors turn with the object, p_oci = R(theta) p_oci^O, and a
    moment does not change when the force and its lever arm turn together.
    So with R3 = diag(R(theta), 1) and B = diag(R3, ..., R3),
    W(theta) = R3 W^O B^T, W^+(theta) = B W^+O R3^T and
    I - W^+ W = B (I - W^+O W^O) B^T, where W^O is the grasp matrix at
    theta = 0: the wrenches are turned into the object frame, distributed
    there and turned back. The same result as ``grasp.distribute_wrench``
    (tests/test_fast_paths.py), without building and inverting W at every
    evaluation.

    Args:
        grasp_points: p_oci^O of each arm, in the object frame.
    """

    def __init__(self, grasp_points):
        W = grasp_matrix([np.asarray(p, dtype=float) for p in grasp_points])
        self._W_pinv = grasp_pseudo_inverse(W)
        self._internal = internal_force_projector(W, self._W_pinv)
        self._num_arms = len(grasp_points)

    def __call__(self, theta, F_o, f_int=None):
        """F^d (k x 3, one wrench per arm) for the object at ``theta``.

        Args:
            F_o: F_o^d (3), in the task frame.
            f_int: f_int^d (3 k, task frame), or None for zero.
        """
        c, s = math.cos(theta), math.sin(theta)
        R3 = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        # Row-stacked wrenches w (k x 3) turn as w @ R3^T (into the task
        # frame) and w @ R3 (into the object frame).
        F_object = self._W_pinv @ (F_o @ R3)
        if f_int is not None and np.any(f_int):
            F_object = F_object + self._internal @ (np.reshape(f_int, (-1, 3)) @ R3).ravel()
        return np.reshape(F_object, (self._num_arms, 3)) @ R3.T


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

    Raises:
        ValueError: the numbers of names and grasp points differ, or a name
            repeats.
    """

    def __init__(self, *, arm_names, grasp_points):
        super().__init__()
        if len(arm_names) != len(grasp_points) or len(set(arm_names)) != len(arm_names):
            raise ValueError(f"one grasp point per arm, and distinct arm names: {list(arm_names)}, "
                             f"{len(grasp_points)} grasp points")
        self._arm_names = list(arm_names)
        self._distribute = ObjectFrameDistribution(grasp_points)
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
        value.set_value(self._distribute(theta, self._F_o.Eval(context), self._f_int.Eval(context)))

    def _output(self, i):
        def calc(context, output):
            output.SetFromVector(self._distribution.Eval(context)[i])
        return calc
