"""Test helper (not a test module): the Franka Panda of example-robot-data as the tests of the
redundant laws read it, until the arm kind (systems/arms/, "arms as data") owns the treatment.

As systems/arms/ur5_model.py does for the UR5 (docs/redundant_arms.md, "The Panda"): the
``<collision>`` and ``<visual>`` elements dropped, the two prismatic finger joints welded
closed (their 15 g each stay in the model), and a 0.05 kg wrist sensor body welded at
``panda_hand_tcp``, its frame the grasp frame (tool z axis out of the hand). Pinocchio
builds the model from this text with a fixed base (7 joints).
"""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio

from coopmanip.systems.arms import ur5_model

PANDA_URDF = "robots/panda_description/urdf/panda.urdf"
GRASP_LINK = "panda_hand_tcp"
SENSOR_BODY = ur5_model.SENSOR_BODY
# The middle of the Panda's joint ranges (rad): its nominal posture here.
LOWER = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
UPPER = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])


def panda_urdf_text(*, name="panda", sensor_mass=ur5_model.SENSOR_MASS):
    root = ET.parse(ur5_model.package_path() / PANDA_URDF).getroot()
    root.set("name", name)
    for link in root.findall("link"):
        for tag in ("collision", "visual"):
            for element in link.findall(tag):
                link.remove(element)
    for joint in root.findall("joint"):
        if joint.get("type") == "prismatic":
            joint.set("type", "fixed")
            for tag in ("axis", "limit", "mimic", "dynamics"):
                for element in joint.findall(tag):
                    joint.remove(element)
    ixx, iyy, izz = ur5_model.sensor_inertia(sensor_mass)
    sensor = ET.SubElement(root, "link", name=SENSOR_BODY)
    inertial = ET.SubElement(sensor, "inertial")
    ET.SubElement(inertial, "mass", value=repr(float(sensor_mass)))
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "inertia", ixx=repr(ixx), iyy=repr(iyy), izz=repr(izz), ixy="0", ixz="0", iyz="0")
    weld = ET.SubElement(root, "joint", name=ur5_model.SENSOR_JOINT, type="fixed")
    ET.SubElement(weld, "parent", link=GRASP_LINK)
    ET.SubElement(weld, "child", link=SENSOR_BODY)
    ET.SubElement(weld, "origin", xyz="0 0 0", rpy="0 0 0")
    return ET.tostring(root, encoding="unicode")


def pinocchio_model(text):
    model = pinocchio.buildModelFromXML(text)
    assert model.nq == model.nv == 7
    return model


def mass_matrix(model, data, q):
    H = pinocchio.crba(model, data, np.asarray(q, dtype=float))
    return np.triu(H) + np.triu(H, 1).T


def random_configurations(seed, count, *, inset=0.2):
    """Joint positions drawn inside the limits (``inset`` rad from each)."""
    rng = np.random.default_rng(seed)
    return [rng.uniform(LOWER + inset, UPPER - inset) for _ in range(count)]
