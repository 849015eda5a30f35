"""Every model file parses and steps; the closed-form kinematics match Drake's."""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from coopmanip.diagrams.config.scenario import Scenario
from coopmanip.diagrams.station.station import MODELS_DIR, MakeArmPlant, make_parser
from coopmanip.systems.arms.planar_arm import PlanarArm, link_lengths_from_plant
from coopmanip.systems.common.task_space import PLANAR

MODEL_FILES = sorted(p.relative_to(MODELS_DIR) for p in MODELS_DIR.rglob("*.sdf"))
# docs/scenarios.md: the paper's link lengths (m).
PAPER_LENGTHS = {"arm_a": (0.1039, 0.09, 0.071), "arm_b": (0.08, 0.1344, 0.0463)}


@pytest.mark.parametrize("relative", MODEL_FILES, ids=str)
def test_model_parses_and_steps(relative):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=5e-4)
    (_instance,) = make_parser(plant).AddModels(str(MODELS_DIR / relative))
    plant.Finalize()
    assert plant.num_bodies() > 1
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    if plant.num_actuated_dofs():
        plant.get_actuation_input_port().FixValue(plant_context, np.zeros(plant.num_actuated_dofs()))
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.01)
    assert np.all(np.isfinite(plant.GetPositions(plant_context)))


@pytest.mark.parametrize("arm", Scenario().arms, ids=lambda a: a.name)
def test_arm_model_numbers(arm):
    plant = MakeArmPlant(arm, PLANAR)
    instance = plant.GetModelInstanceByName(arm.name)
    base, lengths = link_lengths_from_plant(plant, instance)
    np.testing.assert_allclose(lengths, PAPER_LENGTHS[arm.name], atol=1e-12)
    np.testing.assert_allclose(base, arm.base, atol=1e-12)
    context = plant.CreateDefaultContext()
    H = plant.CalcMassMatrix(context)
    # Reflected rotor inertia 0.02 kg m^2 on each joint (docs/scenarios.md): the
    # diagonal is at least that, and H minus it is the links' own inertia.
    assert np.all(np.diag(H) > 0.02)
    for j in range(3):
        joint = plant.GetJointByName(f"joint{j + 1}", instance)
        assert joint.default_damping() == pytest.approx(0.005)


@pytest.mark.parametrize("arm", Scenario().arms, ids=lambda a: a.name)
def test_closed_form_kinematics_match_drake(arm):
    plant = MakeArmPlant(arm, PLANAR)
    instance = plant.GetModelInstanceByName(arm.name)
    kin = PlanarArm(*link_lengths_from_plant(plant, instance))
    frame = plant.GetFrameByName("wrist_sensor", instance)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(1)
    for _ in range(10):
        q, v = rng.uniform(-math.pi, math.pi, 3), rng.normal(size=3)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        X = frame.CalcPoseInWorld(context)
        r = kin.forward(q)
        np.testing.assert_allclose(r[:2], X.translation()[[0, 2]], atol=1e-12)
        np.testing.assert_allclose(
            X.rotation().matrix(),
            np.array([[math.cos(r[2]), 0, -math.sin(r[2])], [0, 1, 0], [math.sin(r[2]), 0, math.cos(r[2])]]),
            atol=1e-12,
        )
        Jw = plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, frame, [0, 0, 0], plant.world_frame(), plant.world_frame()
        )
        # Task rows: v_x, v_z and the rate about -y.
        J_drake = np.vstack([Jw[3], Jw[5], -Jw[1]])
        np.testing.assert_allclose(kin.jacobian(q), J_drake, atol=1e-12)
        # J' v is the bias acceleration of the frame.
        A_bias = plant.CalcBiasSpatialAcceleration(
            context, JacobianWrtVariable.kV, frame, [0, 0, 0], plant.world_frame(), plant.world_frame()
        )
        bias = np.array([A_bias.translational()[0], A_bias.translational()[2], -A_bias.rotational()[1]])
        np.testing.assert_allclose(kin.jacobian_dot(q, v) @ v, bias, atol=1e-12)


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_inverse_kinematics_round_trip(elbow):
    kin = PlanarArm(base=(-0.12, 0.0), lengths=PAPER_LENGTHS["arm_a"])
    pose = np.array([-0.022, 0.12, 0.3])
    q = kin.closed_form_inverse(pose, elbow=elbow)
    np.testing.assert_allclose(kin.forward(q), pose, atol=1e-12)
    elbow_z = kin.joint_positions(q)[1, 1]
    wrist = kin.joint_positions(q)[2]
    # Height of the base-to-wrist line at the elbow's x.
    elbow_x = kin.joint_positions(q)[1, 0]
    line_z = (wrist[1] - kin.base[1]) / (wrist[0] - kin.base[0]) * (elbow_x - kin.base[0]) + kin.base[1]
    assert (elbow_z > line_z) == (elbow == "up")


def test_inverse_kinematics_refuses_unreachable_and_singular():
    from coopmanip.systems.arms.planar_arm import KinematicsError

    kin = PlanarArm(base=(0.0, 0.0), lengths=(0.1, 0.1, 0.05))
    with pytest.raises(KinematicsError, match="out of reach"):
        kin.closed_form_inverse([0.5, 0.0, 0.0])
    with pytest.raises(KinematicsError, match="singularity"):
        kin.closed_form_inverse([0.24999, 0.0, 0.0])
