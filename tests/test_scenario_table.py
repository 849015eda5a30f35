"""Table-driven bad input: every case is a clear error (exit 2, one line
naming the field, nothing written) or a valid run, never a traceback.

The command line runs in-process (``diagrams.cli.main``), so an uncaught
exception fails the test with its traceback; test_cli.py runs a few cases
as a subprocess.
"""

import dataclasses as dc
import json
import re

import pytest
import yaml

from coopmanip.diagrams.cli import main as cli
from coopmanip.diagrams.config.scenario import SCENARIO_DIR, scenario_data
from coopmanip.diagrams.run.scenarios import load_scenario

OK = None  # a valid run

# (id, --scenario-text, the field the error names, or OK)
CASES = [
    # wrong types
    ("duration-string", "{duration: abc}", "duration"),
    ("duration-list", "{duration: [1, 2]}", "duration"),
    ("duration-null", "{duration: null}", "duration"),
    ("mass-string", "{object: {mass: heavy}}", "heavy"),
    ("arms-int", "{arms: 3}", "arms"),
    ("arms-null", "{arms: null}", "arms"),
    ("seed-float", "{sensors: {random_seed: 1.5}}", "random_seed"),
    ("noise-scalar", "{sensors: {wrench_noise_std: 0.1}}", "wrench_noise_std"),
    ("robust-type-int", "{controller: {kawasaki: {robust: {type: 3}}}}", "type"),
    ("revolutions-float", "{trajectory: {revolutions: 2.5}}", "revolutions"),
    ("guard-enabled-string", "{guard: {enabled: maybe}}", "enabled"),
    ("torque-limit-strings", "{actuators: {torque_limit: {all: [a, b, c]}}}", "torque_limit"),
    ("root-list", "[1, 2]", "YAML mapping"),
    ("root-string", "just a string", "YAML mapping"),
    ("yaml-garbage", ":::", "'::' = None: is not a field"),
    ("yaml-unclosed", "{object: {mass: 0.1}", "not valid YAML at line 1"),
    # out of range
    ("mass-zero", "{object: {mass: 0}}", "object.mass"),
    ("mass-inf", "{object: {mass: .inf}}", "object.mass"),
    ("duration-nan", "{duration: .nan}", "duration"),
    ("duration-overflow", "{duration: 1e400}", "duration"),
    ("time-step-negative", "{plant: {time_step: -1}}", "plant.time_step"),
    ("time-step-huge", "{plant: {time_step: 10}}", "plant.time_step"),
    ("control-period-tiny", "{controller: {control_period: 1e-9}}", "controller.control_period"),
    ("control-period-below-step", "{plant: {time_step: 0.001}}", "controller.control_period"),
    ("log-period-negative", "{log_period: -1}", "log_period"),
    ("log-period-tiny", "{log_period: 1e-9}", "log_period"),
    ("publish-period-zero", "{visualization: {publish_period: 0}}", "visualization.publish_period"),
    ("gain-zero", "{controller: {kawasaki: {arm_gain: [0, 500, 5]}}}", "controller.kawasaki.arm_gain"),
    ("variant-unknown", "{controller: {kawasaki: {variant: bogus}}}", "controller.kawasaki.variant"),
    ("controller-unknown", "{controller: {type: pid}}", "controller.type"),
    ("trajectory-unknown", "{trajectory: {type: square}}", "trajectory.type"),
    ("radius-negative", "{trajectory: {radius: -0.01}}", "trajectory.radius"),
    ("size-negative", "{object: {size: [0.03, 0.03, -1]}}", "object.size"),
    ("base-nan", "{arms: [{name: a, base: [.nan, 0]}, {name: b}]}", "arms[0].base"),
    ("elbow-unknown", "{arms: [{name: a, elbow: sideways}, {name: b}]}", "arms[0].elbow"),
    ("arm-name-space", "{arms: [{name: 'a b'}, {name: b}]}", "arms[0].name"),
    ("arm-name-object", "{arms: [{name: object}, {name: b}]}", "arms[0].name"),
    ("sap-required", "{plant: {discrete_contact_approximation: tamsi}}", "plant.discrete_contact_approximation"),
    ("start-out-of-reach", "{object: {initial_pose: [0, 0.4, 0]}}", "arm_a"),
    ("noise-negative", "{sensors: {wrench_noise_std: {all: [-0.1, 0, 0]}}}", "sensors.wrench_noise_std.all"),
    ("bias-wrong-length", "{sensors: {wrench_bias: {arm_b: [1, 2, 3, 4]}}}", "sensors.wrench_bias.arm_b"),
    ("bias-unknown-arm", "{sensors: {wrench_bias: {arm_z: [1, 2, 3]}}}", "sensors.wrench_bias.arm_z"),
    ("bias-old-list", "{sensors: {wrench_bias: [1, 2, 3]}}", "sensors.wrench_bias"),
    ("encoder-negative", "{sensors: {encoder_resolution: -1}}", "sensors.encoder_resolution"),
    ("seed-negative", "{sensors: {random_seed: -1}}", "sensors.random_seed"),
    ("delay-not-a-period-multiple", "{sensors: {object_pose_delay: 0.00033}}", "sensors.object_pose_delay"),
    ("torque-limit-negative", "{actuators: {torque_limit: {all: [-1, 1, 1]}}}", "actuators.torque_limit.all"),
    ("friction-scale-zero", "{plant_friction: {velocity_scale: 0}}", "plant_friction.velocity_scale"),
    ("friction-wrong-length", "{plant_friction: {coulomb: {arm_a: [0.1, 0.1]}}}", "plant_friction.coulomb.arm_a"),
    ("guard-threshold-zero", "{guard: {max_grasp_violation: 0}}", "guard.max_grasp_violation"),
    ("robust-unknown", "{controller: {kawasaki: {robust: {type: leaky}}}}", "controller.kawasaki.robust.type"),
    ("robust-box-inverted", "{controller: {kawasaki: {robust: {object_lower: [1, 0], object_upper: [0, 1]}}}}",
     "controller.kawasaki.robust.object_upper"),
    ("initial-estimate-negative", "{controller: {kawasaki: {object_initial_estimate: [-0.05, 0]}}}",
     "controller.kawasaki.object_initial_estimate"),
    ("initial-estimate-length", "{controller: {kawasaki: {object_initial_estimate: [0.05]}}}",
     "controller.kawasaki.object_initial_estimate"),
    # missing (defaults fill in; a missing file is an error)
    ("empty-mapping", "{}", OK),
    ("object-empty", "{object: {}}", OK),
    ("second-arm-defaults-duplicate", "{arms: [{name: arm_a}, {}]}", "arms[1].name"),
    ("model-missing", "{arms: [{name: a, model: 'package://coop/arms/missing.sdf'}, {name: b}]}", "arms"),
    # extra keys
    ("extra-top", "{objet: 1}", "objet"),
    ("extra-sensors", "{sensors: {noise: 1}}", "noise"),
    ("extra-robust", "{controller: {kawasaki: {robust: {typ: none}}}}", "typ"),
    # empty lists
    ("arms-empty", "{arms: []}", "arms"),
    ("size-empty", "{object: {size: []}}", "object.size"),
    ("pose-empty", "{object: {initial_pose: []}}", "object.initial_pose"),
    ("gain-empty", "{controller: {kawasaki: {arm_gain: []}}}", "controller.kawasaki.arm_gain"),
    ("internal-force-empty", "{controller: {internal_force: {}}}", OK),
    ("internal-force-old-list", "{controller: {internal_force: []}}", "controller.internal_force"),
    ("sensor-maps-empty", "{sensors: {wrench_noise_std: {}, wrench_bias: {}, object_pose_noise_std: []}}", OK),
    # k = 1, duplicates
    ("one-arm", "{arms: [{name: solo}]}", "arms"),
    ("duplicate-names", "{arms: [{name: a}, {name: a, base: [0.12, 0]}]}", "arms[1].name"),
    # valid runs of the new sections
    ("every-sensor-effect", ("{sensors: {random_seed: 7, wrench_noise_std: {all: [0.02, 0.02, 0.0002]}, "
                             "wrench_bias: {arm_a: [0.05, 0.03, 0.0005], arm_b: [-0.02, 0.04, -0.0005]}, "
                             "encoder_resolution: 0.0001, "
                             "object_pose_noise_std: [1e-5, 1e-5, 1e-4], object_pose_delay: 0.001}, "
                             "actuators: {torque_limit: {all: [0.5, 0, 0.5]}}, "
                             "plant_friction: {coulomb: {all: [0.02, 0.02, 0.01]}}}"), OK),
    ("robust-projection", "{controller: {kawasaki: {robust: {type: projection}}}}", OK),
    ("hold-controller", "{controller: {type: hold}}", OK),
    ("choi-closed", "{controller: {type: choi}}", OK),
    ("choi-open", "{controller: {type: choi, choi: {mode: open}}}", OK),
    ("hold-damping-old-key", "{controller: {hold_damping: 1}}", "controller.hold.arm_damping"),
    ("choi-mode-old-key", "{controller: {mode: open}}", "controller.choi.mode"),
    ("choi-mode-unknown", "{controller: {type: choi, choi: {mode: ajar}}}", "controller.choi.mode"),
    # A section's values are its controller's to check, when it runs (its
    # keys and types always: "extra-robust", "robust-type-int").
    ("choi-mode-unknown-not-running", "{controller: {choi: {mode: ajar}}}", OK),
    ("mass-misspelt", "{object: {mas: 0.1}}", "object.mas"),
    ("three-arms", ("{arms: [{name: arm_a}, {name: arm_b, model: 'package://coop/arms/arm_b.sdf', "
                    "base: [0.12, 0.0], grasp: {position: [0.022, 0.0], angle: 3.141592653589793}}, "
                    "{name: arm_c, model: 'package://coop/arms/arm_a.sdf', base: [0.06, 0.30], "
                    "grasp: {position: [0.0, 0.022], angle: -1.5707963267948966}}]}"), OK),
]

# (id, extra command-line arguments, the field named) beside a valid scenario.
ARGUMENT_CASES = [
    ("duration-inf", ["--duration", "inf"], "duration"),
    ("duration-nan", ["--duration", "nan"], "duration"),
    ("duration-zero", ["--duration", "0"], "duration"),
    ("duration-word", ["--duration", "soon"], "--duration"),
    ("unknown-flag", ["--bogus"], "--bogus"),
]


@pytest.fixture(scope="module")
def base_file(tmp_path_factory):
    """The default scenario without the meshcat replay (no server per case)."""
    path = tmp_path_factory.mktemp("base") / "base.yaml"
    text = (SCENARIO_DIR / "kawasaki_experiment.yaml").read_text()
    path.write_text(text + "\nvisualization: {record: false}\n")
    return path


def simulate(capsys, *args):
    try:
        code = cli.main(["simulate", *args])
    except SystemExit as e:  # argparse
        code = e.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("text, field", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_scenario_field_table(tmp_path, capsys, base_file, text, field):
    out = tmp_path / "run"
    code, stdout, stderr = simulate(capsys, "--scenario-file", str(base_file), "--scenario-text", text,
                                    "--duration", "0.02", "--out", str(out))
    assert "Traceback" not in stderr
    if field is OK:
        assert code == 0, stderr
        summary = json.loads((out / "summary.json").read_text())
        assert summary["complete"] is True
        assert summary["duration_s"] == 0.02
        # (None with the grasp open: Choi's "open" mode)
        assert summary["max_grasp_violation_m"] is None or summary["max_grasp_violation_m"] < 1e-4
    else:
        assert code == 2, (stdout, stderr)
        lines = [line for line in stderr.splitlines() if line.startswith("coop: error")]
        assert len(lines) == 1, stderr
        assert field in lines[0]
        assert "simulating" not in stdout
        assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, field", [c[1:] for c in ARGUMENT_CASES], ids=[c[0] for c in ARGUMENT_CASES])
def test_command_line_argument_table(tmp_path, capsys, base_file, args, field):
    out = tmp_path / "run"
    code, stdout, stderr = simulate(capsys, "--scenario-file", str(base_file), *args, "--out", str(out))
    assert code == 2, (stdout, stderr)
    lines = [line for line in stderr.splitlines() if line.startswith("coop: error")]
    assert len(lines) == 1 and field in lines[0], stderr
    assert list(tmp_path.iterdir()) == []


def test_a_missing_scenario_file_is_named(tmp_path, capsys):
    missing = tmp_path / "nope.yaml"
    code, _, stderr = simulate(capsys, "--scenario-file", str(missing), "--out", str(tmp_path / "run"))
    assert code == 2
    assert "scenario_file" in stderr and str(missing) in stderr
    assert [p.name for p in tmp_path.iterdir()] == []


def _leaves(value, prefix=""):
    """{dotted path: value} of every leaf of plain data or a scenario
    (dataclasses, Drake's config structs, dicts, lists)."""
    if dc.is_dataclass(value):
        value = {f.name: getattr(value, f.name) for f in dc.fields(value)}
    elif hasattr(value, "__fields__"):  # one of Drake's config structs
        value = {f.name: getattr(value, f.name) for f in value.__fields__}
    if isinstance(value, dict):
        items = [(f"{prefix}{k}.", v) for k, v in value.items()]
    elif isinstance(value, list) and any(isinstance(v, (dict, list)) or dc.is_dataclass(v) for v in value):
        items = [(f"{prefix[:-1]}[{i}].", v) for i, v in enumerate(value)]
    else:
        return {prefix[:-1]: value}
    leaves = {}
    for path, v in items:
        leaves.update(_leaves(v, path))
    return leaves


def _as_yaml_1_2(value):
    """PyYAML (YAML 1.1) reads 1e-5 as a string; Drake's loader, as YAML
    1.2 does, as a number."""
    if isinstance(value, list):
        return [_as_yaml_1_2(v) for v in value]
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


@pytest.mark.parametrize("text", [c[1] for c in CASES if c[2] is OK], ids=[c[0] for c in CASES if c[2] is OK])
def test_a_valid_case_sets_what_it_says_and_nothing_else(base_file, text):
    """A valid run proves little if the loader dropped the override: every
    field the text names holds its value after loading, and every other field
    keeps the base scenario's."""
    # (as plain data: the controller sections inline, as the text gives them)
    base = _leaves(scenario_data(load_scenario(filename=base_file)))
    loaded = _leaves(scenario_data(load_scenario(filename=base_file, text=text)))
    given = _leaves(yaml.safe_load(text))
    given.pop("", None)  # "{}": nothing given
    for path, value in given.items():
        assert path in loaded, path
        assert loaded[path] == pytest.approx(_as_yaml_1_2(value)), path
    changed = {p for p in base.keys() | loaded.keys() if base.get(p) != loaded.get(p)}
    # A list element the text gives starts from the schema's defaults, not
    # from the base scenario's element ("three-arms": arms[2].elbow).
    elements = {m.group(1) for g in given if (m := re.match(r"^(.*?\[\d+\])\.", g))}
    unexplained = {p for p in changed if p not in given and not any(p.startswith(e + ".") for e in elements)}
    assert not unexplained
    if not given:
        assert not changed
