"""The UR5 arm of the spatial case, from the installed ``example-robot-data`` package.

The URDF is not copied into the repository: ``ur5_urdf_path()`` finds
``robots/ur_description/urdf/ur5_robot.urdf`` among the files of the installed
distribution (``importlib.metadata``), under its
``cmeel.prefix/share/example-robot-data`` folder, and ``ur5_urdf_text()``
makes a Drake-loadable copy in memory (docs/scenarios.md, spatial reference
scenario; models/ur5/README.md):

- the ``<collision>`` elements are dropped: Drake 1.51.1's scene graph
  refuses the UR5's collision meshes (Drake issue #19408), and the
  cooperative task needs no contact;
- the ``world`` link and ``world_joint`` are removed, so the caller welds
  ``base_link`` where the scenario puts the arm (``add_ur5``);
- the Gazebo plug-in elements are dropped (nothing reads them);
- a wrist force/torque sensor body ``wrist_sensor`` (0.05 kg) is welded to
  ``tool0`` by the fixed joint ``wrist_ft``; its frame is the grasp frame
  (tool z axis into the object). It is in the text, not added afterwards, so
  that Drake's plant and Pinocchio's model (systems/arms/pinocchio_regressor.py),
  both read from this text, carry the same inertias: the controller's model
  must include the sensor body.

Mesh paths ``package://example-robot-data/...`` resolve through a package map
entry pointing at the share folder (``package_path()``). The ``<transmission>``
elements stay: Drake makes one actuator per joint from them, with the URDF's
effort limits (150 N·m shoulder and elbow, 28 N·m wrist).
"""

import importlib.metadata
import xml.etree.ElementTree as ET
from pathlib import Path

from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from coopmanip.systems.common.errors import ModelNotFoundError

DISTRIBUTION = "example-robot-data"
# The name the URDFs' package:// URIs use.
PACKAGE_NAME = "example-robot-data"
SHARE_FOLDER = "cmeel.prefix/share/example-robot-data"
UR5_URDF = "robots/ur_description/urdf/ur5_robot.urdf"
BASE_LINK = "base_link"
TOOL_FRAME = "tool0"
SENSOR_BODY = "wrist_sensor"
SENSOR_JOINT = "wrist_ft"
# docs/conventions.md, spatial case: a small sensor body at tool0.
SENSOR_MASS = 0.05
# Its inertia: a solid disc of this radius and thickness about tool0, axis
# along the tool z axis (its centre of mass at the grasp frame's origin).
SENSOR_RADIUS = 0.03
SENSOR_THICKNESS = 0.02
JOINT_NAMES = (
    "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
    "wrist_1_joint", "wrist_2_joint", "wrist_3_joint",
)


def _distribution():
    try:
        return importlib.metadata.distribution(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise ModelNotFoundError(
            f"the UR5 model comes from the Python package {DISTRIBUTION!r}, which is not installed "
            f"(pip install {DISTRIBUTION})"
        ) from None


def package_path():
    """The folder that ``package://example-robot-data/`` stands for."""
    dist = _distribution()
    path = Path(dist.locate_file(SHARE_FOLDER))
    if not (path / "robots").is_dir():
        raise ModelNotFoundError(f"{DISTRIBUTION} {dist.version} has no {SHARE_FOLDER}/robots folder")
    return path


def ur5_urdf_path():
    """The installed ``ur5_robot.urdf`` (found among the distribution's files)."""
    dist = _distribution()
    wanted = f"{SHARE_FOLDER}/{UR5_URDF}"
    for f in dist.files or []:
        if str(f.as_posix()) == wanted:
            return Path(dist.locate_file(f))
    raise ModelNotFoundError(f"{DISTRIBUTION} {dist.version} does not list {wanted}")


def sensor_inertia(mass=SENSOR_MASS):
    """(ixx, iyy, izz) of the sensor disc about its centre, z its axis."""
    r, t = SENSOR_RADIUS, SENSOR_THICKNESS
    transverse = mass * (3 * r * r + t * t) / 12.0
    return transverse, transverse, mass * r * r / 2.0


def ur5_urdf_text(*, name="ur5", sensor_mass=SENSOR_MASS, visuals=True):
    """The UR5 URDF as Drake and Pinocchio should read it (module docstring).

    Args:
        name: the robot's name, which Drake uses as the model instance name
            (two arms in one plant need two names).
        sensor_mass: mass of the wrist sensor body welded at tool0 (0 for a
            massless one).
        visuals: False drops the visual meshes too (a model for computation
            only, e.g. a controller's plant).

    Returns:
        The URDF text.
    """
    root = ET.parse(ur5_urdf_path()).getroot()
    root.set("name", name)
    for gazebo in root.findall("gazebo"):
        root.remove(gazebo)
    for link in root.findall("link"):
        for tag in ("collision",) if visuals else ("collision", "visual"):
            for element in link.findall(tag):
                link.remove(element)
        if link.get("name") == "world":
            root.remove(link)
    for joint in root.findall("joint"):
        if joint.get("name") == "world_joint":
            root.remove(joint)
    if not any(link.get("name") == TOOL_FRAME for link in root.findall("link")):
        raise ModelNotFoundError(f"{ur5_urdf_path()} has no {TOOL_FRAME} link to put the sensor on")
    ixx, iyy, izz = sensor_inertia(sensor_mass)
    sensor = ET.SubElement(root, "link", name=SENSOR_BODY)
    inertial = ET.SubElement(sensor, "inertial")
    ET.SubElement(inertial, "mass", value=repr(float(sensor_mass)))
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "inertia", ixx=repr(ixx), iyy=repr(iyy), izz=repr(izz), ixy="0", ixz="0", iyz="0")
    weld = ET.SubElement(root, "joint", name=SENSOR_JOINT, type="fixed")
    ET.SubElement(weld, "parent", link=TOOL_FRAME)
    ET.SubElement(weld, "child", link=SENSOR_BODY)
    ET.SubElement(weld, "origin", xyz="0 0 0", rpy="0 0 0")
    return ET.tostring(root, encoding="unicode")


def make_parser(plant):
    """A Parser for ``plant`` that resolves ``package://example-robot-data/``."""
    parser = Parser(plant)
    add_package(parser)
    return parser


def add_package(parser):
    """Adds the ``example-robot-data`` entry to a parser's package map (once)."""
    packages = parser.package_map()
    if not packages.Contains(PACKAGE_NAME):
        packages.Add(PACKAGE_NAME, str(package_path()))


def add_ur5(plant, *, name="ur5", X_WB=None, parser=None, sensor_mass=SENSOR_MASS, visuals=True):
    """Adds one UR5 to an unfinalized plant, ``base_link`` welded to the world at X_WB.

    Args:
        plant: the MultibodyPlant (not finalized).
        name: model instance name.
        X_WB: pose of ``base_link`` in the world (identity if None).
        parser: a Parser of ``plant`` to use (its package map gets the
            example-robot-data entry); None makes one.
        sensor_mass, visuals: as ``ur5_urdf_text``.

    Returns:
        The model instance index.
    """
    if parser is None:
        parser = make_parser(plant)
    else:
        add_package(parser)
    (instance,) = parser.AddModelsFromString(
        ur5_urdf_text(name=name, sensor_mass=sensor_mass, visuals=visuals), "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_LINK, instance),
                     RigidTransform() if X_WB is None else X_WB)
    return instance


def make_ur5_plant(*, X_WB=None, time_step=0.0, sensor_mass=SENSOR_MASS):
    """A finalized plant of one UR5 alone (no geometry), welded at X_WB: the
    model an arm's own controller has of its arm."""
    plant = MultibodyPlant(time_step)
    add_ur5(plant, X_WB=X_WB, sensor_mass=sensor_mass, visuals=False)
    plant.Finalize()
    return plant
