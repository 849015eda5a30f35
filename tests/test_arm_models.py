"""Arm model files as data (systems/arms/model_files.py, model_text.py, arm_model.py): any
serial arm from its URDF or SDFormat file, found, treated in memory and loaded into Drake with
its base welded, a massless wrist sensor at its grasp frame and an actuator per joint.

The arms: the project's planar arms (SDFormat), the UR3, UR5 and UR10 (URDFs with a ``world``
joint and transmissions), the Franka Panda (a floating base, no transmissions, two prismatic
fingers) and the xArm7 (a ``world`` joint, seven transmissions), all of the installed
example-robot-data 6.0.0. Joint counts, limits and efforts are the files' (read here from the
XML independently of the loader). Bad input names what is wrong."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from coopmanip.systems.arms import model_files, model_text
from coopmanip.systems.arms.arm_model import SENSOR_BODY, SENSOR_JOINT, ArmModel, ToolFrameError
from coopmanip.systems.common.errors import ArmModelError, ModelNotFoundError

ROBOTS = "package://example-robot-data/robots/"
UR = ROBOTS + "ur_description/urdf/{}_robot.urdf"
PANDA = ROBOTS + "panda_description/urdf/panda.urdf"
XARM7 = ROBOTS + "xarm_description/urdf/xarm7.urdf"
UR_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
             "wrist_3_joint")
# (model, tool frame, joint names, base link, welded joints).
ARMS = {
    "arm_a": ("package://coop/arms/arm_a.sdf", "tool0", ("joint1", "joint2", "joint3"), "base", ()),
    "ur3": (UR.format("ur3"), "tool0", UR_JOINTS, "base_link", ()),
    "ur5": (UR.format("ur5"), "tool0", UR_JOINTS, "base_link", ()),
    "ur10": (UR.format("ur10"), "tool0", UR_JOINTS, "base_link", ()),
    "panda": (PANDA, "panda_hand_tcp", tuple(f"panda_joint{j}" for j in range(1, 8)), "panda_link0",
              ("panda_finger_joint1", "panda_finger_joint2")),
    "xarm7": (XARM7, "link7", tuple(f"joint{j}" for j in range(1, 8)), "link_base", ()),
}


def urdf_limits(url, joints):
    """(lower, upper, effort) of ``joints`` read straight from the URDF."""
    root = ET.parse(model_files.resolve(url)).getroot()
    by_name = {j.get("name"): j.find("limit") for j in root.findall("joint")}
    return tuple(np.array([float(by_name[j].get(key)) for j in joints]) for key in ("lower", "upper", "effort"))


def urdf_total_mass(url):
    root = ET.parse(model_files.resolve(url)).getroot()
    return sum(float(link.find("inertial/mass").get("value")) for link in root.findall("link")
               if link.find("inertial") is not None)


@pytest.fixture(scope="module", params=list(ARMS))
def loaded(request):
    url, tool, joints, base, welded = ARMS[request.param]
    return request.param, ArmModel(url, tool_frame=tool), joints, base, welded


def test_each_arm_loads_with_its_chain_limits_and_actuators(loaded):
    """The chain, joint by joint, base outward; the limits and efforts the file
    gives (the planar SDFormat arms: none and 1000 N m); a plant with one
    actuator per joint in q's order, welded, nothing floating."""
    name, model, joints, base, welded = loaded
    assert model.joint_names == joints and model.num_joints == len(joints)
    assert model.base_link == base and model.welded_joints == welded
    lower, upper = model.position_limits
    if name == "arm_a":
        assert np.all(np.isinf(lower)) and np.all(np.isinf(upper))
        np.testing.assert_array_equal(model.effort_limits, [1000.0] * 3)
    else:
        lo, up, effort = urdf_limits(model.url, joints)
        np.testing.assert_array_equal(lower, lo)
        np.testing.assert_array_equal(upper, up)
        np.testing.assert_array_equal(model.effort_limits, effort)
    plant = model.make_plant(name="x")
    n = len(joints)
    assert plant.num_positions() == plant.num_velocities() == plant.num_actuators() == n
    np.testing.assert_array_equal(plant.MakeActuationMatrix(), np.eye(n))
    assert plant.time_step() == 0.0
    actuated = [plant.get_joint_actuator(a).joint().name() for a in plant.GetJointActuatorIndices()]
    assert actuated == list(joints)


def test_the_panda_and_the_xarm7_as_the_issue_measured():
    """The redundant arms of issue 18 as data: seven joints each; the Panda's
    floating base welded, its fingers welded with their 15 g each kept, one
    actuator added per joint (87 N m on joints 1-4, 12 on 5-7); the xArm7's
    own transmissions (50, 50, 30, 30, 30, 20, 20 N m) and damping."""
    panda = ArmModel(PANDA, tool_frame="panda_hand_tcp")
    np.testing.assert_array_equal(panda.position_limits[0], [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175,
                                                             -2.8973])
    np.testing.assert_array_equal(panda.position_limits[1], [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    np.testing.assert_array_equal(panda.effort_limits, [87.0] * 4 + [12.0] * 3)
    plant = panda.make_plant(name="panda")
    context = plant.CreateDefaultContext()
    # Every link of the file, fingers included, and the massless sensor.
    assert plant.CalcTotalMass(context) == pytest.approx(urdf_total_mass(PANDA), rel=1e-14)
    np.testing.assert_array_equal(np.array(panda.pinocchio.damping), [0.003] * 7)
    xarm = ArmModel(XARM7, tool_frame="link7")
    np.testing.assert_array_equal(xarm.effort_limits, [50.0, 50.0, 30.0, 30.0, 30.0, 20.0, 20.0])
    np.testing.assert_array_equal(np.array(xarm.pinocchio.damping), [10.0, 10.0, 5.0, 5.0, 5.0, 2.0, 2.0])
    assert xarm.make_plant(name="xarm").num_positions() == 7


def test_the_sensor_is_massless_and_welded_at_the_grasp_frame():
    """wrist_ft welds wrist_sensor at tool_frame + tool_offset; the plant's mass is the file's."""
    offset = [0.01, -0.02, 0.05, 0.1, -0.2, 0.3]
    model = ArmModel(UR.format("ur5"), tool_frame="tool0", tool_offset=offset)
    plant = model.make_plant(name="ur5", X_WB=RigidTransform(RollPitchYaw(0, 0, 1.0), [0.1, 0.2, 0.3]))
    context = plant.CreateDefaultContext()
    assert plant.CalcTotalMass(context) == pytest.approx(urdf_total_mass(UR.format("ur5")), rel=1e-14)
    sensor = plant.GetBodyByName(SENSOR_BODY)
    assert sensor.default_mass() == 0.0
    assert plant.GetJointByName(SENSOR_JOINT).child_body().index() == sensor.index()
    X_TG = plant.CalcRelativeTransform(context, plant.GetFrameByName("tool0"), sensor.body_frame())
    assert X_TG.IsNearlyEqualTo(RigidTransform(RollPitchYaw(offset[3:]), offset[:3]), 1e-15)


def test_the_treated_text_drops_collisions_the_world_joint_and_welds_off_chain_joints():
    path = model_files.resolve(PANDA)
    root = ET.fromstring(model_text.treated_text(path, name="left", weld=("panda_finger_joint1",
                                                                          "panda_finger_joint2")))
    assert root.get("name") == "left" and root.findall(".//collision") == []
    fingers = [j for j in root.findall("joint") if j.get("name").startswith("panda_finger")]
    assert [j.get("type") for j in fingers] == ["fixed", "fixed"]
    assert all(j.find("mimic") is None and j.find("axis") is None for j in fingers)
    assert len(root.findall(".//visual")) > 0
    assert ET.fromstring(model_text.treated_text(path, name="x", visuals=False)).findall(".//visual") == []
    ur = ET.fromstring(model_text.treated_text(model_files.resolve(UR.format("ur10")), name="ur10"))
    assert [x for x in ur.iter() if x.get("name") in ("world", "world_joint")] == []
    assert ur.findall("gazebo") == []
    xarm = ET.fromstring(model_text.treated_text(model_files.resolve(XARM7), name="x"))
    assert xarm.findall("ros2_control") == [] and list(xarm.iter("mechanicalReduction")) == []
    assert all("friction" not in d.attrib for d in xarm.iter("dynamics"))


def test_two_arms_of_one_model_build_with_their_visuals():
    """Two UR10s in one plant with a scene graph (the station's case): their
    names keep them apart, their visual meshes load, their bases are where welded."""
    model = ArmModel(UR.format("ur10"), tool_frame="tool0")
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.001)
    bases = {"left": RigidTransform(RollPitchYaw(0, 0, np.pi / 2), [0, -0.8, 0]),
             "right": RigidTransform(RollPitchYaw(0.1, 0, -np.pi / 2), [0, 0.8, 0.2])}
    instances = {name: model.add_to(plant, name=name, X_WB=X) for name, X in bases.items()}
    plant.Finalize()
    assert plant.num_positions() == 12 and plant.num_actuators() == 12
    assert scene_graph.model_inspector().num_geometries() == 14  # 7 visual meshes per arm
    context = plant.CreateDefaultContext()
    for name, instance in instances.items():
        X = plant.GetFrameByName("base_link", instance).CalcPoseInWorld(context)
        assert X.IsNearlyEqualTo(bases[name], 1e-15)


Q0 = np.array([0.3, -1.0, 1.5, -0.5, 1.2, 0.4])


@pytest.fixture(scope="module")
def discrete_ur5():
    """One UR5 on a discrete (SAP) plant at 1 ms, as the spatial station has it."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.001)
    ArmModel(UR.format("ur5"), tool_frame="tool0").add_to(plant, name="ur5", X_WB=RigidTransform())
    plant.Finalize()
    return builder.Build(), plant


def _step(arm, q0, torque, duration):
    diagram, plant = arm
    simulator = Simulator(diagram)
    plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(plant_context, q0)
    plant.get_actuation_input_port().FixValue(plant_context, torque)
    simulator.AdvanceTo(duration)
    return plant.GetPositions(plant_context)


def test_holds_under_gravity_compensation_and_falls_as_its_mass_matrix_says(discrete_ur5):
    """Gravity compensation holds the arm (an unstable equilibrium left from
    exact rest: only round-off moves it); unactuated from rest, after N steps
    of h it has moved by h² q̈₀ N (N + 1) / 2 (semi-implicit Euler, q̈₀ = H⁻¹ τ_g;
    q̈ changes over 20 ms as the arm moves: 2 % of the displacement)."""
    _, plant = discrete_ur5
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, Q0)
    torque = -plant.CalcGravityGeneralizedForces(context)
    assert np.all(np.abs(torque) < [150, 150, 150, 28, 28, 28])  # within the effort limits: unclipped
    np.testing.assert_allclose(_step(discrete_ur5, Q0, torque, 0.5), Q0, atol=1e-8)
    qdd = np.linalg.solve(plant.CalcMassMatrix(context), plant.CalcGravityGeneralizedForces(context))
    h, N = 0.001, 20
    q = _step(discrete_ur5, Q0, np.zeros(6), N * h)
    np.testing.assert_allclose(q - Q0, h * h * qdd * N * (N + 1) / 2, rtol=2e-2, atol=1e-6)
    assert np.abs(q - Q0).max() > 1e-3


def test_urls_and_paths_resolve(tmp_path):
    path = model_files.resolve(UR.format("ur5"))
    assert path.as_posix().endswith("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
    assert model_files.resolve(f"file://{path}") == path
    assert model_files.resolve(str(path)) == path
    assert model_files.resolve("package://coop/arms/arm_b.sdf") == model_files.coop_path() / "arms/arm_b.sdf"


@pytest.mark.parametrize("url, why", [
    ("package://coop/arms/no_such_arm.sdf", "no such file"),
    ("package://nowhere/arm.urdf", "names the package 'nowhere'"),
    ("package://coop/package.xml", "is not a model file"),
])
def test_a_missing_model_is_named(url, why):
    with pytest.raises(ModelNotFoundError, match=why):
        ArmModel(url, tool_frame="tool0")


def test_a_model_that_does_not_parse_or_is_not_an_arm_is_named(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ArmModelError, match="does not parse as XML"):
        ArmModel(broken, tool_frame="a")
    sdf_as_urdf = tmp_path / "wrong.urdf"
    sdf_as_urdf.write_text(model_files.resolve("package://coop/arms/arm_a.sdf").read_text())
    with pytest.raises(ArmModelError, match="is not a URDF file"):
        ArmModel(sdf_as_urdf, tool_frame="tool0")
    bad_joint = tmp_path / "bad_joint.urdf"
    bad_joint.write_text("<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
                         "<parent link='a'/><child link='nobody'/></joint></robot>")
    with pytest.raises(ArmModelError, match="Drake cannot load it"):
        ArmModel(bad_joint, tool_frame="b")
    two = tmp_path / "two_roots.urdf"
    two.write_text("<robot name='x'><link name='a'/><link name='b'/><link name='c'/>"
                   "<joint name='j' type='revolute'><parent link='a'/><child link='b'/><axis xyz='0 0 1'/>"
                   "<limit effort='1' lower='-1' upper='1' velocity='1'/></joint></robot>")
    with pytest.raises(ArmModelError, match="2 root bodies"):
        ArmModel(two, tool_frame="b")


def test_a_tool_frame_the_model_does_not_have_is_named():
    with pytest.raises(ToolFrameError, match="is not a frame of .*ur5_robot.urdf.*tool0"):
        ArmModel(UR.format("ur5"), tool_frame="gripper")


def test_a_model_with_its_own_sensor_body_is_refused(tmp_path):
    text = model_files.resolve(UR.format("ur3")).read_text().replace(
        "</robot>", "<link name='wrist_sensor'/><joint name='s' type='fixed'><parent link='tool0'/>"
        "<child link='wrist_sensor'/></joint></robot>")
    own = tmp_path / "ur3_with_sensor.urdf"
    own.write_text(text)
    with pytest.raises(ArmModelError, match="already has a 'wrist_sensor'"):
        ArmModel(own, tool_frame="tool0")


def test_effort_limits_default_to_none():
    assert math.isinf(model_text._effort(None)) and math.isinf(model_text._effort("-1"))
    assert model_text._effort("87.0") == 87.0
