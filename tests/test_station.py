"""The station: ports, closure at t = 0, and the physics of hold and none."""

import numpy as np
import pytest

from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.diagrams.station.station import MakeStation

G = 9.81


def test_ports_and_initial_closure():
    scenario = load_scenario()
    station, model = MakeStation(scenario)
    for arm in scenario.arm_names():
        assert station.GetInputPort(f"{arm}.actuation").size() == 3
        assert station.GetOutputPort(f"{arm}.state_estimated").size() == 6
        assert station.GetOutputPort(f"{arm}.wrench_measured").size() == 3
    assert station.GetOutputPort("object.state_estimated").size() == 6
    context = station.CreateDefaultContext()
    np.testing.assert_allclose(
        station.GetOutputPort("object.state_estimated").Eval(context)[:3], scenario.object.initial_pose
    )
    plant = model.plant
    plant_context = plant.GetMyContextFromRoot(context)
    for arm in scenario.arms:
        sensor = plant.GetFrameByName("wrist_sensor", model.arm_instances[arm.name])
        grasp = plant.GetFrameByName(f"{arm.name}_grasp")
        X = sensor.CalcPose(plant_context, grasp)
        assert np.linalg.norm(X.translation()) < 1e-12
        assert np.linalg.norm(X.rotation().matrix() - np.eye(3)) < 1e-12


def _hold(text="", duration=2.0):
    scenario = load_scenario(text=[
        f"{{duration: {duration}, controller: {{type: hold}}, trajectory: {{type: hold}}}}", text
    ])
    log, summary, _ = run(scenario)
    return scenario, log, summary


@pytest.mark.parametrize("mass_text", ["", "{object: {mass: 0.2}}"], ids=["50g", "200g"])
def test_hold_keeps_still_and_forces_carry_the_weight(mass_text):
    scenario, log, summary = _hold(mass_text)
    assert summary["max_grasp_violation_m"] < 10e-6
    assert summary["object_max_distance_from_start_m"] < 0.1e-3
    vertical = sum(log[f"{arm}.wrench_measured"][-1, 1] for arm in scenario.arm_names())
    weight = scenario.object.mass * G
    assert vertical == pytest.approx(weight, rel=0.01)


def test_hold_squeeze_shows_in_the_wrist_readings():
    f = 2.0
    _scenario, log, summary = _hold(f"{{controller: {{internal_force: {{arm_a: [{f}, 0, 0], arm_b: [{-f}, 0, 0]}}}}}}")
    F_a = log["arm_a.wrench_measured"][-1]
    F_b = log["arm_b.wrench_measured"][-1]
    # Along the grasp axis (x): arm A pushes +f, arm B -f; their difference is 2f.
    assert F_a[0] == pytest.approx(f, rel=0.01)
    assert F_b[0] == pytest.approx(-f, rel=0.01)
    assert F_a[0] - F_b[0] == pytest.approx(2 * f, rel=0.01)
    assert summary["max_grasp_violation_m"] < 10e-6


def test_none_falls_together():
    scenario = load_scenario(text="{duration: 1.0, controller: {type: none}}")
    log, summary, _ = run(scenario)
    drop = scenario.object.initial_pose[1] - log["object.state_estimated"][:, 1].min()
    assert drop > 0.05
    assert summary["max_grasp_violation_m"] < 1e-3


def test_three_arms_hold():
    scenario = load_scenario(name="three_arms_hold")
    assert len(scenario.arms) == 3
    log, summary, _ = run(scenario)
    assert summary["max_grasp_violation_m"] < 10e-6
    assert summary["object_max_distance_from_start_m"] < 0.1e-3
    vertical = sum(log[f"{arm}.wrench_measured"][-1, 1] for arm in scenario.arm_names())
    assert vertical == pytest.approx(scenario.object.mass * G, rel=0.01)
