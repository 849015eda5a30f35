"""Test helper (not a test module): the Franka Panda of example-robot-data as the tests of the
redundant laws read it, through its arm kind (systems/arms/arm_model.py; docs/redundant_arms.md,
"The Panda"): collisions dropped, the floating base welded, the two prismatic finger joints
welded closed (their 15 g each stay in the model), one actuator added per joint, and the
massless wrist sensor body at ``panda_hand_tcp``, its frame the grasp frame (tool z axis out
of the hand). Pinocchio's model is built from that Drake plant (7 joints).
"""

import numpy as np
import pinocchio
from pydrake.math import RigidTransform, RotationMatrix

from coopmanip.systems.arms.arm_kind import ArmKind
from coopmanip.systems.arms.arm_model import ArmModel
from coopmanip.systems.common.rotations import pose_vector
from coopmanip.systems.common.task_space import SPATIAL

PANDA = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
UR5 = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
GRASP_LINK = "panda_hand_tcp"
# The middle of the Panda's joint ranges (rad): its nominal posture here.
LOWER = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
UPPER = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
_MODELS = {}


def arm_model(url=PANDA):
    """The ArmModel of the Panda (or, with ``url``, of another arm; tool frame
    ``panda_hand_tcp`` for the Panda, ``tool0`` otherwise), read once."""
    if url not in _MODELS:
        _MODELS[url] = ArmModel(url, tool_frame=GRASP_LINK if url == PANDA else "tool0")
    return _MODELS[url]


def arm_kind(X_WB, url=PANDA):
    """The arm's kind with its base at X_WB: its Pinocchio kinematics, regressor, own plant."""
    return ArmKind(arm_model(url), name="arm", task_space=SPATIAL, base=pose_vector(X_WB))


def pinocchio_model(url=PANDA):
    """A copy of the arm's Pinocchio model (gravity along its base's -z)."""
    model = pinocchio.Model(arm_model(url).pinocchio)
    assert url != PANDA or model.nq == model.nv == 7
    return model


def mass_matrix(model, data, q):
    H = pinocchio.crba(model, data, np.asarray(q, dtype=float))
    return np.triu(H) + np.triu(H, 1).T


def random_configurations(seed, count, *, inset=0.2):
    """Joint positions drawn inside the limits (``inset`` rad from each)."""
    rng = np.random.default_rng(seed)
    return [rng.uniform(LOWER + inset, UPPER - inset) for _ in range(count)]


# --- two Pandas holding the spatial reference scenario's box (docs/redundant_arms.md) ---

# Bases: arm A at (0, -0.6, 0.4) turned +90 deg about z, arm B at (0, +0.6, 0.4) turned
# -90 deg (a 0.4 m pedestal: the search of docs/redundant_arms.md found no posture inside the
# limits for this side grasp from bases on the floor); the box of docs/scenarios.md at
# (0, 0, 0.4), grasped on its -y and +y faces, tool z into the box, turned -90 deg about it.
BOX_MASS = 2.0
BOX_SIZE = (0.2, 0.3, 0.2)
BOX_CENTRE = (0.0, 0.0, 0.4)
PANDA_BASES = ((0.0, -0.6, 0.4, np.pi / 2), (0.0, 0.6, 0.4, -np.pi / 2))
GRASP_POSITIONS = ((0.0, -0.15, 0.0), (0.0, 0.15, 0.0))
GRASP_ROTATIONS = ((-np.pi / 2, -np.pi / 2), (np.pi / 2, -np.pi / 2))  # about x, then about the tool z
# Posture-optimal start configurations (the IK below converges to them from here).
PANDA_STARTS = ((1.1354, 1.1763, -0.5622, -2.5636, -2.3928, 1.5837, -1.6315),
                (-0.9448, 1.0713, 0.4817, -2.5833, 2.5087, 1.4649, 0.1812))


def base_pose(i):
    x, y, z, yaw = PANDA_BASES[i]
    return RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, z])


def grasp_pose(i):
    """X_OG of arm i's grasp frame in the box frame."""
    about_x, about_z = GRASP_ROTATIONS[i]
    R = RotationMatrix.MakeXRotation(about_x) @ RotationMatrix.MakeZRotation(about_z)
    return RigidTransform(R, GRASP_POSITIONS[i])


def box_inertia():
    """I_b about the centre (uniform box), box frame."""
    a, b, c = BOX_SIZE
    return BOX_MASS / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
