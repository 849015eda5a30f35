"""One arm of a Drake plant as a Pinocchio model: the same bodies, joints, inertias and transmissions.

The arm kind (systems/arms/arm_kind.py) reads every arm's model file once,
with Drake's parser, and builds from that plant the Pinocchio model its
kinematics (J and the matrix J̇, which Drake does not give) and its
Slotine–Li regressor use. Built from the plant rather than parsed again from
the file, Pinocchio's model has what Drake's has, whatever the file's format
(URDF or SDFormat, which Pinocchio's wheel does not read): the same
treatment of the text (systems/arms/model_text.py), the wrist sensor body the
station adds, the base weld, the reflected rotor inertias and the joint
damping.

The universe frame is the arm's base body frame B (the plant welds B to the
world; the caller applies X_WB). Each revolute or prismatic joint of Drake,
frames F (on the parent) and M (on the child), becomes a Pinocchio joint
whose frame is M (at q = 0, M = F; Drake's X_FM(q) is the rotation about, or
the translation along, the axis by q, as Pinocchio's), placed at X_JP X_PF
in its parent joint's frame J; the child body's spatial inertia is appended
to it at X_MC. A weld joint adds no joint: the child's inertia is appended
to the parent's Pinocchio joint at X_JP X_PF X_FM X_MC, so welded bodies (the
UR's ``tool0``, the sensor, the Panda's hand and welded fingers) move with
their link, as Drake composes them. Every body becomes a body frame of the
same name. Pinocchio's standard parameters of a joint are then those of
everything it carries, about the origin of M in M's axes.

Per joint: ``armature`` is the reflected rotor inertia of Drake's actuator
(rotor inertia × gear ratio², ``JointActuator.default_reflected_inertia``),
``damping`` the joint's viscous damping, ``effortLimit`` the actuator's
effort limit (∞ unactuated), the position limits Drake's.
"""

import math

import numpy as np
import pinocchio
from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint, WeldJoint

from coopmanip.systems.common.errors import ArmModelError

_UNIT_AXES = {(1.0, 0.0, 0.0): pinocchio.JointModelRX, (0.0, 1.0, 0.0): pinocchio.JointModelRY,
              (0.0, 0.0, 1.0): pinocchio.JointModelRZ}
_UNIT_PRISMATIC = {(1.0, 0.0, 0.0): pinocchio.JointModelPX, (0.0, 1.0, 0.0): pinocchio.JointModelPY,
                   (0.0, 0.0, 1.0): pinocchio.JointModelPZ}


def _se3(X):
    """A Drake RigidTransform as a Pinocchio SE3."""
    return pinocchio.SE3(X.rotation().matrix(), X.translation())


def _inertia(body):
    """The body's default spatial inertia (about its origin, in its frame) as a Pinocchio Inertia."""
    M = body.default_spatial_inertia()
    mass = M.get_mass()
    com = np.asarray(M.get_com(), dtype=float)
    if mass == 0.0:
        return pinocchio.Inertia.Zero()
    I_com = M.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    return pinocchio.Inertia(mass, com, I_com)


def _joint_model(joint):
    """The Pinocchio joint model of a Drake revolute or prismatic joint (axis in F = M at q = 0).
    The unit axes get Pinocchio's own RX … PZ, as its URDF parser gives them."""
    if isinstance(joint, RevoluteJoint):
        axis, unit, general = joint.revolute_axis(), _UNIT_AXES, pinocchio.JointModelRevoluteUnaligned
    else:
        axis, unit, general = joint.translation_axis(), _UNIT_PRISMATIC, pinocchio.JointModelPrismaticUnaligned
    key = tuple(float(a) for a in axis)
    return unit[key]() if key in unit else general(*key)


def pinocchio_model(plant, instance, base_body):
    """The Pinocchio model of the arm ``instance`` of a finalized ``plant``,
    rooted at ``base_body``'s frame (module docstring).

    Returns:
        (model, joints): the Pinocchio model and the Drake joints it made,
        in Pinocchio's order (its q and v are theirs).

    Raises:
        ArmModelError: a joint other than revolute, prismatic or weld, or a
            joint whose Drake coordinates are not in Pinocchio's order.
    """
    model = pinocchio.Model()
    model.name = plant.GetModelInstanceName(instance)
    joints_of = {}
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        joints_of.setdefault(joint.parent_body().index(), []).append(joint)
    # Per Drake body: (Pinocchio joint id, X_J,body, Pinocchio frame id of the body).
    base_frame = model.addBodyFrame(base_body.name(), 0, pinocchio.SE3.Identity(), 0)
    placed = {base_body.index(): (0, pinocchio.SE3.Identity(), base_frame)}
    moving = []
    queue = [base_body]
    while queue:
        parent = queue.pop(0)
        parent_joint, X_JP, parent_frame = placed[parent.index()]
        for joint in joints_of.get(parent.index(), []):
            child = joint.child_body()
            X_PF = _se3(joint.frame_on_parent().GetFixedPoseInBodyFrame())
            X_MC = _se3(joint.frame_on_child().GetFixedPoseInBodyFrame()).inverse()
            if isinstance(joint, WeldJoint):
                j, X_JC = parent_joint, X_JP * X_PF * _se3(joint.X_FM()) * X_MC
            elif isinstance(joint, (RevoluteJoint, PrismaticJoint)):
                j = model.addJoint(parent_joint, _joint_model(joint), X_JP * X_PF, joint.name())
                X_JC = X_MC
                moving.append(joint)
            else:
                raise ArmModelError(f"joint {joint.name()!r} is a {joint.type_name()} joint; an arm has "
                                    "revolute, prismatic and fixed joints only")
            model.appendBodyToJoint(j, _inertia(child), X_JC)
            frame = model.addBodyFrame(child.name(), j, X_JC, parent_frame)
            placed[child.index()] = (j, X_JC, frame)
            queue.append(child)
    _check_order(plant, moving)
    _set_joint_data(plant, instance, model, moving)
    return model, moving


def mass_matrix(model, data, q):
    """H(q) (n × n, symmetric) of a model built here: Pinocchio's CRBA, which
    fills the upper triangle and adds the ``armature`` to the diagonal."""
    H = pinocchio.crba(model, data, np.asarray(q, dtype=float))
    return np.triu(H) + np.triu(H, 1).T


def _check_order(plant, joints):
    starts = [joint.position_start() for joint in joints]
    if starts != sorted(starts) or any(j.num_positions() != 1 for j in joints):
        names = [j.name() for j in joints]
        raise ArmModelError(f"the joints {names} are not in Drake's coordinate order (a branched arm?)")


def _set_joint_data(plant, instance, model, joints):
    n = len(joints)
    lower, upper = np.empty(n), np.empty(n)
    damping, armature, effort = np.zeros(n), np.zeros(n), np.full(n, math.inf)
    rows = {joint.index(): k for k, joint in enumerate(joints)}
    for k, joint in enumerate(joints):
        lower[k] = joint.position_lower_limits()[0]
        upper[k] = joint.position_upper_limits()[0]
        damping[k] = joint.default_damping_vector()[0]
    for index in plant.GetJointActuatorIndices(instance):
        actuator = plant.get_joint_actuator(index)
        k = rows.get(actuator.joint().index())
        if k is not None:
            armature[k] = actuator.default_reflected_inertia()
            effort[k] = actuator.effort_limit()
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper
    model.damping, model.armature, model.effortLimit = damping, armature, effort
