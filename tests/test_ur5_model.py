"""The UR5 of the spatial case (systems/arms/ur5_model.py): found in the installed
example-robot-data, loaded into Drake, and physically what the URDF says."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from coopmanip.systems.arms import ur5_model

# The URDF's link masses, base_link to wrist_3_link (robots/ur_description/urdf/ur5_robot.urdf).
URDF_MASSES = (4.0, 3.7, 8.393, 2.275, 1.219, 1.219, 0.1879)


def test_urdf_is_found_in_the_installed_package():
    path = ur5_model.ur5_urdf_path()
    assert path.is_file()
    assert path.as_posix().endswith(
        "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
    assert (ur5_model.package_path() / "robots/ur_description/meshes/ur5/visual/base.dae").is_file()


def test_text_is_what_drake_can_load():
    root = ET.fromstring(ur5_model.ur5_urdf_text(name="arm_a"))
    assert root.get("name") == "arm_a"
    assert root.findall(".//collision") == []
    assert [link for link in root.findall("link") if link.get("name") == "world"] == []
    assert [j for j in root.findall("joint") if j.get("name") == "world_joint"] == []
    assert len(root.findall(".//visual")) == 7
    (weld,) = [j for j in root.findall("joint") if j.get("name") == ur5_model.SENSOR_JOINT]
    assert weld.get("type") == "fixed" and weld.find("parent").get("link") == "tool0"
    assert ET.fromstring(ur5_model.ur5_urdf_text(visuals=False)).findall(".//visual") == []


def test_two_arms_build_with_their_visuals():
    """The spatial reference set-up's two bases (docs/scenarios.md)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.001)
    bases = {
        "arm_a": RigidTransform(RollPitchYaw(0, 0, np.pi / 2), [0, -0.55, 0]),
        "arm_b": RigidTransform(RollPitchYaw(0, 0, -np.pi / 2), [0, 0.55, 0]),
    }
    parser = ur5_model.make_parser(plant)
    instances = {name: ur5_model.add_ur5(plant, name=name, X_WB=X, parser=parser) for name, X in bases.items()}
    plant.Finalize()
    assert plant.num_positions() == 12 and plant.num_actuators() == 12
    assert scene_graph.model_inspector().num_geometries() == 14
    context = plant.CreateDefaultContext()
    for name, instance in instances.items():
        X = plant.GetFrameByName("base_link", instance).CalcPoseInWorld(context)
        assert X.IsNearlyEqualTo(bases[name], 1e-15)


@pytest.fixture(scope="module")
def arm():
    """One UR5 on a discrete (SAP) plant at 1 ms, as the spatial station will have it."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.001)
    ur5_model.add_ur5(plant)
    plant.Finalize()
    diagram = builder.Build()
    return diagram, plant


def test_plant_has_the_urdf_inertias_and_the_sensor(arm):
    _, plant = arm
    context = plant.CreateDefaultContext()
    assert plant.CalcTotalMass(context) == pytest.approx(sum(URDF_MASSES) + ur5_model.SENSOR_MASS, abs=1e-12)
    sensor = plant.GetBodyByName(ur5_model.SENSOR_BODY)
    assert sensor.default_mass() == ur5_model.SENSOR_MASS
    X_TS = plant.CalcRelativeTransform(context, plant.GetFrameByName("tool0"), sensor.body_frame())
    assert X_TS.IsNearlyEqualTo(RigidTransform(), 1e-15)
    limits = [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    assert limits == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    assert [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()] == list(
        ur5_model.JOINT_NAMES)


def _step(arm, q0, torque, duration):
    diagram, plant = arm
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, q0)
    plant.get_actuation_input_port().FixValue(plant_context, torque)
    simulator.AdvanceTo(duration)
    return plant.GetPositions(plant_context)


Q0 = np.array([0.3, -1.0, 1.5, -0.5, 1.2, 0.4])


def test_holds_under_gravity_compensation(arm):
    _, plant = arm
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, Q0)
    torque = -plant.CalcGravityGeneralizedForces(context)
    # Within the effort limits, so the plant applies it unclipped.
    assert np.all(np.abs(torque) < [150, 150, 150, 28, 28, 28])
    q = _step(arm, Q0, torque, 0.5)
    # An unstable equilibrium left from exact rest: only round-off moves it.
    np.testing.assert_allclose(q, Q0, atol=1e-8)


def test_falls_as_its_mass_matrix_says(arm):
    """Unactuated, from rest: after N steps of h the discrete plant has moved
    by h² q̈₀ N (N + 1) / 2 (semi-implicit Euler at constant q̈₀ = H⁻¹ τ_g)."""
    _, plant = arm
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, Q0)
    qdd = np.linalg.solve(plant.CalcMassMatrix(context), plant.CalcGravityGeneralizedForces(context))
    h, N = 0.001, 20
    q = _step(arm, Q0, np.zeros(6), N * h)
    # q̈ changes over 20 ms as the arm moves: 2 % of the displacement.
    np.testing.assert_allclose(q - Q0, h * h * qdd * N * (N + 1) / 2, rtol=2e-2, atol=1e-6)
    assert np.abs(q - Q0).max() > 1e-3


def test_controller_plant_is_continuous_and_geometry_free():
    plant = ur5_model.make_ur5_plant()
    assert isinstance(plant, MultibodyPlant) and plant.time_step() == 0.0
    assert plant.num_positions() == 6 and plant.is_finalized()
