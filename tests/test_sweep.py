"""Studies on Dask: sampling, the table against direct simulate() calls,
failed samples, resume after a kill, the command line.

One LocalCluster (2 worker processes on 127.0.0.1) serves the in-process
tests through its scheduler address, the path of ``--scheduler``; the
command-line tests start their own, the default path.
"""

import dataclasses as dc
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import dask
import numpy as np
import pytest

from coopmanip.diagrams.analysis.sweep import (
    TIMING_COLUMNS,
    Cluster,
    Parameter,
    Study,
    StudyError,
    load_study,
    make_tasks,
    num_samples,
    read_table,
    run_study,
    sample_values,
)
from coopmanip.diagrams.analysis.sweep.kinds import KINDS, register_kind
from coopmanip.diagrams.analysis.sweep.metric_check import check_metrics
from coopmanip.diagrams.config.scenario import per_arm, scenario_data
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"
SHORT = "{duration: 0.2, controller: {type: hold}, visualization: {record: false}}"


def write_study(path, text):
    path.write_text(text)
    return load_study(path)


@pytest.fixture(scope="module")
def scheduler():
    with Cluster(workers=2) as cluster:
        yield cluster.client.scheduler.address


def test_cluster_listens_on_loopback_only_with_worker_processes():
    import psutil

    with Cluster(workers=2) as cluster:
        assert len(cluster.client.nthreads()) == 2
        worker_pids = set(cluster.client.run(os.getpid).values())
        assert len(worker_pids) == 2 and os.getpid() not in worker_pids
        # The workers run without the statistical profiler and with slow admin
        # ticks (LOCAL_CLUSTER_CONFIG: they took ~15 % of a sample's CPU),
        # and one BLAS thread each (a sample is one thread's work).
        settings = cluster.client.run(lambda: (
            dask.config.get("distributed.worker.profile.enabled"), dask.config.get("distributed.admin.tick.interval"),
            os.environ.get("OMP_NUM_THREADS"), os.environ.get("OPENBLAS_NUM_THREADS")))
        assert set(settings.values()) == {(False, "1s", "1", "1")}
        assert dask.config.get("distributed.worker.profile.enabled")  # the caller's config is untouched
        workers = [psutil.Process(pid) for pid in worker_pids]
        me = psutil.Process()
        listening = [
            c.laddr.ip for p in [me, *me.children(recursive=True)]
            for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN
        ]
        assert listening and set(listening) == {"127.0.0.1"}
    _, alive = psutil.wait_procs(workers, timeout=10)
    assert alive == []  # shut down cleanly


def test_seeds_and_values_follow_the_documented_rule(tmp_path):
    study = write_study(tmp_path / "s.yaml", """
seed: 11
samples: 3
parameters:
  - {field: controller.hold.arm_damping, distribution: grid, values: [0.1, 0.2]}
  - {field: object.mass, distribution: uniform, low: 0.02, high: 0.2}
  - {field: controller.kawasaki.variant, distribution: choice, values: [adaptive, known], weights: [1, 3]}
  - {field: object.inertia, distribution: normal, mean: 1e-5, std: 1e-6}
""")
    assert num_samples(study) == 6
    for i in range(6):
        seed, values = sample_values(study, i)
        expected_seed = int(np.random.SeedSequence(11, spawn_key=(i,)).generate_state(1, dtype=np.uint32)[0])
        assert seed == expected_seed
        rng = np.random.default_rng(seed)
        assert values == {
            "controller.hold.arm_damping": [0.1, 0.2][i // 3],
            "object.mass": rng.uniform(0.02, 0.2),
            "controller.kawasaki.variant": ["adaptive", "known"][rng.choice(2, p=[0.25, 0.75])],
            "object.inertia": rng.normal(1e-5, 1e-6),
        }
    # A sample depends on the study seed and its index only: more samples keep the old ones,
    # another study seed changes them all.
    grown = dc.replace(study, samples=50)
    assert [sample_values(grown, i) for i in (0, 1, 2)] == [sample_values(study, i) for i in (0, 1, 2)]
    other = dc.replace(study, seed=12)
    assert all(sample_values(other, i)[0] != sample_values(study, i)[0] for i in range(6))


def test_distributions_cover_their_ranges():
    study = Study(seed=5, samples=2000, parameters=[
        Parameter(field="a", distribution="uniform", low=1.0, high=100.0, log=True),
        Parameter(field="b", distribution="normal", mean=3.0, std=0.5),
        Parameter(field="c", distribution="choice", values=["x", "y", "z"]),
    ])
    draws = [sample_values(study, i)[1] for i in range(2000)]
    a = np.log10([d["a"] for d in draws])
    assert a.min() >= 0 and a.max() <= 2 and abs(a.mean() - 1.0) < 0.05  # log-uniform
    b = np.array([d["b"] for d in draws])
    assert abs(b.mean() - 3.0) < 0.05 and abs(b.std() - 0.5) < 0.05
    counts = {v: sum(d["c"] == v for d in draws) for v in "xyz"}
    assert all(600 < n < 730 for n in counts.values()), counts
    grid = Study(samples=1, parameters=[
        Parameter(field="a", distribution="grid", low=1.0, high=1000.0, count=4, log=True),
        Parameter(field="b", distribution="grid", values=[1, 2]),
    ])
    points = [sample_values(grid, i)[1] for i in range(num_samples(grid))]
    assert [p["a"] for p in points] == pytest.approx([1, 1, 10, 10, 100, 100, 1000, 1000])
    assert [p["b"] for p in points] == [1, 2] * 4


def test_overrides_are_scenario_text_and_reach_list_entries(tmp_path):
    study = write_study(tmp_path / "s.yaml", f"""
scenario_text: "{SHORT}"
seed: 2
parameters:
  - field: arms[1].grasp.position[0]
    distribution: uniform
    low: 0.02
    high: 0.024
  - field: controller.kawasaki.arm_gain[0]
    also: ["controller.kawasaki.arm_gain[1]"]
    distribution: grid
    values: [300, 700]
""")
    tasks = make_tasks(study)
    assert len(tasks) == 2
    for task in tasks:
        scenario = load_scenario(text=task.scenario_text)
        gain = task.values["controller.kawasaki.arm_gain[0]"]
        assert scenario.controller.kawasaki.arm_gain == [gain, gain, 5.0]
        assert scenario.arms[1].grasp.position == [task.values["arms[1].grasp.position[0]"], 0.0]
        # Everything else is the base scenario's (the study's scenario_text on the default scenario).
        assert scenario.arms[0] == load_scenario(text=SHORT).arms[0]
        assert scenario.duration == 0.2 and scenario.controller.type == "hold"


def test_a_per_arm_map_entry_starts_from_the_all_entry(tmp_path):
    study = write_study(tmp_path / "s.yaml", """
scenario_text: "{sensors: {wrench_bias: {all: [0.1, 0.2, 0.0]}}}"
parameters:
  - {field: "sensors.wrench_bias.arm_b[1]", distribution: grid, values: [0.5, 0.7]}
""")
    tasks = make_tasks(study)
    for task, value in zip(tasks, [0.5, 0.7]):
        scenario = load_scenario(text=task.scenario_text)
        bias = per_arm(scenario.sensors.wrench_bias, scenario.arm_names())
        # arm_b's bias is the "all" entry with one component sampled; arm_a keeps "all".
        assert bias["arm_b"].tolist() == [0.1, value, 0.0]
        assert bias["arm_a"].tolist() == [0.1, 0.2, 0.0]
    # Without an "all" entry there is nothing to start from: the study names the field.
    with pytest.raises(StudyError) as e:
        make_tasks(write_study(tmp_path / "s.yaml", (
            "parameters: [{field: 'sensors.wrench_bias.arm_b[1]', distribution: uniform, low: 0, high: 1}]")))
    assert e.value.field == "parameters.field" and "no field 'arm_b'" in str(e.value)


def test_a_scenario_seed_field_receives_the_sample_seed(tmp_path):
    @dc.dataclass
    class Noisy:
        seed: int = 0
        gain: float = 1.0

    study = write_study(tmp_path / "s.yaml", "seed: 9\nsamples: 3\n"
                        "parameters: [{field: gain, distribution: uniform, low: 1, high: 2}]")
    tasks = make_tasks(study, base=Noisy())
    assert len({t.seed for t in tasks}) == 3
    for task in tasks:
        assert task.scenario_text == f"{{seed: {task.seed}, gain: {task.values['gain']!r}}}"

    @dc.dataclass
    class Sensors:
        random_seed: int = 0

    @dc.dataclass
    class Nested:
        sensors: Sensors = dc.field(default_factory=Sensors)
        gain: float = 1.0

    for task in make_tasks(study, base=Nested()):
        assert task.scenario_text.startswith(f"{{sensors: {{random_seed: {task.seed}}}, gain: ")
    # A swept seed is the study's to set.
    swept = write_study(tmp_path / "s.yaml", "samples: 2\n"
                        "parameters: [{field: sensors.random_seed, distribution: choice, values: [7]}]")
    assert [t.scenario_text for t in make_tasks(swept, base=Nested())] == ["{sensors: {random_seed: 7}}"] * 2


@pytest.mark.parametrize("text, field", [
    ("parameters: [{field: object.mas, distribution: uniform, low: 0, high: 1}]", "parameters.field"),
    ("parameters: [{field: object.mass, distribution: gaussian, mean: 0, std: 1}]",
     "parameters[0].distribution"),
    ("parameters: [{field: object.mass, distribution: uniform, low: 2, high: 1}]", "parameters[0].high"),
    ("parameters: [{field: object.mass, distribution: uniform, mean: 1, low: 0, high: 1}]",
     "parameters[0].mean"),
    ("parameters: [{field: object.size, distribution: uniform, low: 0, high: 1}]", "parameters.field"),
    ("parameters: [{field: 'arms[5].base[0]', distribution: uniform, low: 0, high: 1}]", "parameters.field"),
    ("parameters: [{field: arms[0].base[0], distribution: uniform}]", "yaml"),
    ("parameters: [{field: object.mass, distribution: choice, values: [a]}]", "parameters"),
    ("samples: 0", "samples"),
    ("kind: not a name", "kind"),
    ("kind: coopmanip.diagrams.nowhere:analyze", "kind"),
    ("kind: nowhere_package.module:analyze", "kind"),
    ("bogus: 1", "yaml"),
    # Metric names, checked before the first sample by a short probe.
    ("metrics: [object_max_distance_from_strat_m]", "metrics[0]"),
    ("success: [{metric: max_grasp_violaton_m, max: 1.0}]", "success[0].metric"),
    ("metrics: ['final_wrench_measured.arm_a[3]']", "metrics[0]"),
])
def test_bad_studies_name_the_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(f'scenario_text: "{SHORT}"\n{text}\n')
    with pytest.raises(StudyError) as e:
        run_study(load_study(path), tmp_path / "out", progress=None)
    assert e.value.field == field
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_table_matches_direct_simulate_calls_and_reruns_reproduce_it(tmp_path, scheduler):
    study = load_study(STUDIES / "hold_mass_damping.yaml")
    assert num_samples(study) == 8
    summary = run_study(study, tmp_path / "a", scheduler=scheduler, progress=None)
    assert summary["samples"] == 8 and summary["ok"] == 8 and summary["ran_now"] == 8
    rows = read_table(tmp_path / "a" / "results.csv")
    assert [int(r["sample"]) for r in rows] == list(range(8))
    for i, row in enumerate(rows):
        # The sample's values from its seed alone, by the documented rule.
        seed = int(row["seed"])
        assert seed == int(np.random.SeedSequence(1, spawn_key=(i,)).generate_state(1, dtype=np.uint32)[0])
        damping = [0.2, 1.0][i // 4]
        mass = np.random.default_rng(seed).uniform(0.02, 0.2)
        assert float(row["controller.hold.arm_damping"]) == damping
        assert float(row["object.mass"]) == mass
        scenario = load_scenario(text=SHORT[:-1] + f", object: {{mass: {mass!r}}}, "
                                      f"controller: {{type: hold, hold: {{arm_damping: {damping!r}}}}}}}")
        direct = simulate(scenario, progress=None)
        assert row["status"] == "ok" and row["error"] == ""
        for key in ("max_grasp_violation_m", "object_max_distance_from_start_m", "object_final_pose[1]",
                    "final_wrench_measured.arm_a[1]"):
            assert float(row[key]) == pytest.approx(_dig(direct, key), rel=1e-9, abs=1e-15), key
        # The weight is carried: 9.81 m/s^2 times the sampled mass, shared by the two arms.
        weight = float(row["final_wrench_measured.arm_a[1]"]) + float(row["final_wrench_measured.arm_b[1]"])
        assert weight == pytest.approx(9.81 * mass, rel=1e-3)
        assert row["success"] == str(float(row["object_max_distance_from_start_m"]) <= 1e-5)
        # The sample's whole scenario, resolved: loaded as a file it is the
        # scenario the sample ran, its own seed included.
        resolved = tmp_path / f"sample_{i}.yaml"
        resolved.write_text(row["resolved_scenario"])
        sample = load_scenario(filename=resolved)
        assert scenario_data(sample) == scenario_data(load_scenario(name=study.scenario, text=row["scenario_text"]))
        assert sample.sensors.random_seed == seed and sample.object.mass == mass
    # The study's folder: its base scenario resolved, and what ran it.
    assert scenario_data(load_scenario(filename=tmp_path / "a" / "scenario.yaml")) == scenario_data(
        load_scenario(name=study.scenario, text=study.scenario_text))
    assert json.loads((tmp_path / "a" / "provenance.json").read_text())["version"] == "0.1.0"
    figures = sorted(p.name for p in (tmp_path / "a" / "figures").iterdir())
    assert figures == ["controller.hold.arm_damping.png", "object.mass.png"]
    assert all((tmp_path / "a" / "figures" / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for f in figures)
    # A rerun into a fresh folder reproduces every column but the timings.
    run_study(study, tmp_path / "b", scheduler=scheduler, progress=None)
    again = read_table(tmp_path / "b" / "results.csv")
    def untimed(table):
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in table]

    assert untimed(again) == untimed(rows)
    assert any(r["wall_time_s"] != s["wall_time_s"] for r, s in zip(rows, again))  # they did run twice


def _dig(summary, key):
    value = summary
    for part in key.replace("]", "").replace("[", ".").split("."):
        value = value[int(part)] if part.isdigit() else value[part]
    return value


def fake_stability(scenario):
    """An analysis kind for the tests: numbers from the scenario alone."""
    if scenario.controller.hold.arm_damping > 0.8:
        raise RuntimeError("no analysis above 0.8")
    return {"max_real_part": -scenario.controller.hold.arm_damping, "certified": scenario.object.mass < 0.1,
            "eigenvalues": np.array([-1.0 + 2.0j, -1.0 - 2.0j])}


def test_metric_errors_say_what_is_wrong(tmp_path):
    """The nearest name of a misspelled metric; a per-revolution entry a run
    too short for a revolution cannot have; a module path of the project
    instead of its registered kind."""
    cases = [
        ("metrics: [object_max_distance_from_strat_m]", "did you mean 'object_max_distance_from_start_m'"),
        ("success: [{metric: max_grasp_violaton_m, max: 1.0}]", "did you mean 'max_grasp_violation_m'"),
        (('scenario_text: "{duration: 0.2, controller: {type: kawasaki}, visualization: {record: false}}"\n'
          "metrics: ['object_position_error_rms_per_cycle_m[-1]']"),
         "a run of 0.2 s covers 0 complete revolutions of the 3 s path: entry -1 does not exist"),
        ("kind: coopmanip.diagrams.analysis.stability:analyze",
         ("names a module path of the project; name a registered kind instead: it is the registered kind "
          "'stability'")),
    ]
    for text, message in cases:
        path = tmp_path / "bad.yaml"
        head = "" if text.startswith("scenario_text") else f'scenario_text: "{SHORT}"\n'
        path.write_text(head + text + "\n")
        with pytest.raises(StudyError) as e:
            run_study(load_study(path), tmp_path / "out", progress=None)
        assert message in str(e.value), str(e.value)
        assert not (tmp_path / "out").exists()
    # A registered kind of the user's runs by its name.
    register_kind("fake_stability", fake_stability)
    try:
        study = write_study(tmp_path / "ok.yaml", f'kind: fake_stability\nscenario_text: "{SHORT}"\n'
                            "metrics: [max_real_part, 'eigenvalues[1].real']\n")
        check_metrics(study, make_tasks(study))
    finally:
        KINDS.pop("fake_stability")


def test_an_analysis_kind_and_failed_samples_are_rows(tmp_path, scheduler):
    study = write_study(tmp_path / "s.yaml", f"""
kind: {__name__}:fake_stability
scenario_text: "{SHORT}"
seed: 3
samples: 3
parameters:
  - {{field: controller.hold.arm_damping, distribution: grid, values: [0.5, -1.0, 0.9]}}
  - {{field: object.mass, distribution: uniform, low: 0.05, high: 0.15}}
metrics: [max_real_part]
success: [{{metric: certified, min: 1}}]
""")
    summary = run_study(study, tmp_path / "out", scheduler=scheduler, progress=None)
    rows = read_table(tmp_path / "out" / "results.csv")
    assert len(rows) == summary["samples"] == 9
    for row in rows:
        damping, mass = float(row["controller.hold.arm_damping"]), float(row["object.mass"])
        if damping < 0:  # the scenario's validation applies to every sample
            assert row["status"] == "failed"
            assert row["error"] == ("ScenarioError: scenario field 'controller.hold.arm_damping' = -1.0: "
                                    "must be a finite number >= 0")
        elif damping > 0.8:
            assert row["status"] == "failed" and row["error"] == "RuntimeError: no analysis above 0.8"
        else:
            assert row["status"] == "ok" and float(row["max_real_part"]) == -damping
            assert row["certified"] == row["success"] == str(mass < 0.1)
            assert (row["eigenvalues[1].real"], row["eigenvalues[1].imag"]) == ("-1.0", "-2.0")
    assert summary["failed"] == 6
    assert summary["success"] == sum(r["success"] == "True" for r in rows)
    journal = [json.loads(line) for line in (tmp_path / "out" / "results.jsonl").read_text().splitlines()]
    assert any("Traceback" in row.get("traceback", "") for row in journal if row["status"] == "failed")


def test_resume_refuses_another_study_and_extends_a_grown_one(tmp_path, scheduler):
    path = tmp_path / "s.yaml"
    base = (f'kind: {__name__}:fake_stability\nscenario_text: "{SHORT}"\nsamples: 4\n'
            "parameters: [{field: object.mass, distribution: uniform, low: 0.05, high: 0.15}]\n")
    run_study(write_study(path, "seed: 1\n" + base), tmp_path / "out", scheduler=scheduler, progress=None)
    with pytest.raises(StudyError, match="different study"):
        run_study(write_study(path, "seed: 2\n" + base), tmp_path / "out", scheduler=scheduler, progress=None)
    # Growing the study keeps its first samples and runs only the new ones.
    grown = run_study(write_study(path, "seed: 1\n" + base.replace("samples: 4", "samples: 6")),
                      tmp_path / "out", scheduler=scheduler, progress=None)
    assert (grown["resumed"], grown["ran_now"], grown["samples"]) == (4, 2, 6)


def coop(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "coopmanip.diagrams.cli.main", *args], check=False, cwd=ROOT, capture_output=True,
                          text=True, timeout=120, **kwargs)


@pytest.mark.slow
def test_a_killed_study_resumes_without_redoing_rows(tmp_path):
    study = tmp_path / "s.yaml"
    study.write_text(f"""
scenario_text: "{SHORT.replace('0.2', '0.6')}"
seed: 5
samples: 10
parameters: [{{field: object.mass, distribution: uniform, low: 0.03, high: 0.1}}]
""")
    out = tmp_path / "out"
    journal = out / "results.jsonl"
    command = [sys.executable, "-m", "coopmanip.diagrams.cli.main", "sweep", "--study", str(study), "--out", str(out),
               "--workers", "2"]
    first = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and first.poll() is None:
            if journal.exists() and len(journal.read_text().splitlines()) >= 3:
                break
            time.sleep(0.02)
    finally:
        os.killpg(first.pid, signal.SIGKILL)  # the CLI, its cluster and its workers
        first.wait()
    before = journal.read_text().splitlines()
    assert 3 <= len(before) < 10, "the study must be killed midway for this test to mean anything"
    with open(journal, "a") as f:  # as if killed in the middle of writing a row
        f.write('{"sample": 9, "seed": 12')
    assert not (out / "results.csv").exists()
    second = coop("sweep", "--study", str(study), "--out", str(out))
    assert second.returncode == 0, second.stderr
    assert f"{len(before)} already in" in second.stderr
    assert f"running {10 - len(before)} on a local cluster" in second.stderr
    after = journal.read_text().splitlines()
    assert after[:len(before)] == before  # the rows already written were kept, not redone
    assert sorted(json.loads(line)["sample"] for line in after) == list(range(10))
    rows = read_table(out / "results.csv")
    assert [int(r["sample"]) for r in rows] == list(range(10))
    assert all(r["status"] == "ok" for r in rows)
    assert "10/10 done, 0 failed" in second.stderr


@pytest.mark.parametrize("args", [
    ["--study", "missing.yaml"],
    ["--study", str(STUDIES / "hold_mass_damping.yaml"), "--workers", "0"],
    ["--study", str(STUDIES / "hold_mass_damping.yaml"), "--workers", "1", "--scheduler", "tcp://127.0.0.1:1"],
    ["--study", str(STUDIES / "hold_mass_damping.yaml"), "--scheduler", "tcp://127.0.0.1:1"],
])
def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path, args):
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"}  # nothing listens on port 1
    result = coop("sweep", *args, "--out", str(tmp_path / "out"), env=env)
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("coop: error:") and len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_shipped_studies_load():
    kawasaki = load_study(STUDIES / "kawasaki_mass_inertia.yaml")
    tasks = make_tasks(kawasaki)
    assert len(tasks) == 128
    for task in tasks:  # every sample is a valid scenario of the two variants
        scenario = load_scenario(text=task.scenario_text)
        assert scenario.controller.type == "kawasaki"
        assert scenario.controller.kawasaki.variant in ("adaptive", "adaptive_object")
        assert 0.05 <= scenario.object.mass <= 0.2
        # In-plane inertia of a rigid body whose other moments come from the box.
        assert 2.5e-6 <= scenario.object.inertia <= min(1e-5, 2.17e-4 * scenario.object.mass)
    assert sum(t.values["controller.kawasaki.variant"] == "adaptive" for t in tasks) == 64
    choi = load_study(STUDIES / "choi_gains.yaml")
    assert choi.kind == "stability" and num_samples(choi) == 100
    values = [sample_values(choi, i)[1] for i in range(100)]
    stiffness = sorted({v["controller.choi.object_stiffness[0]"] for v in values})
    assert stiffness == pytest.approx(np.linspace(-250, 2000, 10))
    assert 0.0 in stiffness  # the stability boundary is on the grid
    damping = sorted({v["controller.choi.object_damping[0]"] for v in values})
    assert damping == pytest.approx(np.geomspace(1, 1000, 10))
    assert len({tuple(v.values()) for v in values}) == 100
