"""The controller registry (diagrams/controllers/registry.py): a controller defined in
this file alone, registered under a name, gets its own YAML section
(``controller.joint_pd``, typed by its config dataclass and checked like the
shipped ones), runs through ``simulate()`` as the shipped ones do and holds
the block.

The controller: per arm, Drake's PidController (a joint PD about the start
configuration, from a ConstantVectorSource) plus Drake's InverseDynamics in
gravity-compensation mode on a model of the arm alone:
tau = -tau_g(q) + K_p (q_0 - q) - K_d q', K_p and K_d from its section.
Nothing carries the block's weight but the joint springs, so the block
settles where the chain's stiffness balances it: delta r_o = K_o^-1 (0, -m g,
0), with K_o = sum_i G_i^T K_p J_i^-T J_i^-1 G_i (G_i maps the object's
displacement to arm i's wrist).
"""

import dataclasses as dc
import json

import numpy as np
import pytest
import yaml
from pydrake.systems.controllers import InverseDynamics, PidController
from pydrake.systems.primitives import Adder, ConstantVectorSource

from coopmanip.diagrams.cli import main as cli
from coopmanip.diagrams.config.checks import finite_nonnegative, finite_positive
from coopmanip.diagrams.config.errors import EXIT_BAD_INPUT, ScenarioError
from coopmanip.diagrams.config.scenario import Scenario, scenario_data, scenario_yaml
from coopmanip.diagrams.controllers.base import Controller
from coopmanip.diagrams.controllers.registry import (
    CONTROLLERS,
    controller_for,
    register,
    section_types,
    unregister,
)
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import simulate
from coopmanip.diagrams.station.station import MakeStation
from coopmanip.systems.common.grasp import rotate_planar

# The section's defaults, and what the run below sets instead.
DEFAULT_KP, KP = 20.0, 50.0
DURATION = 0.2


@dc.dataclass
class JointPDConfig:
    # Joint stiffness K_p (N m/rad) and damping K_d (N m s/rad), every joint.
    stiffness: float = DEFAULT_KP
    damping: float = 1.0


class JointPD(Controller):
    """Joint PD about the start configuration with gravity compensation."""

    config_type = JointPDConfig

    def __init__(self):
        # InverseDynamics keeps a reference to its plant, not the plant:
        # the arm models live as long as the controller object.
        self._arm_plants = []

    def validate(self, scenario, config):
        field = f"controller.{scenario.controller.type}"
        finite_positive(f"{field}.stiffness", config.stiffness)
        finite_nonnegative(f"{field}.damping", config.damping)

    def label(self, scenario):
        return f"joint_pd/kp={self.config(scenario).stiffness:g}"

    def add_systems(self, builder, scenario, station, model):
        gains = self.config(scenario)
        kp, kd = gains.stiffness, gains.damping
        added = {}
        for arm in scenario.arms:
            name = arm.name
            q0 = model.initial_positions[name]
            n = len(q0)
            target = builder.AddNamedSystem(f"{name}.start", ConstantVectorSource(np.r_[q0, np.zeros(n)]))
            pd = builder.AddNamedSystem(f"{name}.pd", PidController(np.full(n, kp), np.zeros(n), np.full(n, kd)))
            self._arm_plants.append(model.arm_kinds[name].make_plant())
            gravity = builder.AddNamedSystem(
                f"{name}.gravity", InverseDynamics(self._arm_plants[-1],
                                                   InverseDynamics.InverseDynamicsMode.kGravityCompensation))
            total = builder.AddNamedSystem(f"{name}.controller", Adder(2, n))
            state = station.GetOutputPort(f"{name}.state_estimated")
            builder.Connect(state, pd.get_input_port_estimated_state())
            builder.Connect(target.get_output_port(), pd.get_input_port_desired_state())
            builder.Connect(state, gravity.get_input_port_estimated_state())
            builder.Connect(pd.get_output_port_control(), total.get_input_port(0))
            builder.Connect(gravity.get_output_port_generalized_force(), total.get_input_port(1))
            builder.Connect(total.get_output_port(), station.GetInputPort(f"{name}.actuation"))
            added[f"{name}.controller"] = total
            added[f"{name}.pd"] = pd
        return added

    def metrics(self, scenario, built, log):
        return {"max_joint_torque_Nm": float(np.abs(np.hstack(
            [log[f"{arm}.controller.sum"] for arm in scenario.arm_names()])).max())}

    def figures(self, scenario, built, log):
        def write(path):
            path.write_text(f"{len(log['time'])} samples\n")
        return {"joint_pd.txt": write}


def built_model(scenario):
    return MakeStation(scenario)[1]


def static_sag(scenario, model, stiffness):
    """delta r_o = K_o^-1 (0, -m g, 0): the object's displacement where the
    arms' joint springs K_p carry its weight (small displacements about the
    start, rigid grasp)."""
    theta = scenario.object.initial_pose[2]
    K_o = np.zeros((3, 3))
    for arm in scenario.arms:
        J_inv = np.linalg.inv(model.arm_kinematics[arm.name].jacobian(model.initial_positions[arm.name]))
        # d/dtheta of the grasp point's offset R(theta) p_oc, by central
        # difference (rotate_planar is exact to rounding).
        h = 1e-7
        d = (rotate_planar(theta + h, arm.grasp.position) - rotate_planar(theta - h, arm.grasp.position)) / (2 * h)
        G = np.array([[1.0, 0.0, d[0]], [0.0, 1.0, d[1]], [0.0, 0.0, 1.0]])
        K_o += G.T @ (stiffness * J_inv.T @ J_inv) @ G
    g = -model.plant.gravity_field().gravity_vector()[2]
    return np.linalg.solve(K_o, [0.0, -scenario.object.mass * g, 0.0])


@pytest.fixture
def joint_pd():
    register("joint_pd", JointPD())
    yield CONTROLLERS["joint_pd"]
    unregister("joint_pd")


RUN = (f"{{name: joint_pd_hold, duration: {DURATION}, trajectory: {{type: hold}}, visualization: {{record: false}}, "
       f"controller: {{type: joint_pd, joint_pd: {{stiffness: {KP}}}}}}}")


def test_a_controller_registered_from_outside_holds_the_block(tmp_path, joint_pd):
    scenario = load_scenario(text=RUN)
    assert controller_for(scenario) is joint_pd
    # Its section, typed by its dataclass, read in code as the shipped ones.
    assert scenario.controller.joint_pd == JointPDConfig(stiffness=KP, damping=1.0)
    out = tmp_path / "run"
    summary = simulate(scenario, out_dir=out, progress=None)
    assert summary["complete"] is True
    assert summary["controller"] == "joint_pd/kp=50"
    # The grasp holds as under the shipped hold controller (welds to
    # micrometres).
    assert summary["max_grasp_violation_m"] < 10e-6
    # The block settles (by 0.15 s, after an 8 % overshoot) where the joint
    # springs carry its weight: measured (-6.24 um, -23.39 um, -42.3 urad)
    # against the stiffness model's (-6.27, -22.64, -42.0); the 3 % more
    # sag is the SAP weld's own compliance in series with the springs.
    with np.load(out / "log.npz") as log:
        t = log["time"]
        r_o = log["object.state_estimated"][:, :3]
        tau = log["arm_a.controller.sum"]
    drift = r_o[-1] - r_o[0]
    # The springs are the section's K_p: the default's (20) would sag 2.5 times as far.
    assert drift == pytest.approx(static_sag(scenario, built_model(scenario), KP), rel=0.05)
    assert np.linalg.norm(r_o[t > 0.15, :2] - r_o[-1, :2], axis=1).max() < 0.05 * np.linalg.norm(drift[:2])
    assert summary["object_max_distance_from_start_m"] < 1.2 * np.linalg.norm(drift[:2])
    # The torque is mostly the gravity compensation, bounded by it plus the
    # PD's share of the weight (arm_b's joint 2 holds about 0.33 N m).
    assert 0.05 < summary["max_joint_torque_Nm"] < 1.0
    assert np.all(np.isfinite(tau))
    # The controller's own metric and figure are in the results.
    assert json.loads((out / "summary.json").read_text())["max_joint_torque_Nm"] == summary["max_joint_torque_Nm"]
    assert (out / "joint_pd.txt").read_text().split()[0] == str(len(r_o))
    # The resolved scenario in the folder holds the section, and reloads as it is.
    assert yaml.safe_load((out / "scenario.yaml").read_text())["controller"]["joint_pd"] == {
        "stiffness": KP, "damping": 1.0}
    assert scenario_data(load_scenario(filename=out / "scenario.yaml")) == scenario_data(scenario)


@pytest.mark.parametrize("section, field, words", [
    # A typo: by its dotted path, with the nearest name.
    ("{stifness: 50}", "controller.joint_pd.stifness", "did you mean 'stiffness'"),
    # A type error: what was expected.
    ("{stiffness: fast}", "controller.joint_pd.stiffness", "expected a number, got 'fast'"),
    ("{damping: [1, 2]}", "controller.joint_pd.damping", "expected a number, got [1, 2]"),
    ("5", "controller.joint_pd", "expected a mapping of fields, got 5"),
    # A bad value: the entry's own validation.
    ("{stiffness: -1}", "controller.joint_pd.stiffness", "must be a finite number > 0"),
    ("{damping: .nan}", "controller.joint_pd.damping", "must be a finite number >= 0"),
])
def test_its_section_is_checked_like_the_shipped_ones(joint_pd, section, field, words):
    with pytest.raises(ScenarioError) as caught:
        load_scenario(text=f"{{controller: {{type: joint_pd, joint_pd: {section}}}}}")
    assert caught.value.field == field
    assert words in str(caught.value)


def test_a_bad_section_exits_2_from_the_command_line_with_one_line(joint_pd, tmp_path, capsys):
    out = tmp_path / "run"
    code = cli.main(["simulate", "--scenario-text", "{controller: {type: joint_pd, joint_pd: {stiffness: -1}}}",
                     "--out", str(out)])
    assert code == EXIT_BAD_INPUT == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("coop: error: ") and "controller.joint_pd.stiffness" in line and "-1" in line
    assert not out.exists()


def test_only_the_selected_controllers_section_is_validated(joint_pd):
    # Typed (a word for a number is refused whoever runs) ...
    with pytest.raises(ScenarioError, match=r"controller\.joint_pd\.stiffness: expected a number"):
        load_scenario(text="{controller: {type: hold, joint_pd: {stiffness: fast}}}")
    # ... but its values are its controller's to check, when it runs.
    s = load_scenario(text="{controller: {type: hold, joint_pd: {stiffness: -1}}}")
    assert s.controller.joint_pd.stiffness == -1.0
    # So are the shipped ones': Kawasaki's planar 3-entry gains do not stop a
    # spatial hold, nor a 2-entry gain a planar one.
    load_scenario(name="spatial_hold")
    load_scenario(text="{controller: {type: hold, kawasaki: {arm_gain: [500, 500]}}}")
    with pytest.raises(ScenarioError, match=r"controller\.kawasaki\.arm_gain.*3 entries"):
        load_scenario(text="{controller: {type: kawasaki, kawasaki: {arm_gain: [500, 500]}}}")


class PlanarOnly(JointPD):
    task_spaces = ("planar",)


def test_an_entry_says_which_task_spaces_it_runs_in():
    register("planar_pd", PlanarOnly())
    try:
        assert load_scenario(text="{controller: {type: planar_pd}}").controller.planar_pd == JointPDConfig()
        with pytest.raises(ScenarioError, match=r"controller\.type.*planar_pd.*runs in the planar task space"):
            load_scenario(name="spatial_hold", text="{controller: {type: planar_pd}}")
    finally:
        unregister("planar_pd")


def test_unregistered_it_is_refused_by_name():
    register("joint_pd", JointPD())
    unregister("joint_pd")
    with pytest.raises(ScenarioError, match="controller.type.*joint_pd.*is not a controller"):
        load_scenario(text="{controller: {type: joint_pd}}")
    # Its section went with it.
    with pytest.raises(ScenarioError, match=r"controller\.joint_pd.*is not a field"):
        load_scenario(text="{controller: {joint_pd: {stiffness: 50}}}")
    s = Scenario()
    s.controller.type = "joint_pd"
    with pytest.raises(ScenarioError, match="controller.type.*joint_pd.*is not a controller"):
        controller_for(s)


def test_a_scenario_made_in_code_needs_the_loader_for_a_users_section(joint_pd):
    s = Scenario()
    s.controller.type = "joint_pd"
    with pytest.raises(ScenarioError, match=r"controller\.joint_pd.*load_scenario"):
        controller_for(s)
    s.controller.sections["joint_pd"] = JointPDConfig(stiffness=30.0)
    assert controller_for(s) is joint_pd and joint_pd.label(s) == "joint_pd/kp=30"


def test_a_controller_name_must_be_an_identifier():
    with pytest.raises(ValueError, match="identifier"):
        register("joint pd", JointPD())
    with pytest.raises(ValueError, match="shared field"):
        register("internal_force", JointPD())
    assert "joint pd" not in CONTROLLERS and "internal_force" not in CONTROLLERS


@dc.dataclass
class Untyped:
    gains: tuple = (1.0, 2.0)


@dc.dataclass
class NoDefault:
    gain: float


@pytest.mark.parametrize("config_type, words", [
    (Untyped, r"controller\.odd\.gains: the type .*tuple.* cannot be read"),
    (NoDefault, "needs a default"),
    (dict, "must be a dataclass"),
])
def test_a_section_the_yaml_cannot_hold_is_refused_at_registration(config_type, words):
    controller = JointPD()
    controller.config_type = config_type
    with pytest.raises(TypeError, match=words):
        register("odd", controller)
    assert "odd" not in CONTROLLERS


def test_a_loaded_scenario_has_every_registered_section_and_one_made_in_code_none():
    """The loader gives each registered controller its section, from its
    dataclass's defaults when the file has none; nothing outside the
    registry lists the controllers (a Scenario() made in code has no section)."""
    assert {name: type(c) for name, c in load_scenario().controller.sections.items()} == section_types()
    assert Scenario().controller.sections == {}
    with pytest.raises(AttributeError, match="no field or section 'kawasaki'"):
        _ = Scenario().controller.kawasaki


def test_a_users_section_dumps_and_reloads(joint_pd, tmp_path):
    s = load_scenario(text="{controller: {joint_pd: {stiffness: 7.5}}}")
    text = scenario_yaml(s)
    assert "joint_pd:\n    stiffness: 7.5\n    damping: 1.0\n" in text
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    assert scenario_data(load_scenario(filename=path)) == scenario_data(s)
