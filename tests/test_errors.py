"""What the command line does with errors (diagrams/config/errors.py): bad input
exits 2 with one line and writes nothing; a programming error inside a run
exits 3 with its traceback and keeps the log so far, marked incomplete.

The command line runs in-process (``diagrams.cli.main``) where a system is
monkeypatched; one case runs as a subprocess, as a user would.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from coopmanip.diagrams.cli import main as cli
from coopmanip.diagrams.config.errors import EXIT_BAD_INPUT, EXIT_PROGRAMMING_ERROR
from coopmanip.diagrams.results.writer import INCOMPLETE_MARKER
from coopmanip.systems.hold import controller as hold_controller

HOLD = "{controller: {type: hold}, trajectory: {type: hold}, visualization: {record: false}}"


def coop_simulate(capsys, *args):
    try:
        code = cli.main(["simulate", *args])
    except SystemExit as e:  # argparse
        code = e.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# --- a programming error inside a run: exit 3 ----------------------------------------


def test_a_type_error_inside_a_run_exits_3_with_its_traceback_and_an_incomplete_log(tmp_path, capsys,
                                                                                  monkeypatch):
    original = hold_controller.HoldController._calc_actuation

    def broken(self, context, output):
        if context.get_time() >= 0.05:
            # A bug, not physics: e.g. a vector where a scalar was meant.
            raise TypeError("unsupported operand type(s) for *: 'NoneType' and 'float'")
        original(self, context, output)

    monkeypatch.setattr(hold_controller.HoldController, "_calc_actuation", broken)
    out = tmp_path / "run"
    code, _stdout, stderr = coop_simulate(capsys, "--scenario-text", HOLD, "--duration", "0.3", "--out", str(out))
    assert code == EXIT_PROGRAMMING_ERROR == 3, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("coop: error")]
    assert len(errors) == 1 and "programming error: TypeError" in errors[0], stderr
    # The traceback of the original exception, down to the line that raised.
    assert "Traceback (most recent call last)" in stderr
    assert "in broken" in stderr and "TypeError: unsupported operand" in stderr
    assert "marked incomplete" in stderr
    # The log so far, marked incomplete; the run's healthy part is in it.
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    assert (out / INCOMPLETE_MARKER).exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False
    assert summary["stop_signal"] == "program"
    assert summary["stopped_at_s"] == pytest.approx(0.05, abs=1e-3)
    assert "TypeError" in summary["traceback"] and "in broken" in summary["traceback"]
    # What ran is there too: the resolved scenario (the --duration option in it).
    assert "duration: 0.3\n" in (out / "scenario.yaml").read_text()
    with np.load(out / "log.npz") as log:
        t = log["time"]
        assert 0.04 < t[-1] <= summary["stopped_at_s"] + 1e-9
        assert np.all(np.isfinite(log["arm_a.state_estimated"]))
        # Held still up to the bug: the object has not moved by a micrometre.
        r_o = log["object.state_estimated"][:, :2]
        assert np.abs(r_o - r_o[0]).max() < 1e-6


# --- bad input: exit 2, one line, nothing written --------------------------------


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--scenario-text", "{object:"], ["--scenario-text", "not valid YAML", "line 1"]),
        (["--scenario-text", "[1, 2"], ["--scenario-text", "not valid YAML", "line 1"]),
        (["--scenario-text", "{object: {mas: 0.1}}"], ["'object.mas'", "did you mean 'mass'"]),
        (["--scenario-text", "{controller: {hold_damping: 1}}"], ["'controller.hold_damping'",
                                                                  "'controller.hold.arm_damping'"]),
        (["--scenario-text", "{controller: {kawasaki: {arm_gain: [500, 500]}}}"],
         ["controller.kawasaki.arm_gain", "3 entries"]),
        (["--scenario", "kawasaki_experimnt"], ["no such named scenario", "did you mean 'kawasaki_experiment'"]),
        (["--scenario-text", "{controller: {type: kawasak}}"], ["controller.type", "did you mean 'kawasaki'"]),
        (["--scenario-text", "{controller: {kawasaki: {rho: fast}}}"],
         ["controller.kawasaki.rho: expected a number, got 'fast'"]),
        (["--scenario-text", "{controller: {kawasaki: {arm_gain: 500}}}"],
         ["controller.kawasaki.arm_gain: expected a list of 3 numbers, got 500"]),
        (["--scenario", "spatial_kawasaki", "--scenario-text", "{controller: {kawasaki: {arm_gain: 500}}}"],
         ["controller.kawasaki.arm_gain: expected a list of 6 numbers, got 500"]),
    ],
    ids=["unclosed-mapping", "unclosed-list", "unknown-key", "old-key", "wrong-length", "scenario-name",
         "controller-name", "word-for-number", "scalar-for-list", "scalar-for-spatial-list"],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, args, expected):
    out = tmp_path / "run"
    code, _stdout, stderr = coop_simulate(capsys, *args, "--duration", "0.05", "--out", str(out))
    assert code == EXIT_BAD_INPUT == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("coop: error: "), stderr
    for words in expected:
        assert words in lines[0], lines[0]
    assert "Traceback" not in stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("scenario, t, arm", [
    ("kawasaki_experiment", "0.520", "arms[0] (arm_a)"),
    ("spatial_choi_closed", "1.370", "arms[1] (arm_b)"),
])
def test_an_unreachable_path_names_its_fields_and_where_it_fails(tmp_path, capsys, scenario, t, arm):
    # A 0.3 m circle leaves both cells' reach part-way round: the error names
    # the trajectory's fields first, then the time, the object pose and the
    # arm, and nothing is written.
    out = tmp_path / "run"
    code, _, stderr = coop_simulate(capsys, "--scenario", scenario, "--scenario-text", "{trajectory: {radius: 0.3}}",
                                    "--out", str(out))
    assert code == 2, stderr
    (line,) = stderr.strip().splitlines()
    assert line.startswith("coop: error: scenario field 'trajectory' = {'type': 'circle', 'radius': 0.3, "), line
    assert "'object.initial_pose': [" in line, line
    assert f"{arm} cannot follow this path at t = {t} s, where the object is at [" in line, line
    assert not out.exists()


@pytest.mark.parametrize("text, where", [
    ("name: broken\nobject:\n  mass: [0.1\n", "line 4"),
    ("name: broken\nobject: {mass: 0.1\n", "line 3"),
    ("name: broken\n  duration: 1\n", "line 2"),
])
def test_a_malformed_scenario_file_is_named_with_its_line(tmp_path, capsys, text, where):
    path = tmp_path / "broken.yaml"
    path.write_text(text)
    out = tmp_path / "run"
    code, _, stderr = coop_simulate(capsys, "--scenario-file", str(path), "--out", str(out))
    assert code == 2
    (line,) = stderr.strip().splitlines()
    assert str(path) in line and "not valid YAML" in line and where in line, line
    assert [p.name for p in tmp_path.iterdir()] == ["broken.yaml"]


def test_bad_input_from_a_real_shell(tmp_path):
    """As a user runs it: the installed entry point's module, its own
    process, its exit status and stderr."""
    out = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-m", "coopmanip.diagrams.cli.main", "simulate", "--scenario-text", "{object: {mas: 0.1}}",
         "--out", str(out)], cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 2, result.stderr
    (line,) = result.stderr.strip().splitlines()
    assert "'object.mas'" in line and "did you mean 'mass'" in line
    assert result.stdout == ""
    assert list(tmp_path.iterdir()) == []
