"""The force distributor: F^d = W^+ F_o^d + (I - W^+ W) f_int^d (K 17-18).

For either task space (systems/common/task_space.py): planar wrenches (f_x, f_z, n),
W 3 x 3k; spatial wrenches (f, n), W 6 x 6k and W^+ 6k x 6.
"""


import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from coopmanip.systems.common.grasp import grasp_pseudo_inverse, internal_force_projector
from coopmanip.systems.common.task_space import PLANAR


class ObjectFrameDistribution:
    """K 17-18 as a function of the object's orientation, with the grasp
    matrix of the object frame computed once.

    The grasp vectors turn with the object, p_oci = R p_oci^O, and a moment
    does not change when the force and its lever arm turn together. With Q
    the rotation of a wrench (planar diag(R(theta), 1), spatial
    blockdiag(R, R)) and B = diag(Q, ..., Q), W(R) = Q W^O B^T (spatially
    W_i(R p) = Q W_i(p) Q^T since (R p)^ = R p^ R^T), so
    W^+(R) = B W^+O Q^T and I - W^+ W = B (I - W^+O W^O) B^T, where W^O is
    the grasp matrix of the object frame: the wrenches are turned into the
    object frame, distributed there and turned back. The same result as
    ``grasp.distribute_wrench`` of W(R) (tests/test_fast_paths.py,
    tests/test_kawasaki_spatial_systems.py), without building and inverting
    W at every evaluation.

    Args:
        grasp_points: p_oci^O of each arm, in the object frame (2 or 3 entries).
        task_space: systems.task_space.PLANAR (default) or SPATIAL.
    """

    def __init__(self, grasp_points, task_space=PLANAR):
        W = task_space.grasp_matrix([np.asarray(p, dtype=float) for p in grasp_points])
        self._W_object = W
        self._W_pinv = grasp_pseudo_inverse(W)
        self._internal = internal_force_projector(W, self._W_pinv)
        self._num_arms = len(grasp_points)
        self._task_space = task_space
        self._m = task_space.m

    def __call__(self, R, F_o, f_int=None):
        """F^d (k x m, one wrench per arm) for the object at orientation ``R``.

        Args:
            R: planar the angle theta; spatial R_WO (3 x 3 or RotationMatrix).
            F_o: F_o^d (m), in the task frame.
            f_int: f_int^d (m k, task frame), or None for zero.
        """
        Q = self._task_space.wrench_rotation(R)
        # Row-stacked wrenches w (k x m) turn as w @ Q^T (into the task
        # frame) and w @ Q (into the object frame).
        F_object = self._W_pinv @ (F_o @ Q)
        if f_int is not None and np.asarray(f_int).any():
            F_object = F_object + self._internal @ (np.reshape(f_int, (-1, self._m)) @ Q).ravel()
        return np.reshape(F_object, (self._num_arms, self._m)) @ Q.T


    def net_and_internal(self, Q, F):
        """W F (K 5) and (I - W^+ W) F (K 18) of measured wrenches at many
        orientations at once: Q (N, m, m), the task space's
        ``wrench_rotations`` of the object poses; F (N, k, m) the wrenches
        applied by the arms, in the task frame. Returns (N, m) and (N, k m):
        the same as building W(R) at every sample, without a loop."""
        N, k, m = np.shape(F)
        F_object = np.einsum("nji,nkj->nki", Q, F).reshape(N, k * m)  # Q^T F_i
        net = np.einsum("nij,nj->ni", Q, F_object @ self._W_object.T)
        internal = (F_object @ self._internal.T).reshape(N, k, m)
        return net, np.einsum("nij,nkj->nki", Q, internal).reshape(N, k * m)


class ForceDistributor(LeafSystem):
    """Splits the desired object wrench among the arms (K 17-18).

    .. pydrake_system::

        name: ForceDistributor
        input_ports:
        - wrench_desired
        - object.estimated_state
        - internal_force
        output_ports:
        - {arm}.wrench_desired (one per arm)

    The grasp vectors p_oci = R_o p_oci^O follow the measured object
    orientation. ``wrench_desired`` is F_o^d (m); ``object.estimated_state`` the object
    state in the layout of ``task_space`` (systems/kawasaki/terms.py: 6
    planar, 12 spatial); ``internal_force`` is f_int^d (m k); each output
    F_i^d (m).

    Args:
        arm_names: the arms, in the order of f_int^d.
        grasp_points: p_oci^O of each arm, in the object frame.
        task_space: systems.task_space.PLANAR (default) or SPATIAL.

    Raises:
        ValueError: the numbers of names and grasp points differ, or a name
            repeats.
    """

    def __init__(self, *, arm_names, grasp_points, task_space=PLANAR):
        super().__init__()
        if len(arm_names) != len(grasp_points) or len(set(arm_names)) != len(arm_names):
            raise ValueError(f"one grasp point per arm, and distinct arm names: {list(arm_names)}, "
                             f"{len(grasp_points)} grasp points")
        self._arm_names = list(arm_names)
        self._task_space = task_space
        self._distribute = ObjectFrameDistribution(grasp_points, task_space)
        k = len(self._arm_names)
        m = task_space.m
        self._F_o = self.DeclareVectorInputPort("wrench_desired", m)
        self._object_state = self.DeclareVectorInputPort("object.estimated_state", task_space.object_state_size)
        self._f_int = self.DeclareVectorInputPort("internal_force", m * k)
        self._distribution = self.DeclareCacheEntry(
            "F^d", ValueProducer(allocate=Value[object]().Clone, calc=self._calc_distribution),
            {self.all_input_ports_ticket()},
        )
        for i, name in enumerate(self._arm_names):
            self.DeclareVectorOutputPort(f"{name}.wrench_desired", BasicVector(m), self._output(i),
                                         prerequisites_of_calc={self._distribution.ticket()})

    def _calc_distribution(self, context, value):
        # The orientation from the pose part of the state, read where it is
        # used: a cache entry of its own costs more than the read.
        R = self._task_space.orientation(self._object_state.Eval(context)[: self._task_space.pose_size])
        value.set_value(self._distribute(R, self._F_o.Eval(context), self._f_int.Eval(context)))

    def _output(self, i):
        def calc(context, output):
            output.SetFromVector(self._distribution.Eval(context)[i])
        return calc
