"""Guards: a path refused before the run, a diverging run stopped with its
log kept and marked incomplete, and SIGINT leaving no half-written file."""

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import coopmanip.systems.adaptive_arm_controller as aac
from coopmanip.diagrams.guard import INCOMPLETE_MARKER, DivergenceError, DivergenceGuard
from coopmanip.diagrams.scenario import ScenarioError, load_scenario
from coopmanip.diagrams.simulate import preflight, run

ROOT = Path(__file__).resolve().parents[1]
# Arm gains 100 times the paper's: h lambda_max(M^-1 K) ~ 77, far past the
# sampled loop's limit of 2 (README, SPEC §3), so the chain tears apart.
DIVERGING = "{controller: {kawasaki: {arm_gain: [5.0e4, 5.0e4, 5.0e2]}}, visualization: {record: false}}"


def coop(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "coopmanip.diagrams.cli", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, check=False, **kwargs)


def error_lines(stderr):
    return [line for line in stderr.splitlines() if line.startswith("coop: error")]


def assert_files_whole(folder):
    """Every file in ``folder`` reads completely (npz arrays, JSON)."""
    for path in folder.iterdir():
        if path.suffix == ".npz":
            with np.load(path) as data:
                for key in data.files:
                    data[key]
        elif path.suffix == ".json":
            json.loads(path.read_text())
        else:
            path.read_bytes()


# --- the desired path, refused before the run ------------------------------------


@pytest.mark.parametrize(
    "radius, arm, time_s, why",
    [
        # A 60 mm circle swings arm_b's wrist towards its stretched pose.
        (0.06, "arm_b", 1.09, "singular"),
        # A 150 mm circle leaves the arms' reach between two 10 ms samples.
        (0.15, "arm_a", None, "out of reach|singular"),
    ],
)
def test_a_path_out_of_reach_or_near_a_singularity_is_refused(radius, arm, time_s, why):
    scenario = load_scenario(text=f"{{trajectory: {{radius: {radius}}}}}")
    with pytest.raises(ScenarioError, match=why) as caught:
        preflight(scenario)
    message = str(caught.value)
    assert arm in message
    t = float(re.search(r"t = ([0-9.]+) s", message).group(1))
    assert 0.0 < t < scenario.trajectory.period
    if time_s is not None:
        assert t == pytest.approx(time_s, abs=0.011)


def test_the_paper_path_passes_and_the_check_is_only_for_the_run():
    preflight(load_scenario())
    # Before t = 1.09 s the 60 mm circle is still inside the good workspace.
    preflight(load_scenario(text="{trajectory: {radius: 0.06}, duration: 1.0}"))


def test_cli_refuses_a_singular_path_before_simulating(tmp_path):
    out = tmp_path / "run"
    result = coop("simulate", "--scenario-text", "{trajectory: {radius: 0.06}}", "--out", str(out))
    assert result.returncode == 2, result.stderr
    (line,) = error_lines(result.stderr)
    assert "arm_b" in line and "t = 1.090 s" in line
    assert "simulating" not in result.stdout
    assert "Traceback" not in result.stderr
    assert list(tmp_path.iterdir()) == []


# --- divergence --------------------------------------------------------------------


def test_a_diverging_run_stops_with_exit_1_and_an_incomplete_log(tmp_path):
    out = tmp_path / "run"
    result = coop("simulate", "--scenario-text", DIVERGING, "--duration", "1.0", "--out", str(out))
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    (line,) = error_lines(result.stderr)
    match = re.search(r"run stopped at t = ([0-9.]+) s: (arm_[ab])\.grasp grasp violation ([0-9.]+) mm", line)
    assert match, line
    t_stop, violation_mm = float(match.group(1)), float(match.group(3))
    assert 0.0 < t_stop < 1.0
    assert violation_mm > 5.0
    # Only the output folder, marked incomplete, and every file in it whole.
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    assert (out / INCOMPLETE_MARKER).exists()
    assert_files_whole(out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False
    assert summary["stopped_at_s"] == pytest.approx(t_stop, abs=1e-4)
    assert summary["stop_signal"] == f"{match.group(2)}.grasp"
    # The log runs up to the stop and shows the tear: the weld held to
    # micrometres before, and is past the guard's 5 mm at the end.
    log = np.load(out / "log.npz")
    t = log["time"]
    assert t[-1] == pytest.approx(t_stop, abs=1e-3)
    assert summary["max_grasp_violation_m"] > 5e-3
    assert summary["max_grasp_violation_m"] < 0.05


def test_nan_in_a_controller_state_names_the_signal(monkeypatch):
    original = aac.AdaptiveArmController._update

    def poisoned(self, context, discrete_state):
        original(self, context, discrete_state)
        if context.get_time() >= 0.1 and self.get_name() == "arm_b.controller":
            discrete_state.get_mutable_vector(0).SetAtIndex(3, np.nan)

    monkeypatch.setattr(aac.AdaptiveArmController, "_update", poisoned)
    scenario = load_scenario(text="{duration: 0.5}")
    with pytest.raises(DivergenceError) as caught:
        run(scenario)
    e = caught.value
    assert e.signal == "arm_b.controller.discrete_state[0]"
    assert "NaN" in str(e) and "entries [3]" in str(e)
    assert 0.1 <= e.time <= 0.1 + scenario.guard.check_period + 1e-9
    assert e.summary["complete"] is False
    assert e.log["time"][-1] <= e.time + 1e-9
    # The log up to the stop is the healthy run's.
    assert np.all(np.isfinite(e.log["arm_a.state_estimated"]))


def test_a_failure_inside_the_simulation_keeps_the_log(monkeypatch):
    """A diverged controller may fail outright (a singular Jacobian): the run
    stops like a diverging one, with the error named."""
    original = aac.AdaptiveArmController._calc_terms

    def singular(self, context, value):
        if context.get_time() >= 0.05:
            raise np.linalg.LinAlgError("Singular matrix")
        original(self, context, value)

    monkeypatch.setattr(aac.AdaptiveArmController, "_calc_terms", singular)
    with pytest.raises(DivergenceError, match="LinAlgError: Singular matrix") as caught:
        run(load_scenario(text="{duration: 0.3}"))
    assert caught.value.signal == "simulator"
    assert caught.value.time == pytest.approx(0.05, abs=1e-3)
    assert caught.value.log["time"][-1] == pytest.approx(0.05, abs=1e-3)


def test_the_guard_is_silent_on_a_healthy_run_and_its_threshold_acts():
    scenario = load_scenario(text="{duration: 0.2}")
    _, summary, built = run(scenario)
    assert summary["complete"] is True
    assert summary["max_grasp_violation_m"] < 5e-6
    # The same run with a threshold below the weld's micrometre compliance
    # is stopped at its first check after the start.
    tight = load_scenario(text="{duration: 0.2, guard: {max_grasp_violation: 1.0e-8}}")
    with pytest.raises(DivergenceError, match="grasp violation") as caught:
        run(tight)
    assert caught.value.time <= 2 * tight.guard.check_period
    # The check itself on a healthy context finds nothing.
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(built.diagram)
    simulator.AdvanceTo(0.01)
    assert DivergenceGuard(scenario, built).check(simulator.get_context()) is None


# --- SIGINT ---------------------------------------------------------------------


def _interrupt(out, in_loop):
    """Starts a 20 s run and sends it SIGINT as soon as it says 'simulating'
    (before the run's loop), or, ``in_loop``, once it reports progress."""
    process = subprocess.Popen(
        [sys.executable, "-m", "coopmanip.diagrams.cli", "simulate", "--duration", "20", "--out", str(out),
         "--scenario-text", "{visualization: {record: false}}"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        # A shell's background job ignores SIGINT, and the child would inherit
        # that: give it Python's default handler whatever runs the tests. (The
        # callable only resets a signal disposition, which is safe between
        # fork and exec even with threads.)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # noqa: PLW1509
    )
    try:
        deadline = time.monotonic() + 120
        line = ""
        while "simulating" not in line and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line and process.poll() is not None:
                break
        assert "simulating" in line, process.stderr.read()
        if in_loop:
            progress = process.stderr.readline()
            assert progress.strip().startswith("t ="), progress
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    return process.returncode, stderr


@pytest.mark.parametrize("in_loop", [False, True], ids=["at-start", "mid-run"])
def test_sigint_leaves_no_half_written_file(tmp_path, in_loop):
    out = tmp_path / "run"
    returncode, stderr = _interrupt(out, in_loop)
    assert returncode == 130, stderr
    assert "Traceback" not in stderr
    assert "coop: interrupted" in stderr
    # Nothing but the output folder (no temporary sibling left behind).
    assert [p.name for p in tmp_path.iterdir()] in ([], ["run"])
    if out.exists():
        assert_files_whole(out)
        summary = json.loads((out / "summary.json").read_text())
        # A 20 s run cannot have finished: the folder must say partial.
        assert (out / INCOMPLETE_MARKER).exists()
        assert summary["complete"] is False
        assert summary["stop_reason"] == "interrupted (SIGINT)"
        log = np.load(out / "log.npz")
        assert log["time"][-1] == pytest.approx(summary["stopped_at_s"], abs=1e-3)
        assert 0 < summary["stopped_at_s"] < 20
    if in_loop:
        # In the run's loop, the partial log is kept.
        assert out.exists()
