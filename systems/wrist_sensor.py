"""Wrist force/torque sensor: the wrench an arm applies to the object (docs/conventions.md, §6).

A massless sensor body sits on a ``WeldJoint`` at the tip of the last link. The
joint's reaction force on that body is what the arm transmits through the
sensor, and, the body being massless, exactly what the sensor applies to the
object through the grasp: F_i of K §2.1, reported here in the task frame as
(f_x, f_z, n) with n the moment about -y at the grasp point.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem


def planar_wrench(R_WJ, F_J):
    """(f_x, f_z, n) in the world of a spatial force given in frame J.

    Args:
        R_WJ: 3 x 3 rotation of frame J in the world.
        F_J: spatial force as (torque, force), expressed in J, about J's origin.
    """
    torque_W = R_WJ @ F_J[:3]
    force_W = R_WJ @ F_J[3:]
    return np.array([force_W[0], force_W[2], -torque_W[1]])


class WristWrenchSensor(LeafSystem):
    """Reads one arm's wrist wrench from the plant.

    .. pydrake_system::

        name: WristWrenchSensor
        input_ports:
        - reaction_forces
        - body_poses
        output_ports:
        - wrench_measured

    ``wrench_measured`` is F_i = (f_x, f_z, n), applied by the arm to the
    object at its grasp point, in the world frame.

    Args:
        joint_index: index of the sensor's WeldJoint in the plant (into
            ``reaction_forces``).
        sensor_body_index: index of the sensor body (into ``body_poses``).
    """

    def __init__(self, *, joint_index, sensor_body_index):
        super().__init__()
        self._joint = int(joint_index)
        self._body = int(sensor_body_index)
        self._reaction_forces = self.DeclareAbstractInputPort(
            "reaction_forces", Value[list[SpatialForce]]()
        )
        self._body_poses = self.DeclareAbstractInputPort(
            "body_poses", Value[list[RigidTransform]]()
        )
        # The reading depends on the two inputs alone. Saying so (instead of
        # the default, every source including time) keeps it cached from the
        # controllers' update at the end of a plant step to the next tick.
        self.DeclareVectorOutputPort(
            "wrench_measured", BasicVector(3), self._calc_wrench,
            prerequisites_of_calc={self._reaction_forces.ticket(), self._body_poses.ticket()},
        )

    def _calc_wrench(self, context, output):
        F_J = self._reaction_forces.Eval(context)[self._joint].get_coeffs()
        R_WJ = self._body_poses.Eval(context)[self._body].rotation().matrix()
        output.SetFromVector(planar_wrench(R_WJ, F_J))
