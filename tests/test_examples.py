"""The examples run and say something physical: the diagram scripts of
examples/ as subprocesses (briefly, in a temporary folder), and the tutorial
notebook top to bottom in a python3 kernel.

The diagram scripts wire K 13-29 and C 8-12 by hand; the notebook runs the
same scenarios through the registry; the numbers both print must agree: the
hand-wired diagrams are the library's.
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
# Wall time allowed to one script or one notebook cell: generous, the
# machine is shared (the longest, 3 s of Kawasaki, takes ~15 s loaded).
TIMEOUT_S = 300
NUMBER = r"([-+0-9.eE]+|nan|inf)"


def run_script(name, tmp_path, *args):
    """The stdout of ``examples/{name}`` run with ``args`` in ``tmp_path``."""
    done = subprocess.run([sys.executable, str(EXAMPLES / name), *args], cwd=tmp_path, capture_output=True,
                          text=True, timeout=TIMEOUT_S, check=False)
    assert done.returncode == 0, f"{name} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def number(pattern, text):
    """The float that follows ``pattern`` in ``text``."""
    match = re.search(pattern + r"\s*" + NUMBER, text)
    assert match, f"no {pattern!r} in:\n{text}"
    return float(match.group(1))


@pytest.fixture(scope="module")
def kawasaki_output(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("kawasaki")
    # One revolution of the circle (3 s), the shortest run with a per-revolution error.
    return run_script("kawasaki_by_hand.py", tmp, "--duration", "3", "--out", str(tmp / "out")), tmp / "out"


@pytest.fixture(scope="module")
def choi_output(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("choi")
    return run_script("choi_by_hand.py", tmp, "--duration", "1", "--out", str(tmp / "out")), tmp / "out"


@pytest.fixture(scope="module")
def notebook(tmp_path_factory):
    """The tutorial executed in a python3 kernel, in a temporary folder."""
    tmp = tmp_path_factory.mktemp("tutorial")
    nb = nbformat.read(EXAMPLES / "tutorial.ipynb", as_version=4)
    # Raises CellExecutionError (with the cell and traceback) on any error.
    NotebookClient(nb, timeout=TIMEOUT_S, kernel_name="python3", resources={"metadata": {"path": str(tmp)}}).execute()
    return nb, tmp


def notebook_text(nb):
    """Every stream and text/plain output of the executed notebook, joined."""
    parts = []
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            if output.get("output_type") == "stream":
                parts.append(output["text"])
            elif "data" in output:
                parts.append(output["data"].get("text/plain", ""))
    return "\n".join(parts)


@pytest.mark.slow
def test_kawasaki_by_hand_tracks_the_circle_and_holds_the_grasp(kawasaki_output):
    text, out = kawasaki_output
    rms = number(r"rms position error per revolution \(mm\):", text)
    mass = number(r"mass estimate \(kg\):", text)
    violation = number(r"max grasp violation \(m\):", text)
    # Measured 1.03 mm on a 30 mm circle with every estimate starting at zero;
    # a wrong sign or a missing connection leaves the circle by tens of mm
    # or trips the simulation.
    assert math.isfinite(rms) and 0.1 < rms < 2.0
    # m^ rises from 0 towards the true 0.05 kg as gravity excites it (0.0295
    # after 3 s); K §3 promises no convergence to the true value, only that it
    # stays bounded (Theorem 1).
    assert 0.01 < mass < 0.1
    # The weld constraints hold the wrists on the block to micrometres (1.6e-6 m).
    assert violation < 1e-4
    assert "meshcat" in (out / "recording.html").read_text().lower()


@pytest.mark.slow
def test_choi_by_hand_carries_the_block_and_is_stable_at_the_start(choi_output):
    text, out = choi_output
    # The reduced closed loop at the start pose (C 9 on the manifold): every
    # mode decays (measured max real part -2.77 1/s).
    assert "stability at the start pose: asymptotically_stable" in text
    assert number(r"max real part", text) < -1.0
    final = number(r"final object position error \(mm\):", text)
    # Measured 1.16 mm after 1 s on the 30 mm circle (max 1.55 mm): the desired
    # path moves without an x_d'' feedforward (C 8-9 are for a fixed
    # configuration), so a lag of about a millimetre is the scheme's.
    assert math.isfinite(final) and final < 3.0
    assert number(r"max object position error \(mm\):", text) < 5.0
    # The welds hold the wrists on the block to micrometres (2.2e-6 m).
    assert number(r"max grasp violation \(m\):", text) < 1e-4
    assert (out / "recording.html").stat().st_size > 10_000


@pytest.mark.slow
def test_custom_controller_runs_through_the_registry_and_simulate(tmp_path):
    out = tmp_path / "out"
    text = run_script("custom_controller.py", tmp_path, "--duration", "2", "--out", str(out))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == "joint_pd/kp=20/kd=1"
    assert summary["complete"] is True
    # Exact gravity compensation plus the weight share: the block stays put
    # (measured 6.9e-7 m drift, 6.9e-7 m grasp violation).
    assert summary["max_grasp_violation_m"] < 1e-5
    assert summary["object_max_distance_from_start_m"] < 1e-4
    assert number(r"max grasp violation \(m\):", text) == pytest.approx(summary["max_grasp_violation_m"], rel=1e-3)
    # Holding 2 x 3 joints with the arms' and the block's weight needs some torque.
    assert 0.05 < summary["max_joint_torque_Nm"] < 5.0
    assert (out / "recording.html").exists() and (out / "log.npz").exists()
    # Its gains are its YAML section's, checked by name before anything runs.
    done = subprocess.run([sys.executable, str(EXAMPLES / "custom_controller.py"), "--out", str(tmp_path / "bad"),
                           "--scenario-text", "{controller: {joint_pd: {stifness: 40}}}"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert done.returncode == 2
    assert "'controller.joint_pd.stifness'" in done.stderr and "did you mean 'stiffness'" in done.stderr
    assert not (tmp_path / "bad").exists()


def test_tutorial_matches_its_generator(tmp_path):
    run_script("make_tutorial.py", tmp_path, "--out", str(tmp_path / "tutorial.ipynb"))
    written = nbformat.read(tmp_path / "tutorial.ipynb", as_version=4)
    committed = nbformat.read(EXAMPLES / "tutorial.ipynb", as_version=4)
    assert [(c.cell_type, c.source) for c in written.cells] == [(c.cell_type, c.source) for c in committed.cells], (
        "examples/tutorial.ipynb is stale: run examples/make_tutorial.py")


@pytest.mark.slow
def test_tutorial_runs_and_agrees_with_the_scripts(notebook, kawasaki_output, choi_output):
    nb, tmp = notebook
    text = notebook_text(nb)
    rms = number(r"RMS position error, first revolution:", text)
    # The registry's diagram and the hand-wired one are the same systems
    # with the same gains: the same number to the printed digits.
    assert rms == pytest.approx(number(r"rms position error per revolution \(mm\):", kawasaki_output[0]), abs=1e-4)
    assert number(r"max grasp violation:", text) < 1e-4
    assert "verdict: asymptotically_stable" in text
    # The notebook's Choi run (the registry's wiring) and the hand-wired one: same 1 s, same number.
    assert number(r"final object error:", text) == pytest.approx(
        number(r"final object position error \(mm\):", choi_output[0]), abs=1e-4)
    figures = sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
    assert figures == 2
    assert "meshcat" in (tmp / "out" / "kawasaki_replay.html").read_text().lower()


def test_check_arms_on_the_worked_example_of_adding_an_arm():
    """docs/adding_an_arm.md's worked example: the user's own arm
    (examples/my_arm.urdf, given by a path relative to the repository, where
    the page says to run it) checked beside a UR5. The numbers the page shows:
    its 13.1 kg, Pinocchio and the regressor against Drake to round-off, the
    start's conditioning and margin (0.1728, 10.9, 0.546 rad)."""
    root = EXAMPLES.parent
    done = subprocess.run([sys.executable, str(EXAMPLES / "check_arms.py"), "--scenario-file",
                           "examples/my_arms_hold.yaml"], cwd=root, capture_output=True, text=True,
                          timeout=TIMEOUT_S, check=False)
    assert done.returncode == 0, done.stderr
    text = done.stdout
    mine = text[text.index("mine: examples/my_arm.urdf"):text.index("ur5: package://")]
    assert "mass 13.1 kg" in mine and "joints      6" in mine
    for what in ("mass matrix", "gravity", "regressor"):
        assert number(what, mine) < 1e-12
    assert number("smallest singular value of J", mine) == pytest.approx(0.1728, abs=1e-4)
    assert number("condition number", mine) == pytest.approx(10.9, abs=0.05)
    assert number("least joint margin", mine) == pytest.approx(0.546, abs=1e-3)
    assert "desired path: every arm follows it" in text
    # Bad input: one line naming the field, exit 2.
    bad = subprocess.run([sys.executable, str(EXAMPLES / "check_arms.py"), "--scenario-file",
                          "examples/my_arms_hold.yaml", "--scenario-text",
                          "{arms: [{name: mine, model: examples/no_arm.urdf}, {name: b, base: [0, 0.5, 0, 0, 0, 0]}]}"],
                         cwd=root, capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines()[-1].startswith("check_arms: error: scenario field 'arms[0].model'")


@pytest.mark.slow
def test_redundant_arms_prints_every_run_s_numbers(tmp_path):
    """examples/redundant_arms.py, 0.2 s of each of its three runs (the README's numbers
    are its 12 s runs): every run completes, the grasp holds to micrometres, the V line
    and each Panda's self-motion line are printed, the JSON has the mixed pair's Panda
    only as a redundant arm."""
    text = run_script("redundant_arms.py", tmp_path, "--duration", "0.2", "--json", "numbers.json")
    assert text.count("(complete)") == 3 and "STOPPED" not in text
    numbers = json.loads((tmp_path / "numbers.json").read_text())
    assert set(numbers) == {"panda_kawasaki", "panda_kawasaki, no null-space term", "mixed_ur5_panda_kawasaki"}
    assert all(r["grasp_violation_max_um"] < 5 for r in numbers.values())
    assert set(numbers["mixed_ur5_panda_kawasaki"]["arms"]) == {"arm_b"}
    assert all(0.2 < a["least_joint_margin_rad"] < 1.0 for r in numbers.values() for a in r["arms"].values())
