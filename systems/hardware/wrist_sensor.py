"""Wrist force/torque sensor: the wrench an arm applies to the object (docs/conventions.md, §6).

A massless sensor body sits on a ``WeldJoint`` (``wrist_ft``) at the arm's
grasp frame, welded there by the station for every arm
(systems/arms/arm_model.py). The
joint's reaction force on that body is what the arm transmits through the
sensor, and, the body being massless, exactly what the sensor applies to the
object through the grasp, at rest or accelerating: F_i of K §2.1, at the
grasp point, in the task frame. A massive sensor body would pass on that
force less its weight and its m a; the station never builds one.

Drake reports the reaction as a ``SpatialForce`` (torque first) in the
joint's child frame; it is rotated into the world here and turned into the
task wrench by the task space's one conversion
(``systems/common/task_space.py``, ``from_drake_spatial_force``): planar
(f_x, f_z, n) with n the moment about -y, spatial (f, n), force first.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem

from coopmanip.systems.common.task_space import PLANAR


def world_spatial_force(R_WJ, F_J):
    """Drake's (torque, force) coefficients of a spatial force given in frame
    J, re-expressed in the world (about the same point).

    Args:
        R_WJ: 3 x 3 rotation of frame J in the world.
        F_J: spatial force as (torque, force), expressed in J, about J's origin.
    """
    return np.concatenate([R_WJ @ F_J[:3], R_WJ @ F_J[3:]])


def planar_wrench(R_WJ, F_J):
    """(f_x, f_z, n) in the world of a spatial force given in frame J (args
    as ``world_spatial_force``)."""
    return PLANAR.from_drake_spatial_force(world_spatial_force(R_WJ, F_J))


class WristWrenchSensor(LeafSystem):
    """Reads one arm's wrist wrench from the plant.

    .. pydrake_system::

        name: WristWrenchSensor
        input_ports:
        - reaction_forces
        - body_poses
        output_ports:
        - wrench_measured

    ``wrench_measured`` is F_i, applied by the arm to the object at its
    grasp point, in the world frame, in the layout of ``task_space``:
    planar (f_x, f_z, n), spatial (f_x, f_y, f_z, n_x, n_y, n_z).

    Args:
        joint_index: index of the sensor's WeldJoint in the plant (into
            ``reaction_forces``).
        sensor_body_index: index of the sensor body (into ``body_poses``).
        task_space: systems/common/task_space.py's PLANAR or SPATIAL.
    """

    def __init__(self, *, joint_index, sensor_body_index, task_space=PLANAR):
        super().__init__()
        self._joint = int(joint_index)
        self._body = int(sensor_body_index)
        self._task_space = task_space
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
            "wrench_measured", BasicVector(task_space.m), self._calc_wrench,
            prerequisites_of_calc={self._reaction_forces.ticket(), self._body_poses.ticket()},
        )

    def _calc_wrench(self, context, output):
        F_J = self._reaction_forces.Eval(context)[self._joint].get_coeffs()
        R_WJ = self._body_poses.Eval(context)[self._body].rotation().matrix()
        output.SetFromVector(self._task_space.from_drake_spatial_force(world_spatial_force(R_WJ, F_J)))
