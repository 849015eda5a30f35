"""Scenario loading: named scenarios, overrides, and clear errors."""

import pytest

from coopmanip.diagrams.scenario import ScenarioError, load_scenario, named_scenarios
from coopmanip.diagrams.simulate import preflight, run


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
        ("{controller: {type: pid}}", "controller.type"),
        ("{controller: {internal_force: [1, 2]}}", "controller.internal_force"),
        ("{arms: [{name: a}, {name: a, base: [0.12, 0]}]}", "arms[1].name"),
    ],
)
def test_bad_values_name_the_field(text, field):
    with pytest.raises(ScenarioError, match=field.replace("[", r"\[").replace("]", r"\]")):
        load_scenario(text=text)


def test_unreachable_pose_names_the_arm():
    s = load_scenario(text="{object: {initial_pose: [0.0, 0.4, 0.0]}}")
    with pytest.raises(ScenarioError, match=r"arm_a.*out of reach"):
        preflight(s)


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
