"""The spatial station (docs/scenarios.md, spatial reference scenario): two UR5s
hold a 2 kg box. Ports and layouts, the start by inverse kinematics, the
physics of the hold (the wrist wrenches carry the weight share and the
squeeze, the box stays still), the grasp check, the replay's meshes, and the
errors that name the field or the arm."""

import base64
import re

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import JacobianWrtVariable

from coopmanip.diagrams.config.errors import DivergenceError, ScenarioError
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.controllers.hold import static_wrench_distribution
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run, simulate
from coopmanip.diagrams.station.arms import MakeArmPlant
from coopmanip.diagrams.station.station import MakeStation, grasp_errors
from coopmanip.systems.arms.arm_kind import ArmKind
from coopmanip.systems.arms.arm_model import ArmModel
from coopmanip.systems.common.errors import KinematicsError
from coopmanip.systems.common.rotations import rotation_vector, rpy_matrix
from coopmanip.systems.common.task_space import SPATIAL
from coopmanip.systems.hold.controller import HoldController

G = 9.81
MASS = 2.0
NAME = "spatial_hold"


def spatial(text=""):
    return load_scenario(name=NAME, text=text)


@pytest.fixture(scope="module")
def station():
    scenario = spatial()
    diagram, model = MakeStation(scenario)
    return scenario, diagram, model


@pytest.fixture(scope="module")
def hold_run():
    scenario = spatial()
    log, summary, built = run(scenario)
    return scenario, log, summary, built


def test_ports_have_the_spatial_sizes(station):
    scenario, diagram, model = station
    assert model.task_space is SPATIAL
    for arm in scenario.arm_names():
        assert diagram.GetInputPort(f"{arm}.actuation").size() == 6
        assert diagram.GetOutputPort(f"{arm}.state_estimated").size() == 12
        assert diagram.GetOutputPort(f"{arm}.wrench_measured").size() == 6
        assert model.arm_kinematics[arm].num_joints == 6
    assert diagram.GetOutputPort("object.state_estimated").size() == 12


def test_the_start_closes_every_grasp_by_inverse_kinematics(station):
    """At t = 0 each wrist sensor frame is on its grasp frame (Drake's plant,
    not the IK's own Pinocchio model), tool z into the box, elbow up."""
    scenario, diagram, model = station
    context = diagram.CreateDefaultContext()
    plant = model.plant
    plant_context = plant.GetMyContextFromRoot(context)
    for arm in scenario.arms:
        sensor = plant.GetFrameByName("wrist_sensor", model.arm_instances[arm.name])
        X = sensor.CalcPose(plant_context, plant.GetFrameByName(f"{arm.name}_grasp"))
        # IK converges to |e| < 1e-12; Drake and Pinocchio agree to 1e-14.
        assert np.linalg.norm(X.translation()) < 1e-11
        assert np.linalg.norm(rotation_vector(X.rotation())) < 1e-11
        # The tool z axis points from the grasped face to the box centre.
        z_W = sensor.CalcPoseInWorld(plant_context).rotation().matrix()[:, 2]
        inward = -np.sign(arm.grasp.position[1]) * np.array([0.0, 1.0, 0.0])
        np.testing.assert_allclose(z_W, inward, atol=1e-11)
        q0 = model.initial_positions[arm.name]
        # Elbow up: the upper arm raised (shoulder lift < 0), the forearm bent down.
        assert q0[1] < 0 < q0[2]
        singular = np.linalg.svd(model.arm_kinematics[arm.name].jacobian(q0), compute_uv=False)
        # cond(J) = 9.43 (docs/scenarios.md measured 9.5 at tool0).
        assert singular[0] / singular[-1] == pytest.approx(9.43, abs=0.05)
    # The bases face each other across the box: the two solutions coincide.
    np.testing.assert_allclose(model.initial_positions["arm_a"], model.initial_positions["arm_b"], atol=1e-10)
    state = diagram.GetOutputPort("object.state_estimated").Eval(context)
    np.testing.assert_allclose(state, np.r_[scenario.object.initial_pose, np.zeros(6)], atol=1e-15)


def test_object_state_is_position_rpy_then_the_twist_linear_first(station):
    """(p, rpy, v, w) from the free joint's (rpy, p, w, v), w the angular
    velocity in the world (Drake's own body velocity), not the angle rates."""
    _, diagram, model = station
    context = diagram.CreateDefaultContext()
    plant = model.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    rpy, p, w, v = [0.1, -0.2, 0.3], [0.05, -0.02, 0.41], [0.3, -0.1, 0.2], [0.01, 0.02, -0.03]
    plant.SetPositions(plant_context, model.object_instance, np.r_[rpy, p])
    plant.SetVelocities(plant_context, model.object_instance, np.r_[w, v])
    box = plant.GetBodyByName("block")
    X, V = box.EvalPoseInWorld(plant_context), box.EvalSpatialVelocityInWorld(plant_context)
    state = diagram.GetOutputPort("object.state_estimated").Eval(context)
    np.testing.assert_allclose(state[:3], X.translation(), atol=1e-15)
    np.testing.assert_allclose(state[3:6], RollPitchYaw(X.rotation()).vector(), atol=1e-15)
    np.testing.assert_allclose(state[6:], SPATIAL.from_drake_spatial_velocity(V), atol=1e-15)
    np.testing.assert_allclose(model.object_pose(plant_context), state[:6], atol=0)
    np.testing.assert_allclose(rpy_matrix(state[3:6]), X.rotation().matrix(), atol=1e-15)


def test_hold_keeps_the_box_still_and_each_wrist_carries_half_its_weight(hold_run):
    scenario, log, summary, _ = hold_run
    # Measured 0.13 um and 0.16 um over 2 s: the SAP welds' compliance under
    # 10 N, against the 5 mm guard.
    assert summary["max_grasp_violation_m"] < 1e-6
    assert summary["max_grasp_angle_violation_rad"] < 1e-9
    assert summary["object_max_distance_from_start_m"] < 1e-6
    weight_share = MASS * G / 2
    for arm in scenario.arm_names():
        F = log[f"{arm}.wrench_measured"][-1]
        # (f, n) force first: f_z up, the rest zero to the welds' residue
        # (measured 9.8100002 N and below 1e-6 N, N m).
        assert F[2] == pytest.approx(weight_share, rel=1e-5)
        assert np.abs(np.delete(F, 2)).max() < 1e-5
    assert summary["object_final_pose"][2] == pytest.approx(0.40, abs=1e-6)


def test_squeeze_and_internal_moment_show_in_the_wrist_readings():
    """Internal wrenches (K 17, in the null space of W): a 20 N squeeze along
    y and a 1 N m twist about y. Arm A on the -y face pushes +y; the moments
    are the last three entries."""
    f, n = 20.0, 1.0
    scenario = spatial("{duration: 1.0, controller: {internal_force: "
                       f"{{arm_a: [0, {f}, 0, 0, {n}, 0], arm_b: [0, {-f}, 0, 0, {-n}, 0]}}}}}}")
    log, summary, _ = run(scenario)
    F_a, F_b = log["arm_a.wrench_measured"][-1], log["arm_b.wrench_measured"][-1]
    # Measured to 3e-6 relative.
    np.testing.assert_allclose(F_a, [0, f, MASS * G / 2, 0, n, 0], atol=1e-4)
    np.testing.assert_allclose(F_b, [0, -f, MASS * G / 2, 0, -n, 0], atol=1e-4)
    assert summary["max_grasp_violation_m"] < 1e-6


def test_a_turned_start_is_held_too():
    """The box starts turned (roll 0.1, yaw 0.3 rad): the IK, the weight share
    through p_oci = R_o p_oci^O and the grasp check all take the rotation."""
    scenario = spatial("{duration: 0.5, object: {initial_pose: [0.02, 0.01, 0.42, 0.1, 0.0, 0.3]}}")
    F_d = static_wrench_distribution(scenario, G)
    np.testing.assert_allclose(F_d.sum(axis=0)[:3], [0, 0, MASS * G], atol=1e-12)
    log, summary, _ = run(scenario)
    assert summary["max_grasp_violation_m"] < 1e-6
    assert summary["object_max_distance_from_start_m"] < 1e-6
    total = log["arm_a.wrench_measured"][-1] + log["arm_b.wrench_measured"][-1]
    assert total[2] == pytest.approx(MASS * G, rel=1e-5)


def test_grasp_errors_see_a_displaced_and_turned_sensor(station):
    """station.grasp_errors against a sensor frame moved by a known offset:
    the object pose shifted by d and turned by a about z moves the grasp
    frame by R d-away and the angle by a."""
    scenario, _, model = station
    arm = scenario.arms[0]
    kin = model.arm_kinematics[arm.name]
    q0 = model.initial_positions[arm.name][None]
    pose = np.asarray(scenario.object.initial_pose, dtype=float)
    distance, angle = grasp_errors(SPATIAL, kin, model.grasp_frames[arm.name], q0, pose[None])
    assert distance[0] < 1e-12 and angle[0] < 1e-12
    shifted = pose + [0.003, -0.004, 0.0, 0.0, 0.0, 0.0]
    distance, angle = grasp_errors(SPATIAL, kin, model.grasp_frames[arm.name], q0, shifted[None])
    assert distance[0] == pytest.approx(0.005, abs=1e-12) and angle[0] < 1e-12
    turned = pose + [0, 0, 0, 0, 0, 0.01]
    distance, angle = grasp_errors(SPATIAL, kin, model.grasp_frames[arm.name], q0, turned[None])
    # The grasp point 0.15 m from the centre moves 0.15 * 2 sin(0.005).
    assert distance[0] == pytest.approx(0.15 * 2 * np.sin(0.005), rel=1e-9)
    assert angle[0] == pytest.approx(0.01, rel=1e-9)


def test_the_guard_checks_the_spatial_grasp():
    scenario = spatial("{duration: 0.2, guard: {max_grasp_violation: 1.0e-9}}")
    with pytest.raises(DivergenceError) as caught:
        run(scenario)
    assert caught.value.signal == "arm_a.grasp"
    assert "exceeds guard.max_grasp_violation" in str(caught.value)


def test_hold_controller_in_3d_is_gravity_plus_the_wrench_share(station):
    """tau = -tau_g + J^T F^d + K_p (q0 - q) - K_d v with tau_g from Drake's
    plant of the same UR5 and J Drake's Jacobian of the sensor frame, linear first."""
    scenario, _, model = station
    arm = scenario.arms[0]
    plant = MakeArmPlant(arm, SPATIAL)
    q0 = model.initial_positions[arm.name]
    F_d = np.array([0.5, -1.0, 9.81, 0.1, -0.2, 0.3])
    controller = HoldController(regressor=model.arm_kinds[arm.name].regressor,
                                kinematics=model.arm_kinematics[arm.name],
                                wrench_desired=F_d, q0=q0, stiffness=20.0, damping=2.0)
    assert controller.GetInputPort("estimated_state").size() == 12
    assert controller.GetOutputPort("actuation").size() == 6
    context = controller.CreateDefaultContext()
    q, v = q0 + 0.01 * np.arange(6), 0.1 * np.ones(6)
    controller.GetInputPort("estimated_state").FixValue(context, np.r_[q, v])
    tau = controller.GetOutputPort("actuation").Eval(context)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, q)
    sensor = plant.GetFrameByName("wrist_sensor")
    J = SPATIAL.select(plant.CalcJacobianSpatialVelocity(
        plant_context, JacobianWrtVariable.kV, sensor, np.zeros(3), plant.world_frame(), plant.world_frame()))
    expected = -plant.CalcGravityGeneralizedForces(plant_context) + J.T @ F_d + 20.0 * (q0 - q) - 2.0 * v
    # Pinocchio against Drake, gravity torques of ~30 N m: 1e-12 relative.
    np.testing.assert_allclose(tau, expected, atol=1e-10)


def test_the_replay_holds_every_ur5_mesh_and_the_box(tmp_path):
    scenario = spatial("{duration: 0.1}")
    simulate(scenario, out_dir=tmp_path / "out", progress=None)
    html = (tmp_path / "out" / "recording.html").read_text()
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    meshes = set()
    for blob in blobs:
        raw = base64.b64decode(blob)
        found = re.search(rb"/drake/visualizer/(\w+)/(\w+)/", raw[:400])
        if found and b"COLLADA" in raw:
            meshes.add((found.group(1).decode(), found.group(2).decode()))
    links = {"base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
             "wrist_3_link"}
    assert meshes == {(arm, link) for arm in ("arm_a", "arm_b") for link in links}
    assert any(b"/drake/visualizer/object/block/object/visual" in base64.b64decode(b)[:400] for b in blobs)


def test_spatial_arm_inverse_kinematics_refuses_limits_and_singularity(station):
    """The arm kind's one checked IK (the start's and the path check's):
    the solution, then refused for conditioning, for a joint limit (a model
    whose limits are tighter) and out of reach."""
    scenario, _, model = station
    kind = model.arm_kinds["arm_a"]
    target = kind.kinematics.pose(model.initial_positions["arm_a"])
    guess = scenario.arms[0].ik_guess
    q = kind.solve(target, guess=guess)
    np.testing.assert_allclose(q, model.initial_positions["arm_a"], atol=1e-12)
    with pytest.raises(KinematicsError, match="near-singular"):
        kind.solve(target, guess=guess, min_singular_value=0.5)
    tight_model = ArmModel(scenario.arms[0].model, tool_frame="tool0")
    tight_model.pinocchio.lowerPositionLimit, tight_model.pinocchio.upperPositionLimit = -np.ones(6), np.ones(6)
    tight = ArmKind(tight_model, name="tight", task_space=SPATIAL, base=scenario.arms[0].base, ik_guess=guess)
    with pytest.raises(KinematicsError, match=r"joint 2 \(shoulder_lift_joint\) .* past its limits"):
        tight.solve(target, guess=guess)
    with pytest.raises(KinematicsError, match="no solution"):
        kind.solve(RigidTransform([0.0, -0.55, 1.5]), guess=guess)


@pytest.mark.parametrize("text, field", [
    ("{arms: [{name: arm_a, base: [0, -0.55]}, {name: arm_b}]}", r"arms\[0\]\.base.*6 entries in the spatial"),
    ("{object: {initial_pose: [0, 0.4, 0]}}", r"object\.initial_pose.*6 entries"),
    # The box's y moment may be set (it is 0.0217 kg m^2), within its triangle inequality.
    ("{object: {inertia: 0.05}}", r"object\.inertia.*triangle inequality"),
    # Kawasaki runs in 3-D, but not with the planar experiment's 3-entry gains.
    ("{controller: {type: kawasaki}}", r"controller\.kawasaki\.arm_gain.*must have 6 entries"),
    ("{controller: {internal_force: {all: [1, 0, 0]}}}", r"controller\.internal_force\.all.*6 entries"),
    # The per-joint lists (torque limits, Coulomb friction) follow each arm's model: checked
    # when the station is built (tests/test_redundant_kawasaki_wired.py).
    ("{sensors: {object_pose_noise_std: [1e-5, 1e-5, 1e-4]}}", r"sensors\.object_pose_noise_std.*6 entries"),
])
def test_spatial_field_lengths_are_checked_by_name(text, field):
    with pytest.raises(ScenarioError, match=field):
        spatial(text)


def test_the_grasp_orientation_field_is_checked_for_each_task_space():
    with pytest.raises(ScenarioError, match=r"arms\[1\]\.grasp\.orientation.*3 entries"):
        spatial("{arms: [{name: arm_a, model: 'package://example-robot-data/robots/ur_description/urdf/"
                "ur5_robot.urdf', base: [0, -0.55, 0, 0, 0, 1.57], grasp: {position: [0, -0.15, 0], "
                "orientation: [0, 0, 0]}}, {name: arm_b, base: [0, 0.55, 0, 0, 0, -1.57], "
                "grasp: {position: [0, 0.15, 0]}}]}")
    with pytest.raises(ScenarioError, match=r"arms\[0\]\.grasp\.orientation.*0 entries in the planar"):
        load_scenario(text="{arms: [{name: a, grasp: {orientation: [0, 0, 0]}}, {name: b, base: [0.12, 0]}]}")


def test_an_unreachable_start_or_a_planar_model_names_the_arm():
    with pytest.raises(ScenarioError, match=r"arms\[0\] \(arm_a\).*no solution"):
        MakeStation(spatial("{object: {initial_pose: [0, 0, 1.4, 0, 0, 0]}}"))
    # A 3-joint planar arm cannot hold a pose in 3-D.
    with pytest.raises(ScenarioError, match=r"arms\[0\]\.model.*3 joints.*at least 6"):
        MakeStation(spatial("{arms: [{name: arm_a, model: 'package://coop/arms/arm_a.sdf', "
                            "base: [0, -0.55, 0, 0, 0, 1.57], grasp: {position: [0, -0.15, 0], "
                            "orientation: [1.57, 0, 3.14]}}, {name: arm_b, base: [0, 0.55, 0, 0, 0, -1.57], "
                            "grasp: {position: [0, 0.15, 0], orientation: [1.57, 0, 0]}}]}"))


def test_the_task_space_is_a_scenario_field():
    assert task_space_of(load_scenario()).name == "planar"
    assert task_space_of(spatial()) is SPATIAL
