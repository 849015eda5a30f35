"""The command line, run as a user would: outputs, and bad input."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def coop(*args):
    return subprocess.run([sys.executable, "-m", "coopmanip.diagrams.cli.main", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300, check=False)


def test_simulate_writes_replay_log_and_summary(tmp_path):
    out = tmp_path / "run"
    result = coop("simulate", "--scenario-text", "{controller: {type: hold}}", "--duration", "0.3",
                  "--out", str(out))
    assert result.returncode == 0, result.stderr
    # Exactly these (the hold controller has no figures): a list compared
    # with >= would pass with any first name after "log.npz".
    assert sorted(p.name for p in out.iterdir()) == ["log.npz", "provenance.json", "recording.html", "scenario.yaml",
                                                     "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    for key in ["scenario", "controller", "duration_s", "wall_time_s", "real_time_factor",
                "max_grasp_violation_m"]:
        assert key in summary
    assert summary["duration_s"] == 0.3
    assert summary["max_grasp_violation_m"] < 10e-6
    log = np.load(out / "log.npz")
    for key in ["time", "arm_a.state_estimated", "arm_b.wrench_measured", "object.state_estimated",
                "arm_a.actuation"]:
        assert key in log.files
    assert log["arm_a.state_estimated"].shape == (len(log["time"]), 6)
    html = (out / "recording.html").read_text()
    # Self-contained: no script or stylesheet fetched from anywhere.
    assert not re.search(r"<script[^>]+src=", html)
    assert not re.search(r"<link[^>]+stylesheet", html)
    assert "http://" not in html.split("<script")[0]
    # Nothing is left behind besides the output folder.
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


# Summary entries that measure the machine, not the run.
WALL_TIMES = ("wall_time_s", "real_time_factor")


@pytest.mark.slow
def test_the_resolved_scenario_in_the_folder_reruns_the_same_result(tmp_path):
    """scenario.yaml holds the scenario after the file and every overlay
    and option; run from it, the same summary and log come out (apart from
    wall times), and provenance.json names the version and the command."""
    first, second = tmp_path / "first", tmp_path / "second"
    overlay = "{object: {mass: 0.06}, trajectory: {radius: 0.01}, visualization: {record: false}}"
    result = coop("simulate", "--scenario", "kawasaki_experiment", "--scenario-text", overlay, "--duration", "0.4",
                  "--out", str(first))
    assert result.returncode == 0, result.stderr
    written = yaml.safe_load((first / "scenario.yaml").read_text())
    # The overlay and --duration are in it, every field is.
    assert written["object"]["mass"] == 0.06 and written["trajectory"]["radius"] == 0.01
    assert written["duration"] == 0.4 and written["controller"]["kawasaki"]["arm_gain"] == [500.0, 500.0, 5.0]
    # The rerun without its figure (--no-figures): the same folder but the PNG.
    result = coop("simulate", "--scenario-file", str(first / "scenario.yaml"), "--out", str(second), "--no-figures")
    assert result.returncode == 0, result.stderr
    assert "kawasaki.png" in {p.name for p in first.iterdir()}
    assert {p.name for p in first.iterdir()} - {p.name for p in second.iterdir()} == {"kawasaki.png"}
    assert {p.name for p in second.iterdir()} < {p.name for p in first.iterdir()}
    summaries = [json.loads((out / "summary.json").read_text()) for out in (first, second)]
    for summary in summaries:
        for key in WALL_TIMES:
            summary.pop(key)
    assert summaries[0] == summaries[1]
    assert summaries[0]["object_mass_estimate_kg"] > 0  # a Kawasaki run's metrics are among them
    with np.load(first / "log.npz") as a, np.load(second / "log.npz") as b:
        assert a.files == b.files
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert (first / "scenario.yaml").read_text() == (second / "scenario.yaml").read_text()
    provenance = json.loads((first / "provenance.json").read_text())
    assert provenance["version"] == "0.1.0" and provenance["drake"] == "1.51.1"
    assert "--scenario-text" in provenance["argv"] and overlay in provenance["command"]
    assert str(first / "scenario.yaml") in json.loads((second / "provenance.json").read_text())["argv"]


@pytest.mark.parametrize(
    "args",
    [
        ["--scenario-text", "{objet: 1}"],
        ["--scenario-text", "{object: {mass: -1}}"],

        ["--scenario-text", "{object: {initial_pose: [0, 0.4, 0]}}"],
        ["--scenario-text", "{arms: [{name: solo}]}"],
        ["--scenario", "missing"],
        ["--duration", "-1"],
        ["--bogus-flag"],
    ],
)
def test_bad_input_exits_2_and_writes_nothing(tmp_path, args):
    out = tmp_path / "run"
    result = coop("simulate", *args, "--out", str(out))
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = [line for line in result.stderr.splitlines() if line.startswith("coop: error")]
    assert len(lines) == 1
    assert "Traceback" not in result.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_repeated_scenario_texts_apply_in_order():
    """Every --scenario-text counts, each on top of the ones before (not the last alone)."""
    import argparse

    from coopmanip.diagrams.cli.arguments import add_scenario_options, scenario_from_args

    parser = argparse.ArgumentParser()
    add_scenario_options(parser, duration=True)
    args = parser.parse_args(["--scenario-text", "{object: {mass: 0.1}, log_period: 0.005}",
                              "--scenario-text", "{object: {mass: 0.2}}"])
    scenario = scenario_from_args(args)
    assert scenario.object.mass == 0.2 and scenario.log_period == 0.005
    assert scenario_from_args(parser.parse_args([])).log_period == 0.0
