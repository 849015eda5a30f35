"""Scenario loading: named scenarios, overrides, and clear errors."""

import pytest

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import Scenario, named_scenarios, per_arm, stacked_per_arm
from coopmanip.diagrams.controllers.registry import controller_for
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run


def test_default_is_the_paper_experiment():
    s = load_scenario()
    assert s.name == "kawasaki_experiment"
    assert s.object.mass == 0.05
    assert s.plant.time_step == 5e-4
    assert [a.name for a in s.arms] == ["arm_a", "arm_b"]
    assert [a.grasp.position for a in s.arms] == [[-0.022, 0.0], [0.022, 0.0]]


def test_text_overrides_file():
    s = load_scenario(text="{object: {mass: 0.1}, duration: 1.5}")
    assert s.object.mass == 0.1 and s.duration == 1.5


@pytest.mark.parametrize(
    "text, field",
    [
        ("{objet: {mass: 1}}", "objet"),
        ("{object: {mass: -0.05}}", "object.mass"),
        ("{object: {mass: abc}}", "abc"),
        ("{arms: [{name: arm_a}]}", "arms"),
        ("{plant: {time_step: 0}}", "plant.time_step"),
        ("{controller: {internal_force: [1, 2]}}", "controller.internal_force"),
        ("{arms: [{name: a}, {name: a, base: [0.12, 0]}]}", "arms[1].name"),
    ],
)
def test_bad_values_name_the_field(text, field):
    with pytest.raises(ScenarioError, match=field.replace("[", r"\[").replace("]", r"\]")):
        load_scenario(text=text)


def test_an_unknown_controller_is_refused_by_the_registry_with_the_nearest_name():
    # The schema cannot know what is registered: the registry says, as the
    # scenario loads, and again at the build for a scenario made in code.
    with pytest.raises(ScenarioError, match=r"controller\.type.*did you mean 'kawasaki'"):
        load_scenario(text="{controller: {type: kawasak}}")
    s = Scenario()
    s.controller.type = "kawasak"
    with pytest.raises(ScenarioError, match=r"controller\.type.*did you mean 'kawasaki'"):
        controller_for(s)
    with pytest.raises(ScenarioError, match=r"controller\.type"):
        MakeCooperativeDiagram(s)


def test_unreachable_pose_names_the_arm():
    s = load_scenario(text="{object: {initial_pose: [0.0, 0.4, 0.0]}}")
    # The build checks the start pose before anything runs.
    with pytest.raises(ScenarioError, match=r"arm_a.*out of reach"):
        MakeCooperativeDiagram(s)


@pytest.mark.parametrize(
    "text, old, new",
    [
        ("{controller: {hold_damping: 1}}", "controller.hold_damping", "controller.hold.arm_damping"),
        ("{controller: {hold_stiffness: 1}}", "controller.hold_stiffness", "controller.hold.arm_stiffness"),
        ("{controller: {mode: open}}", "controller.mode", "controller.choi.mode"),
        ("{controller: {object_stiffness: [1, 1, 1]}}", "controller.object_stiffness",
         "controller.choi.object_stiffness"),
    ],
)
def test_an_old_style_key_names_the_new_one(text, old, new):
    with pytest.raises(ScenarioError) as caught:
        load_scenario(text=text)
    assert caught.value.field == old
    assert f"'{new}'" in str(caught.value)


@pytest.mark.parametrize(
    "text, field",
    [
        ("{controller: {internal_force: [1, 0, 0, -1, 0, 0]}}", "controller.internal_force"),
        ("{sensors: {wrench_noise_std: [0.1, 0.1, 0.001]}}", "sensors.wrench_noise_std"),
        ("{sensors: {wrench_bias: [0.1, 0.1, 0.001]}}", "sensors.wrench_bias"),
        ("{actuators: {torque_limit: [1, 1, 1]}}", "actuators.torque_limit"),
        ("{plant_friction: {coulomb: [0.1, 0.1, 0.1]}}", "plant_friction.coulomb"),
        ("{controller: {choi: {schedule: {approach_offset: [0.1, 0.1, 0.1]}}}}",
         "controller.choi.schedule.approach_offset"),
    ],
)
def test_a_list_where_a_map_is_expected_is_refused(text, field):
    with pytest.raises(ScenarioError, match="map keyed by arm name") as caught:
        load_scenario(text=text)
    assert caught.value.field == field


def test_per_arm_maps():
    names = ["arm_a", "arm_b", "arm_c"]
    values = per_arm({"all": [1, 2, 3], "arm_b": [4, 5, 6]}, names)
    assert [values[n].tolist() for n in names] == [[1, 2, 3], [4, 5, 6], [1, 2, 3]]
    assert per_arm({"arm_a": [1, 2, 3]}, names)["arm_c"] is None
    assert stacked_per_arm({"arm_b": [4, 5, 6]}, names, 3).tolist() == [0, 0, 0, 4, 5, 6, 0, 0, 0]
    s = load_scenario(text="{sensors: {wrench_bias: {all: [0.1, 0, 0], arm_b: [0, 0.2, 0]}}}")
    bias = per_arm(s.sensors.wrench_bias, s.arm_names())
    assert bias["arm_a"].tolist() == [0.1, 0, 0] and bias["arm_b"].tolist() == [0, 0.2, 0]
    with pytest.raises(ScenarioError, match=r"sensors\.wrench_bias\.arm_z"):
        load_scenario(text="{sensors: {wrench_bias: {arm_z: [0.1, 0, 0]}}}")


def test_unknown_named_scenario():
    with pytest.raises(ScenarioError, match="no such named scenario"):
        load_scenario(name="nope")


@pytest.mark.parametrize("name", named_scenarios())
def test_every_named_scenario_smoke_runs(name):
    s = load_scenario(name=name, text="{duration: 0.05}")
    log, summary, _ = run(s)
    assert log["time"][-1] == pytest.approx(0.05, abs=1e-3)
    # None: an open-chain run that never grasps.
    assert summary["max_grasp_violation_m"] is None or summary["max_grasp_violation_m"] < 1e-4
