"""The cluster path as a user gets it: the project built as a wheel,
installed into a fresh virtual environment outside the checkout, a real
``dask scheduler`` and ``dask worker`` started from that environment as
separate processes on 127.0.0.1, and ``coop sweep --scheduler`` run from
another directory.

Building the wheel and installing it with its dependencies (Drake among
them) takes about a minute; ``.ci/run`` does it once and hands its
environment to this test in ``COOP_WHEEL_VENV`` (a venv whose ``coop`` comes
from the wheel), which is then used as is.
"""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coopmanip.diagrams.analysis.sweep import read_table
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
DURATION = 0.1
STUDY = f"""
name: cluster_hold
kind: simulate
scenario: kawasaki_experiment
scenario_text: "{{duration: {DURATION}, controller: {{type: hold}}, visualization: {{record: false}}}}"
seed: 4
samples: 2
parameters:
  - {{field: object.mass, distribution: uniform, low: 0.03, high: 0.15}}
success:
  - {{metric: object_max_distance_from_start_m, max: 1.0e-5}}
"""
# Where the worker finds coopmanip, asked from the wheel's environment.
WORKER_ORIGIN = """
import importlib.util, json, sys
from distributed import Client
with Client(sys.argv[1], timeout="60s") as client:
    client.wait_for_workers(1, timeout=60)
    origins = client.run(lambda: importlib.util.find_spec("coopmanip.diagrams.analysis.sweep").origin)
    print(json.dumps(list(origins.values())))
"""


def _run(command, **kwargs):
    result = subprocess.run(command, capture_output=True, text=True, check=False, **kwargs)
    assert result.returncode == 0, f"{command}: {result.stdout}\n{result.stderr}"
    return result


def _copy_sources(dest):
    """The checkout's files (tracked and new, not ignored) copied to
    ``dest``, so building leaves nothing (build/, *.egg-info) in the checkout."""
    listed = _run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT).stdout
    for name in filter(None, listed.split("\0")):
        source = ROOT / name
        if source.is_file():
            target = dest / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(source.read_bytes())


@pytest.fixture(scope="module")
def wheel_venv(tmp_path_factory):
    given = os.environ.get("COOP_WHEEL_VENV")
    if given:
        assert (Path(given) / "bin" / "coop").exists(), f"COOP_WHEEL_VENV={given} has no bin/coop"
        return Path(given)
    work = tmp_path_factory.mktemp("wheel")
    _copy_sources(work / "src")
    _run([sys.executable, "-m", "build", "--wheel", "--outdir", str(work / "dist"), str(work / "src")])
    (wheel,) = (work / "dist").glob("coopmanip-*.whl")
    venv = work / "venv"
    _run([sys.executable, "-m", "venv", str(venv)])
    _run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", str(wheel)])
    return venv


def _stop(process):
    """SIGTERM to the process by its id, SIGKILL if it outlives 20 s."""
    if process.poll() is None:
        os.kill(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.kill(process.pid, signal.SIGKILL)
            process.wait()


def _start(command, cwd, env, log):
    return subprocess.Popen(command, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=log)


@pytest.mark.slow
def test_a_study_runs_on_a_separate_scheduler_and_worker_from_the_wheel(wheel_venv, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    dask, python, coop = (str(wheel_venv / "bin" / name) for name in ("dask", "python", "coop"))
    env = {key: value for key, value in os.environ.items() if key not in ("PYTHONPATH", "VIRTUAL_ENV")}
    scheduler_file = tmp_path / "scheduler.json"
    (elsewhere / "study.yaml").write_text(STUDY)
    processes = []
    with contextlib.ExitStack() as stack:
        logs = {name: stack.enter_context(open(tmp_path / f"{name}.log", "w")) for name in ("scheduler", "worker")}
        try:
            scheduler = _start([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                "--scheduler-file", str(scheduler_file)], elsewhere, env, logs["scheduler"])
            processes.append(scheduler)
            deadline = time.monotonic() + 60
            while not scheduler_file.exists() and time.monotonic() < deadline and scheduler.poll() is None:
                time.sleep(0.1)
            assert scheduler_file.exists(), (tmp_path / "scheduler.log").read_text()
            address = json.loads(scheduler_file.read_text())["address"]
            assert address.startswith("tcp://127.0.0.1:")
            worker = _start([dask, "worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
                             "--no-dashboard", "--local-directory", str(tmp_path / "worker")],
                            elsewhere, env, logs["worker"])
            processes.append(worker)
            # The worker runs the wheel's code, not the checkout's.
            origin = _run([python, "-c", WORKER_ORIGIN, address], cwd=elsewhere, env=env, timeout=120).stdout
            (where,) = (Path(p).resolve() for p in json.loads(origin))
            assert where.is_relative_to(wheel_venv.resolve()) and not where.is_relative_to(ROOT), where
            result = _run([coop, "sweep", "--study", "study.yaml", "--scheduler", address, "--out", "out"],
                          cwd=elsewhere, env=env, timeout=300)
            assert f"running 2 on scheduler {address} with 1 worker" in result.stderr
            assert scheduler.poll() is None and worker.poll() is None  # both served the whole study
        finally:
            for process in reversed(processes):
                _stop(process)
    assert all(process.returncode is not None for process in processes)

    out = elsewhere / "out"
    rows = read_table(out / "results.csv")
    assert [int(r["sample"]) for r in rows] == [0, 1]
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["samples"], summary["ok"], summary["failed"]) == (2, 2, 0)
    for i, row in enumerate(rows):
        assert row["status"] == "ok" and row["error"] == "", row["error"]
        # The documented rule: seed from the study seed and the index, mass from the seed.
        seed = int(np.random.SeedSequence(4, spawn_key=(i,)).generate_state(1, dtype=np.uint32)[0])
        mass = np.random.default_rng(seed).uniform(0.03, 0.15)
        assert int(row["seed"]) == seed and float(row["object.mass"]) == mass
        assert float(row["duration_s"]) == DURATION
        # The two wrists carry the block's weight (tolerance: the wrench's
        # settling after 0.1 s, 1e-3 of it, as test_sweep finds at 0.2 s).
        weight = float(row["final_wrench_measured.arm_a[1]"]) + float(row["final_wrench_measured.arm_b[1]"])
        assert weight == pytest.approx(9.81 * mass, rel=1e-3)
        # The same numbers as this process gets from the checkout: one code, one Drake.
        direct = simulate(load_scenario(name="kawasaki_experiment", text=row["scenario_text"]), progress=None)
        for key in ("max_grasp_violation_m", "object_max_distance_from_start_m"):
            assert float(row[key]) == pytest.approx(direct[key], rel=1e-12, abs=1e-18), key
