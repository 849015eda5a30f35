"""A serial arm's model file, loaded once: its chain, its text, its plant and its Pinocchio model.

``ArmModel(url, tool_frame=, tool_offset=)`` reads the file a scenario names
(systems/arms/model_files.py) and finds, with Drake's parser, what makes it
an arm (docs/adding_an_arm.md):

- the **chain**: the joints from the root body (the base) to the body of
  ``tool_frame``, a frame of the model (a link of a URDF, a link or a
  ``<frame>`` of an SDFormat file). Its revolute and prismatic joints are the
  arm's n joints, base outward. Every other moving joint (the Panda's
  fingers) is welded at its zero position, its mass kept
  (systems/arms/model_text.py);
- the **grasp frame** G: ``tool_frame`` moved by ``tool_offset``
  (x, y, z, roll, pitch, yaw in the tool frame, metres and radians, Drake's
  roll-pitch-yaw), where the station welds the massless wrist force/torque
  sensor body ``wrist_sensor`` by the ``WeldJoint`` ``wrist_ft``
  (systems/hardware/wrist_sensor.py reads that joint's reaction, exactly F_i
  since the sensor has no mass). G is the sensor body's frame;
- the **base**: the root body, welded to the world at X_WB by whoever adds
  the arm to a plant (``add_to``); a floating base in the file (the Panda's)
  or a fixed ``world`` joint (the UR's, the xArm7's) become this weld;
- the **actuators**: Drake makes one per joint from a URDF ``<transmission>``
  or an SDFormat effort limit; a chain joint with none (the Panda's URDF has
  no transmissions) gets one (SPEC §8.1), named ``{joint}_actuator``, with the
  file's effort limit. The actuation input is then q's order (checked).

What follows is per arm, in systems/arms/arm_kind.py; what is here is per
model file and cached by the arm kinds: the treated text, the arm's own-model
plant (``make_plant``), the Pinocchio model built from that plant
(systems/arms/pinocchio_model.py) and the regressors per base orientation.
"""

import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    JointActuatorIndex,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
    WeldJoint,
)

from coopmanip.systems.arms import model_files, model_text
from coopmanip.systems.arms.pinocchio_model import pinocchio_model
from coopmanip.systems.common.errors import ArmModelError

SENSOR_BODY = "wrist_sensor"
SENSOR_JOINT = "wrist_ft"
# The frame at tool_frame + tool_offset the sensor is welded to, when the offset is not zero.
GRASP_MOUNT = "grasp_mount"


class ToolFrameError(ArmModelError):
    """The named tool frame is not a frame of the model."""


def _moving(joint):
    return isinstance(joint, (RevoluteJoint, PrismaticJoint))


def _parse(plant, text, file_format, parser=None):
    """Adds the model text to ``plant``; returns its model instance."""
    if parser is None:
        parser = Parser(plant)
    model_files.add_packages(parser)
    try:
        (instance,) = parser.AddModelsFromString(text, file_format)
    except RuntimeError as e:
        raise ArmModelError(f"Drake cannot load it: {str(e).splitlines()[0]}") from None
    except ValueError as e:
        raise ArmModelError(f"holds {'no' if 'unpack' in str(e) else 'more than one'} model") from None
    return instance


def _frames(plant, instance):
    """The names of the model's own frames: its bodies' and those the file
    names (not the joint frames Drake makes, nor the model frame)."""
    joint_frames = set()
    for j in plant.GetJointIndices(instance):
        joint = plant.get_joint(j)
        joint_frames |= {joint.frame_on_parent().index(), joint.frame_on_child().index()}
    bodies = {plant.get_body(b).body_frame().index() for b in plant.GetBodyIndices(instance)}
    frames = [plant.get_frame(f) for f in plant.GetFrameIndices(instance)]
    return sorted(f.name() for f in frames
                  if (f.index() in bodies or f.index() not in joint_frames) and not f.name().startswith("__"))


def _chain(plant, instance, tool_body):
    """(root body, chain joints base outward, the other moving joints) of an unfinalized plant."""
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    inboard = {j.child_body().index(): j for j in joints}
    roots = [plant.get_body(b) for b in plant.GetBodyIndices(instance) if b not in inboard]
    if len(roots) != 1:
        raise ArmModelError(f"has {len(roots)} root bodies ({[b.name() for b in roots]}); an arm has one, its base")
    chain, body = [], tool_body
    while body.index() in inboard:
        joint = inboard[body.index()]
        chain.append(joint)
        body = joint.parent_body()
    chain = [j for j in reversed(chain) if _moving(j)]
    if not chain:
        raise ArmModelError(f"has no joint between its base {roots[0].name()!r} and the tool frame")
    on_chain = {j.index() for j in chain}
    others = [j for j in joints if _moving(j) and j.index() not in on_chain]
    return roots[0], chain, others


class ArmModel:
    """One arm's model file, its chain found (module docstring).

    Args:
        url: the model (``package://coop/...``, ``package://example-robot-data/...``
            or a path).
        tool_frame: the frame of the model the grasp frame is fixed to.
        tool_offset: X_TG as (x, y, z, roll, pitch, yaw); None or empty: none.

    Raises:
        ModelNotFoundError: no such file (or package).
        ToolFrameError: the model has no frame ``tool_frame``.
        ArmModelError: the file does not parse, or is not a serial arm.
    """

    def __init__(self, url, *, tool_frame, tool_offset=None):
        self.url = str(url)
        self.path = model_files.resolve(url)
        self.format = model_files.file_format(self.path)
        self.tool_frame = tool_frame
        offset = np.zeros(6) if tool_offset is None or len(tool_offset) == 0 else np.asarray(tool_offset, float)
        self.X_TG = RigidTransform(RollPitchYaw(offset[3:]), offset[:3])
        efforts = model_text.joint_efforts(self.path)
        scratch = MultibodyPlant(0.0)
        instance = _parse(scratch, model_text.treated_text(self.path, name="arm", visuals=False), self.format)
        if not scratch.HasFrameNamed(tool_frame, instance):
            raise ToolFrameError(f"is not a frame of {self.url} (its frames: {', '.join(_frames(scratch, instance))})")
        root, chain, others = _chain(scratch, instance, scratch.GetFrameByName(tool_frame, instance).body())
        if scratch.HasBodyNamed(SENSOR_BODY, instance) or scratch.HasJointNamed(SENSOR_JOINT, instance):
            raise ArmModelError(f"already has a {SENSOR_BODY!r} body or {SENSOR_JOINT!r} joint; the station "
                                "adds the wrist sensor itself (leave it out of the file)")
        self.base_link = root.name()
        self.joint_names = tuple(j.name() for j in chain)
        self.welded_joints = tuple(j.name() for j in others)
        self._efforts = {name: efforts.get(name, math.inf) for name in self.joint_names}
        self._texts = {}
        self._regressors = {}
        plant = self.make_plant(name="arm")
        self.pinocchio, joints = pinocchio_model(plant, plant.GetModelInstanceByName("arm"),
                                                 plant.GetBodyByName(self.base_link))
        if tuple(j.name() for j in joints) != self.joint_names:
            raise ArmModelError(f"its joints {[j.name() for j in joints]} are not one chain to the tool frame "
                                f"({list(self.joint_names)})")
        self.pinocchio.name = self.url

    @property
    def num_joints(self):
        return len(self.joint_names)

    @property
    def position_limits(self):
        """(lower, upper) of the chain's joints (rad or m; ±inf where the file has none), copies."""
        return np.array(self.pinocchio.lowerPositionLimit), np.array(self.pinocchio.upperPositionLimit)

    @property
    def effort_limits(self):
        """The actuators' effort limits (N m or N; inf where unlimited)."""
        return np.array(self.pinocchio.effortLimit)

    def text(self, *, name, visuals):
        """The treated model text of an arm named ``name`` (model_text.py)."""
        key = (name, visuals)
        if key not in self._texts:
            self._texts[key] = model_text.treated_text(self.path, name=name, weld=self.welded_joints,
                                                       visuals=visuals)
        return self._texts[key]

    def add_to(self, plant, *, name, X_WB, parser=None, visuals=True):
        """Adds the arm to an unfinalized ``plant`` (module docstring): the
        treated text, the sensor body welded at the grasp frame, the base
        welded to the world at ``X_WB``, an actuator for each chain joint
        without one. Returns the model instance.

        The sensor is added before the base weld, as a sensor inside the file
        would be: the plant's joints are then numbered as a file's.
        """
        instance = _parse(plant, self.text(name=name, visuals=visuals), self.format, parser)
        tool = plant.GetFrameByName(self.tool_frame, instance)
        if not self.X_TG.IsExactlyIdentity():
            tool = plant.AddFrame(FixedOffsetFrame(GRASP_MOUNT, tool, self.X_TG))
        sensor = plant.AddRigidBody(SENSOR_BODY, instance, SpatialInertia.Zero())
        plant.AddJoint(WeldJoint(SENSOR_JOINT, tool, sensor.body_frame(), RigidTransform()))
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(self.base_link, instance), X_WB)
        # (GetJointActuatorIndices answers only once the plant is finalized.)
        actuators = [plant.get_joint_actuator(JointActuatorIndex(a)) for a in range(plant.num_actuators())]
        actuated = {a.joint().name() for a in actuators if a.model_instance() == instance}
        for joint_name in self.joint_names:
            if joint_name not in actuated:
                plant.AddJointActuator(f"{joint_name}_actuator", plant.GetJointByName(joint_name, instance),
                                       self._efforts[joint_name])
        return instance

    def make_plant(self, *, name, X_WB=None, time_step=0.0):
        """A finalized plant of this arm alone, base welded at X_WB (identity
        if None), no geometry: the model an arm's own controller has of its
        arm (nothing of the others).

        Raises:
            ArmModelError: its actuation is not one actuator per chain joint in q's order.
        """
        plant = MultibodyPlant(time_step)
        self.add_to(plant, name=name, X_WB=RigidTransform() if X_WB is None else X_WB, visuals=False)
        plant.Finalize()
        n = len(self.joint_names)
        if plant.num_positions() != n or plant.num_actuators() != n or not np.array_equal(
                plant.MakeActuationMatrix(), np.eye(n)):
            raise ArmModelError(f"gives {plant.num_positions()} positions and {plant.num_actuators()} actuators "
                                f"for the {n} joints of its chain {list(self.joint_names)}")
        return plant

    def cached(self, key, make):
        """A per-model cache (the regressors by base orientation, arm_kind.py):
        ``make()`` once per ``key``."""
        if key not in self._regressors:
            self._regressors[key] = make()
        return self._regressors[key]

