"""Bad arm input, as a user meets it on the command line: one line naming the field and its
value, exit code 2, nothing written (docs/adding_an_arm.md). The cases: a model file that does
not exist, one that does not parse, a tool frame the model does not have, an IK seed of the
wrong length, a start the arm cannot reach."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from coopmanip.diagrams.config.scenario import SCENARIO_DIR

ROOT = Path(__file__).resolve().parents[1]
UR5 = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"


def scenario_file(tmp_path, old, new):
    """spatial_hold with one substitution in its text (the arm entries)."""
    text = (SCENARIO_DIR / "spatial_hold.yaml").read_text()
    assert text.count(old) >= 1
    path = tmp_path / "scenario.yaml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.fixture
def broken_model(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='broken'><link name='base_link'>")
    return path


@pytest.mark.parametrize("old, new, field, value, why", [
    (f"model: {UR5}", f"model: {UR5}\n    tool_frame: tool0",  # the control: this one runs
     None, None, None),
    (f"model: {UR5}", "model: package://example-robot-data/robots/ur_description/urdf/ur7_robot.urdf",
     "arms[0].model", "ur7_robot.urdf", "no such file"),
    (f"model: {UR5}", "model: {broken}", "arms[0].model", "broken.urdf", "does not parse as XML"),
    (f"model: {UR5}", f"model: {UR5}\n    tool_frame: gripper", "arms[0].tool_frame", "gripper",
     "is not a frame of .*ur5_robot.urdf"),
    ("ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]", "ik_guess: [0.0, -1.0, 1.5]",
     "arms[0].ik_guess", "[0.0, -1.0, 1.5]", "has 3 entries; the arm has 6 joints"),
    ("initial_pose: [0.0, 0.0, 0.40, 0.0, 0.0, 0.0]", "initial_pose: [0.0, 0.0, 1.40, 0.0, 0.0, 0.0]",
     "arms[0] (arm_a)", "[0.0, -0.15, 1.4,", "cannot take its grasp at the start: no solution"),
])
def test_bad_arm_input_is_one_line_naming_the_field_and_exit_2(tmp_path, broken_model, old, new, field, value, why):
    path = scenario_file(tmp_path, old, new.format(broken=broken_model))
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-m", "coopmanip.diagrams.cli.main", "simulate", "--scenario-file",
                             str(path), "--duration", "0.002", "--scenario-text", "{visualization: {record: false}}",
                             "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300, check=False)
    if field is None:
        assert result.returncode == 0, result.stderr
        return
    assert result.returncode == 2, (result.stdout, result.stderr)
    (line,) = [line for line in result.stderr.splitlines() if line.startswith("coop: error")]
    assert "Traceback" not in result.stderr
    assert line.startswith(f"coop: error: scenario field '{field}' = ")
    assert value in line and re.search(why, line), line
    assert not out.exists()
