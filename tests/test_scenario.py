"""Scenario loading: named scenarios, overrides, and clear errors."""

import copy
import dataclasses as dc
import pickle
import typing

import pytest
import yaml
from pydrake.common.yaml import yaml_load_typed

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import (
    SCENARIO_DIR,
    Scenario,
    load_scenario_texts,
    named_scenarios,
    per_arm,
    scenario_data,
    stacked_per_arm,
)
from coopmanip.diagrams.config.typed_yaml import fields_of, is_struct, plain_data
from coopmanip.diagrams.controllers.registry import controller_for, section_types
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


# --- the typed reader: every bad type named, Drake's loader's semantics ----------------


def _wrong_types(schema, default, at=()):
    """[(segments, wrong value)] for every field under ``at`` (of type
    ``schema``, holding ``default``): a word for a number or a bool, a list
    for a string, a scalar for a list, a map or a struct; then the same one
    level down, in a list's first entry and a map's entry for arm_a."""
    origin = typing.get_origin(schema)
    if schema in (float, int, bool):
        return [(at, "fast")]
    if schema is str:
        return [(at, [1, 2])]
    cases = [(at, 5)] if at else []
    if origin is list:
        (item,) = typing.get_args(schema)
        return cases + _wrong_types(item, item() if is_struct(item) else None, (*at, 0))
    if origin is dict:
        return cases + _wrong_types(typing.get_args(schema)[1], None, (*at, "arm_a"))
    for name, field in fields_of(schema).items():
        if field.metadata.get("sections"):  # the controllers' sections, inline
            for key, section in default.sections.items():
                cases += _wrong_types(type(section), section, (*at, key))
        else:
            cases += _wrong_types(field.type, getattr(default, name), (*at, name))
    return cases


def _dotted(segments):
    return "".join(f"[{s}]" if isinstance(s, int) else f".{s}" for s in segments).lstrip(".")


def _yaml_at(segments, value):
    for s in reversed(segments):
        value = [value] if isinstance(s, int) else {s: value}
    return yaml.safe_dump(value, default_flow_style=True, width=1 << 16).strip()


def with_sections():
    """A Scenario() with every registered controller's default section (what
    the loader starts a file from)."""
    return load_scenario_texts([], section_types=section_types())


def every_wrongly_typed_field():
    """[(dotted path, scenario text)] over the whole schema."""
    return [(_dotted(at), _yaml_at(at, value)) for at, value in _wrong_types(Scenario, with_sections())]


def test_every_field_of_the_schema_given_a_wrong_type_is_named_by_its_dotted_path():
    cases = every_wrongly_typed_field()
    paths = {p for p, _ in cases}
    # Every section is walked: Drake's plant config, the arms, the three
    # controller sections and their nested ones, the faults' records.
    for expected in ("plant.time_step", "plant.contact_model", "arms[0].grasp.position[0]", "object.mass",
                     "controller.internal_force.arm_a[0]", "controller.kawasaki.robust.arm_bound",
                     "controller.choi.schedule.approach_offset.arm_a", "controller.hold.arm_damping",
                     "faults.inject[0].size", "faults.detection.fallback_checks[0]", "visualization.record",
                     "log_period", "controller.kawasaki"):
        assert expected in paths, expected
    assert len(cases) > 150  # 162 when written
    for path, text in cases:
        with pytest.raises(ScenarioError) as caught:
            load_scenario(text=text)
        message = str(caught.value)
        assert caught.value.field == path, (text, message)
        assert message.startswith(f"{path}: expected "), (text, message)
        assert "\n" not in message and "(in --scenario-text)" in message


@pytest.mark.parametrize("text, message", [
    ("{controller: {kawasaki: {rho: fast}}}", "controller.kawasaki.rho: expected a number, got 'fast'"),
    # The count is the task space's m (PLANAR.m = 3, SPATIAL.m = 6) for the scenario being loaded.
    ("{controller: {kawasaki: {arm_gain: 500}}}", "controller.kawasaki.arm_gain: expected a list of 3 numbers, got 500"),
    ("{task_space: spatial, controller: {kawasaki: {arm_gain: 500}}}",
     "controller.kawasaki.arm_gain: expected a list of 6 numbers, got 500"),
    ("{controller: {kawasaki: {object_adaptation_gain: 1}}}",
     "controller.kawasaki.object_adaptation_gain: expected a list of 2 numbers, got 1"),
    ("{controller: {internal_force: {arm_b: [0, fast, 0]}}}",
     "controller.internal_force.arm_b[1]: expected a number, got 'fast'"),
    ("{sensors: {wrench_bias: 0.1}}", "sensors.wrench_bias: expected a map from arm names to lists of 3 numbers"),
    ("{trajectory: {revolutions: 2.5}}", "trajectory.revolutions: expected a whole number, got 2.5"),
])
def test_a_type_error_says_what_was_expected(text, message):
    with pytest.raises(ScenarioError) as caught:
        load_scenario(text=text)
    assert str(caught.value).startswith(message), str(caught.value)


def test_the_spatial_counts_follow_the_scenario_file():
    with pytest.raises(ScenarioError, match=r"arm_gain: expected a list of 6 numbers, got 500"):
        load_scenario(name="spatial_kawasaki", text="{controller: {kawasaki: {arm_gain: 500}}}")


def _drake_load(name, schema, default, data):
    """Drake's yaml_load_typed of ``{name: data}`` into a one-field dataclass
    holding ``default``."""
    holder = dc.make_dataclass("Holder", [(name, schema, dc.field(default_factory=lambda: copy.deepcopy(default)))])
    return getattr(yaml_load_typed(schema=holder, data=yaml.safe_dump({name: data})), name)


@pytest.mark.parametrize("name", named_scenarios())
def test_the_reader_reads_every_shipped_scenario_as_drakes_loader_does(name):
    """The same values as pydrake's yaml_load_typed (which the reader
    replaced) gives each section of the file: lists replaced, maps updated,
    PyYAML's '5e-4' strings read as numbers, list entries from defaults."""
    data = yaml.safe_load((SCENARIO_DIR / f"{name}.yaml").read_text())
    mine = load_scenario(name=name)
    default = with_sections()
    for key, value in data.items():
        if key == "controller":
            for field, sub in value.items():
                if field in default.controller.sections:
                    schema = type(default.controller.sections[field])
                    want = _drake_load(field, schema, default.controller.sections[field], sub)
                else:
                    schema = fields_of(type(default.controller))[field].type
                    want = _drake_load(field, schema, getattr(default.controller, field), sub)
                assert plain_data(getattr(mine.controller, field), schema) == plain_data(want, schema), field
            continue
        schema = fields_of(Scenario)[key].type
        want = _drake_load(key, schema, getattr(default, key), value)
        assert plain_data(getattr(mine, key), schema) == plain_data(want, schema), key


def test_the_readers_merge_semantics():
    base = load_scenario(text="{controller: {internal_force: {arm_a: [0, 1, 0]}}, sensors: {wrench_bias: "
                              "{all: [0.1, 0, 0]}}}")
    s = load_scenario(text=["{controller: {internal_force: {arm_a: [0, 1, 0]}}}",
                            "{controller: {internal_force: {arm_b: [0, -1, 0]}, control_period: 1e-3}}",
                            "{controller: {kawasaki: {arm_gain: [1, 2, 3]}}, trajectory: {revolutions: 2.0}}"])
    # A map given updates the map; a list given replaces it.
    assert s.controller.internal_force == {"arm_a": [0.0, 1.0, 0.0], "arm_b": [0.0, -1.0, 0.0]}
    assert s.controller.kawasaki.arm_gain == [1.0, 2.0, 3.0]
    # PyYAML reads 1e-3 as a string: a number to the reader; a whole float is an int.
    assert s.controller.control_period == 1e-3 and isinstance(s.controller.control_period, float)
    assert s.trajectory.revolutions == 2 and isinstance(s.trajectory.revolutions, int)
    assert base.sensors.wrench_bias == {"all": [0.1, 0.0, 0.0]}
    # A list of structs: each entry starts from the dataclass's defaults.
    arms = load_scenario(text="{arms: [{name: a}, {name: b, base: [0.12, 0]}]}").arms
    assert arms[1].model == Scenario().arms[0].model and arms[1].base == [0.12, 0.0]


def test_a_scenario_with_its_sections_copies_pickles_and_compares():
    s = load_scenario(name="spatial_kawasaki")
    for other in (copy.deepcopy(s), pickle.loads(pickle.dumps(s))):
        assert scenario_data(other) == scenario_data(s)
        assert other.controller.kawasaki is not s.controller.kawasaki
        assert other.controller.kawasaki.arm_gain == s.controller.kawasaki.arm_gain
    # Attribute access reads and writes the section itself.
    s.controller.kawasaki.rho = 7.0
    assert s.controller.sections["kawasaki"].rho == 7.0
    s.controller.hold = type(s.controller.hold)(arm_damping=2.0)
    assert s.controller.sections["hold"].arm_damping == 2.0 and "hold" not in vars(s.controller)
    with pytest.raises(AttributeError, match="no field or section 'kawasak'"):
        s.controller.kawasak  # noqa: B018 - the attribute access is the test
