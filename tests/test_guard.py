"""Guards: a path refused before the run, a diverging run stopped with its
log kept and marked incomplete, SIGINT leaving no half-written file, and a
run killed (SIGKILL) or failing while it writes its results leaving no
folder that looks complete (diagrams/results/writer.py writes atomically)."""

import json
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import coopmanip.systems.kawasaki.arm_controller as aac
from coopmanip.diagrams.config.errors import DivergenceError, ScenarioError
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.controllers.hold import Hold
from coopmanip.diagrams.controllers.registry import controller_for
from coopmanip.diagrams.results.writer import INCOMPLETE_MARKER, finite_or_null, write_results
from coopmanip.diagrams.run import simulate as simulate_module
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.guard import DivergenceGuard
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.diagrams.station.station import MakeStation

ROOT = Path(__file__).resolve().parents[1]
# Arm gains 100 times the paper's: h lambda_max(M^-1 K) ~ 77, far past the
# sampled loop's limit of 2 (README, docs/scenarios.md), so the chain tears apart.
DIVERGING = "{controller: {kawasaki: {arm_gain: [5.0e4, 5.0e4, 5.0e2]}}, visualization: {record: false}}"
# The same with the guard's command and tracking checks off, so that the
# grasp check is the one that trips.
DIVERGING_GRASP_CHECK_ONLY = ("{controller: {kawasaki: {arm_gain: [5.0e4, 5.0e4, 5.0e2]}}, "
                              "guard: {max_torque: 0, max_position_error: 0, max_angle_error: 0}, "
                              "visualization: {record: false}}")


def coop(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "coopmanip.diagrams.cli.main", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, check=False, **kwargs)


def check_path(scenario):
    """The controller's check of the desired path against the station's model
    (what the build does before adding anything)."""
    _, model = MakeStation(scenario)
    controller_for(scenario).check_path(scenario, model)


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
        check_path(scenario)
    message = str(caught.value)
    assert arm in message
    t = float(re.search(r"t = ([0-9.]+) s", message).group(1))
    assert 0.0 < t < scenario.trajectory.period
    if time_s is not None:
        assert t == pytest.approx(time_s, abs=0.011)


def test_the_paper_path_passes_and_the_check_is_only_for_the_run():
    check_path(load_scenario())
    # Before t = 1.09 s the 60 mm circle is still inside the good workspace.
    check_path(load_scenario(text="{trajectory: {radius: 0.06}, duration: 1.0}"))
    # The build runs the same check.
    with pytest.raises(ScenarioError, match="arm_b.*t = 1.090 s"):
        MakeCooperativeDiagram(load_scenario(text="{trajectory: {radius: 0.06}}"))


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


@pytest.mark.slow
def test_a_diverging_run_stops_with_exit_1_and_an_incomplete_log(tmp_path):
    out = tmp_path / "run"
    result = coop("simulate", "--scenario-text", DIVERGING_GRASP_CHECK_ONLY, "--duration", "1.0", "--out", str(out))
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


def test_the_commands_of_a_diverging_run_stop_it_first():
    """With every check on, the commands give the divergence away a period
    of checks before the grasp tears: 4e4 N m on a joint asked at 0.01 s."""
    scenario = load_scenario(text=[DIVERGING, "{duration: 1.0}"])
    with pytest.raises(DivergenceError, match=r"commanded torque ([0-9.e+]+) N m .*exceeds guard.max_torque = 100 N m"
                       ) as caught:
        run(scenario)
    e = caught.value
    assert e.signal in ("arm_a.actuation", "arm_b.actuation")
    assert e.time <= 2 * scenario.guard.check_period
    assert e.summary["complete"] is False and e.summary["stop_signal"] == e.signal
    # Stopped before the grasp tears (it holds to a millimetre still).
    assert e.summary["max_grasp_violation_m"] < scenario.guard.max_grasp_violation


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


# --- The tracking checks read a pose through the task space, in the plane and in 3-D ---

# Only the tracking checks speak: the grasp and command checks would trip
# first on a displaced object.
_TRACKING_ONLY = "{guard: {max_grasp_violation: 10.0, max_torque: 0, max_torque_over_limit: 0}}"


@pytest.fixture(scope="module", params=["kawasaki_experiment", "spatial_kawasaki"])
def displaced(request):
    """(scenario, check(offset)): the guard's verdict with the true object
    moved by ``offset`` (a pose-vector increment) from its start, at t = 0,
    where the desired pose is the start."""
    from pydrake.systems.analysis import Simulator

    scenario = load_scenario(name=request.param, text=_TRACKING_ONLY)
    built = MakeCooperativeDiagram(scenario)
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    model = built.model
    plant_context = model.plant.GetMyMutableContextFromRoot(root)
    start = model.object_pose(plant_context)
    joint_positions = model.plant.GetPositions(plant_context, model.object_instance)
    guard = DivergenceGuard(scenario, built)

    def check(offset):
        pose = start + np.asarray(offset, dtype=float)
        # The object joint's own order: planar (x, z, theta); the spatial
        # RpyFloatingJoint's (roll, pitch, yaw, x, y, z).
        q = pose if len(pose) == 3 else np.concatenate([pose[3:], pose[:3]])
        model.plant.SetPositions(plant_context, model.object_instance, q)
        try:
            return guard.check(root)
        finally:
            model.plant.SetPositions(plant_context, model.object_instance, joint_positions)

    return scenario, check


def test_the_guard_sees_the_position_off_along_every_axis(displaced):
    """A 100 mm (planar 20 mm) offset along z, the axis the first spatial
    guard read as an angle, is a position error of that size."""
    scenario, check = displaced
    names = list(task_space_of(scenario).pose_names)
    size = 0.02 if len(names) == 3 else 0.1
    for axis in [a for a in ("x", "y", "z") if a in names]:
        offset = np.zeros(len(names))
        offset[names.index(axis)] = size
        signal, reason = check(offset)
        assert signal == "object.position", (axis, signal, reason)
        assert f"{size * 1e3:.3g} mm" in reason, (axis, reason)


def test_the_guard_reports_the_rotation_angle(displaced):
    """Turned by 0.3 rad (spatially about a tilted axis, by roll-pitch-yaw
    increments of 0.2, -0.4, 0.5 rad): the reported value is the rotation angle between the
    orientations (the norm of the rotation vector), not an entry of the pose."""
    scenario, check = displaced
    planar = scenario.task_space == "planar"
    offset = np.array([0, 0, 0.3]) if planar else np.array([0, 0, 0, 0.2, -0.4, 0.5])
    signal, reason = check(offset)
    assert signal == "object.angle", (signal, reason)
    if planar:
        expected = 0.3
    else:
        from pydrake.math import RollPitchYaw

        from coopmanip.systems.common.rotations import rotation_vector

        start = np.asarray(scenario.object.initial_pose, dtype=float)
        R0 = RollPitchYaw(start[3:]).ToRotationMatrix().matrix()
        R1 = RollPitchYaw(start[3:] + offset[3:]).ToRotationMatrix().matrix()
        expected = np.linalg.norm(rotation_vector(R1 @ R0.T))
        assert abs(expected - np.linalg.norm(offset[3:])) > 0.01  # not the norm of the angle increments
    assert re.search(rf"object {expected:.3g} rad from its desired orientation", reason), reason
    # A yaw of 1 rad alone (what the first spatial guard missed) is seen too.
    if not planar:
        signal, reason = check([0, 0, 0, 0, 0, 1.0])
        assert signal == "object.angle" and "object 1 rad" in reason, reason


def test_the_guard_is_silent_on_the_start_pose(displaced):
    _, check = displaced
    assert check(np.zeros(3 if displaced[0].task_space == "planar" else 6)) is None


# --- SIGINT ---------------------------------------------------------------------


def _interrupt(out, in_loop):
    """Starts a 20 s run and sends it SIGINT as soon as it says 'simulating'
    (before the run's loop), or, ``in_loop``, once it reports progress."""
    process = subprocess.Popen(
        [sys.executable, "-m", "coopmanip.diagrams.cli.main", "simulate", "--duration", "20", "--out", str(out),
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


@pytest.mark.slow
@pytest.mark.parametrize("in_loop", [False, True], ids=["at-start", "mid-run"])
def test_sigint_leaves_no_half_written_file(tmp_path, in_loop):
    out = tmp_path / "run"
    returncode, stderr = _interrupt(out, in_loop)
    assert returncode == 130, stderr
    assert "Traceback" not in stderr
    # Before the run's loop a plain KeyboardInterrupt; in it, the run stops
    # as RunInterrupted and says when.
    assert re.search(r"^coop: (error: run stopped at t = [0-9.]+ s: )?interrupted", stderr, re.MULTILINE), stderr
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


# --- killed or failing while writing ------------------------------------------------

HOLD_TEXT = "{controller: {type: hold}, trajectory: {type: hold}, visualization: {record: false}}"

# `coop simulate` with a figure writer that writes half a file, says so and
# waits to be killed; "in-place" plants the bug the check is for: results
# written straight into the output folder, the summary first.
_SLOW_WRITER = '''
import json, shutil, sys, time
from pathlib import Path
import numpy as np
from coopmanip.diagrams.cli import main as cli
from coopmanip.diagrams.run import simulate
from coopmanip.diagrams.controllers.hold import Hold
from coopmanip.diagrams.results.writer import finite_or_null

def figures(self, scenario, built, log):
    def slow(path):
        path.write_bytes(bytes(4096))
        print("WRITING", flush=True)
        time.sleep(600)
    return {"slow.png": slow}

def in_place(out_dir, log, summary, *, scenario=None, html=None, figures=None, files=None,
             summary_name="summary.json"):
    out_dir = Path(out_dir)
    shutil.rmtree(out_dir, ignore_errors=True)
    out_dir.mkdir(parents=True)
    (out_dir / summary_name).write_text(json.dumps(finite_or_null(summary)))
    np.savez(out_dir / "log.npz", **log)
    for name, writer in (figures or {}).items():
        writer(out_dir / name)
    return out_dir

Hold.figures = figures
if sys.argv[1] == "in-place":
    simulate.write_results = in_place
sys.exit(cli.main(sys.argv[2:]))
'''


def snapshot(folder):
    """{file name: bytes} of a result folder, or None if there is none."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())} if folder.exists() else None


def previous_result(out):
    """An earlier, complete result in ``out``; returns its snapshot."""
    write_results(out, {"time": np.arange(3.0)}, {"scenario": "earlier", "complete": True})
    return snapshot(out)


def assert_no_complete_looking_result(parent, out, previous):
    """After a write that did not finish: ``out`` is the earlier result byte
    for byte (or absent if there was none), and nothing beside it holds a
    summary (a killed writer may leave its hidden temporary folder)."""
    assert snapshot(out) == previous
    for path in parent.iterdir():
        if path != out:
            assert path.name.startswith(f".{out.name}."), path.name
            assert not (path / "summary.json").exists(), path


def _kill_while_writing(tmp_path, mode):
    out = tmp_path / "run"
    process = subprocess.Popen(
        [sys.executable, "-c", _SLOW_WRITER, mode, "simulate", "--scenario-text", HOLD_TEXT, "--duration", "0.05",
         "--out", str(out)], cwd=tmp_path.parent, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        line = ""
        while "WRITING" not in line and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line and process.poll() is not None:
                break
        assert "WRITING" in line, process.stderr.read()
        process.kill()  # SIGKILL: no handler, no clean-up runs
        process.wait(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == -signal.SIGKILL
    return out


@pytest.mark.parametrize("earlier", [False, True], ids=["no-earlier-result", "earlier-result"])
def test_a_run_killed_while_writing_leaves_no_complete_looking_folder(tmp_path, earlier):
    folder = tmp_path / "results"
    folder.mkdir()
    previous = previous_result(folder / "run") if earlier else None
    out = _kill_while_writing(folder, "atomic")
    assert_no_complete_looking_result(folder, out, previous)


def test_the_kill_check_catches_results_written_in_place(tmp_path):
    """The negative case: the same kill with the results written straight
    into the output folder leaves a summary beside half the files."""
    folder = tmp_path / "results"
    folder.mkdir()
    previous = previous_result(folder / "run")
    out = _kill_while_writing(folder, "in-place")
    assert (out / "summary.json").exists() and (out / "slow.png").stat().st_size == 4096
    with pytest.raises(AssertionError):
        assert_no_complete_looking_result(folder, out, previous)


@pytest.mark.parametrize("in_place", [False, True], ids=["atomic", "planted-in-place"])
def test_a_failing_figure_writer_leaves_the_earlier_result_untouched(tmp_path, monkeypatch, in_place):
    out = tmp_path / "run"
    previous = previous_result(out)

    def figures(self, scenario, built, log):
        def broken(path):
            path.write_bytes(bytes(100))
            raise RuntimeError("the figure cannot be drawn")
        return {"broken.png": broken}

    monkeypatch.setattr(Hold, "figures", figures)
    if in_place:
        monkeypatch.setattr(simulate_module, "write_results", _in_place_write_results)
    with pytest.raises(RuntimeError, match="the figure cannot be drawn"):
        simulate_module.simulate(load_scenario(text=[HOLD_TEXT, "{duration: 0.05}"]), out_dir=out, progress=None)
    if in_place:
        with pytest.raises(AssertionError):
            assert_no_complete_looking_result(tmp_path, out, previous)
        return
    assert_no_complete_looking_result(tmp_path, out, previous)
    # In-process the writer cleans up after itself: not even a temporary
    # folder is left.
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def _in_place_write_results(out_dir, log, summary, *, scenario=None, html=None, figures=None, files=None,
                            summary_name="summary.json"):
    """The planted bug of the negative cases: a non-atomic writer."""
    shutil.rmtree(out_dir, ignore_errors=True)
    out_dir.mkdir(parents=True)
    (out_dir / summary_name).write_text(json.dumps(finite_or_null(summary)))
    np.savez(out_dir / "log.npz", **log)
    for name, writer in (figures or {}).items():
        writer(out_dir / name)
    return out_dir
