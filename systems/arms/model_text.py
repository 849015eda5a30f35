"""An arm's model file as Drake and the arm kind read it: the text, treated in memory.

The file is never copied or changed on disk. ``treated_text`` reads it
(URDF or SDFormat) and returns the text the station parses, for any serial
arm (docs/adding_an_arm.md):

- its name (URDF ``<robot name>``, SDFormat ``<model name>``) set to the
  arm's, which Drake uses as the model instance name: two arms of one model
  in one plant need two names;
- every ``<collision>`` dropped: Drake 1.51.1's scene graph refuses the
  ``.stl`` collision meshes of the UR, Panda and xArm files (Drake issue
  #19408), and the cooperative task needs no contact (the grasp is a weld);
  with ``visuals=False`` the ``<visual>`` elements too (a model for
  computation only);
- a ``world`` link and the joints from it removed (URDF; SDFormat joints
  whose parent is ``world``): the station welds the base itself, where the
  scenario puts it;
- ``<gazebo>`` and ``<ros2_control>`` dropped (nothing here reads them), and
  what Drake 1.51.1 ignores with a warning on every parse: a URDF
  ``<mechanicalReduction>`` (Drake's gear ratio stays 1) and the
  ``friction`` of a joint's ``<dynamics>`` (the xArm7 file has both; the
  simulated arm is the same without them, docs/adding_an_arm.md);
- the joints named in ``weld`` turned into fixed joints at their zero
  position, their ``<axis>``, ``<limit>``, ``<mimic>``, ``<dynamics>``,
  ``<safety_controller>`` and ``<calibration>`` dropped (and their URDF
  ``<transmission>``): the joints off the chain from the base to the grasp
  frame, such as the Panda's fingers, whose masses stay in the model;
- relative mesh paths made absolute against the file's folder (a text
  parsed from memory has no folder of its own).

``joint_efforts`` reads the joints' effort limits, for the actuators the arm
model adds to joints the file gives none (the Panda's URDF has no
``<transmission>``; systems/arms/arm_model.py).
"""

import math
import xml.etree.ElementTree as ET
from pathlib import Path

from coopmanip.systems.arms.model_files import file_format
from coopmanip.systems.common.errors import ArmModelError

WORLD = "world"
# Children of a joint that a fixed joint does not have.
_MOVING_JOINT_PARTS = ("axis", "axis2", "limit", "mimic", "dynamics", "safety_controller", "calibration")
_IGNORED = ("gazebo", "ros2_control")


def parse(path):
    """The XML root of a model file.

    Raises:
        ArmModelError: the file is not well-formed XML, or not a URDF
            ``<robot>`` / an SDFormat ``<sdf>`` with one ``<model>``.
    """
    try:
        # The file's own namespace prefixes are kept on output: Drake finds
        # its extensions by the prefix (``drake:rotor_inertia``), not the URI.
        for _, (prefix, uri) in ET.iterparse(path, events=("start-ns",)):
            ET.register_namespace(prefix, uri)
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError, UnicodeDecodeError, ValueError) as e:
        raise ArmModelError(f"does not parse as XML ({e})") from None
    expected = {"urdf": "robot", "sdf": "sdf"}[file_format(path)]
    if root.tag != expected:
        raise ArmModelError(f"is not a {file_format(path).upper()} file (its root element is <{root.tag}>, "
                            f"not <{expected}>)")
    if expected == "sdf" and len(root.findall("model")) != 1:
        raise ArmModelError(f"must hold one <model>, not {len(root.findall('model'))}")
    return root


def treated_text(path, *, name, weld=(), visuals=True):
    """The model text the station parses (module docstring).

    Args:
        path: the model file (systems/arms/model_files.py ``resolve``).
        name: the arm's name (the model instance name).
        weld: names of joints to turn into fixed joints.
        visuals: keep the ``<visual>`` elements.

    Returns:
        The text, in the file's format.
    """
    root = parse(path)
    folder = Path(path).resolve().parent
    if root.tag == "robot":
        _treat_urdf(root, name=name, weld=set(weld), visuals=visuals, folder=folder)
    else:
        _treat_sdf(root, name=name, weld=set(weld), visuals=visuals, folder=folder)
    return ET.tostring(root, encoding="unicode")


def joint_efforts(path):
    """{joint name: effort limit} of every joint the file limits (N m or N;
    ``math.inf`` where the file gives none or a negative one)."""
    root = parse(path)
    out = {}
    if root.tag == "robot":
        for joint in root.findall("joint"):
            limit = joint.find("limit")
            effort = None if limit is None else limit.get("effort")
            out[joint.get("name")] = _effort(effort)
    else:
        for joint in root.find("model").iter("joint"):
            out[joint.get("name")] = _effort(joint.findtext("axis/limit/effort"))
    return out


def _effort(value):
    try:
        effort = float(value)
    except (TypeError, ValueError):
        return math.inf
    return effort if effort > 0 else math.inf


def _drop(parent, tags):
    for tag in tags:
        for element in parent.findall(tag):
            parent.remove(element)


def _absolute(uri, folder):
    """A mesh path made absolute against ``folder``; URLs and absolute paths as they are."""
    if not uri or "://" in uri or Path(uri).is_absolute():
        return uri
    return str(folder / uri)


def _treat_urdf(root, *, name, weld, visuals, folder):
    root.set("name", name)
    _drop(root, _IGNORED)
    for link in root.findall("link"):
        if link.get("name") == WORLD:
            root.remove(link)
            continue
        _drop(link, ("collision",) if visuals else ("collision", "visual"))
    for joint in root.findall("joint"):
        parent = joint.find("parent")
        if parent is not None and parent.get("link") == WORLD:
            root.remove(joint)
        elif joint.get("name") in weld:
            joint.set("type", "fixed")
            _drop(joint, _MOVING_JOINT_PARTS)
    for transmission in root.findall("transmission"):
        if any(j.get("name") in weld for j in transmission.findall("joint")):
            root.remove(transmission)
    for dynamics in root.iter("dynamics"):
        dynamics.attrib.pop("friction", None)
    for actuator in root.iter("actuator"):
        _drop(actuator, ("mechanicalReduction",))
    for mesh in root.iter("mesh"):
        mesh.set("filename", _absolute(mesh.get("filename"), folder))


def _treat_sdf(root, *, name, weld, visuals, folder):
    model = root.find("model")
    model.set("name", name)
    _drop(model, _IGNORED)
    for link in model.findall("link"):
        _drop(link, ("collision",) if visuals else ("collision", "visual"))
    for joint in model.findall("joint"):
        if joint.findtext("parent", "").strip() == WORLD:
            model.remove(joint)
        elif joint.get("name") in weld:
            joint.set("type", "fixed")
            _drop(joint, _MOVING_JOINT_PARTS)
    for uri in model.iter("uri"):
        uri.text = _absolute((uri.text or "").strip(), folder)
