"""`coop bench` runs end to end and reports every case (no wall time is
asserted: speed targets live in the benchmark itself)."""

import json
import subprocess
import sys

import pytest


@pytest.mark.slow
def test_bench_reports_every_case(tmp_path):
    out = tmp_path / "bench.json"
    result = subprocess.run(
        [sys.executable, "-m", "coopmanip.diagrams.cli.main", "bench", "--duration", "0.02", "--repeats", "1",
         "--scaling-duration", "0.01", "--study-samples", "2", "--study-duration", "0.05", "--spatial-duration", "0.01",
         "--spatial-run-duration", "0.02", "--long-run-durations", "0.5", "1.0", "--out", str(out)],
        cwd=tmp_path, capture_output=True, text=True, timeout=600, check=False,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    report = json.loads(out.read_text())
    text = json.dumps(report)
    for case in ["plant", "kawasaki", "choi", "idc"]:
        assert f'"{case}"' in text, case
    assert "plant alone" in result.stdout
    studies = report["studies"]
    for key in ("direct", "workers_1", "workers_2"):
        assert studies[key]["samples_per_hour"] > 0 and studies[key].get("failed", 0) == 0, (key, studies[key])
    assert {t["key"] for t in report["targets"]} >= {"workers_1_over_direct", "direct_over_workers_2",
                                                     "spatial_kawasaki_ratio", "spatial_run_wall_s"}
    spatial = report["spatial"]
    assert set(spatial["runs"]) == {"spatial_plant", "spatial_kawasaki", "spatial_choi", "spatial_idc"}
    assert set(spatial["panda_runs"]) == {"panda_plant", "panda_kawasaki", "panda_choi"}
    assert all(r["ratio_to_plant"] > 0 for r in spatial["panda_runs"].values())
    assert "two Pandas (7 joints)" in result.stdout
    # The Panda's regressor (7 joints), the UR5's (6) and the planar arms' (3) are all timed.
    assert sorted(r["joints"] for r in spatial["regressor"].values()) == [3, 3, 6, 7]
    assert spatial["whole_run"]["complete"] is True
    # The plant's cost with the friction grasp beside the weld's.
    assert set(report["grasp"]["runs"]) == {"plant_weld", "plant_friction"}
    assert report["grasp"]["runs"]["plant_weld"]["ratio_to_plant"] == 1.0
    assert "held by two 80 mm hydroelastic pads" in result.stdout
    # The long-run case: the long run through the run loop, a fresh short
    # run beside its first and its last window, every log streamed (every
    # tick of the 0.5 ms control period: 1001, 2001 and 1001 samples).
    long_run = report["run_length"]
    assert [long_run[k]["samples"] for k in ("short", "long", "short_again")] == [1001, 2001, 1001]
    assert long_run["late_over_early"] > 0
    assert "run_length_late_over_early" in {t["key"] for t in report["targets"]}
    assert "Long run" in result.stdout


def test_bench_refuses_long_run_durations_it_cannot_pair():
    """The long-run case pairs the long run's first and last window with a
    short run chunk by chunk: durations that are not whole chunks, or a long
    run shorter than two windows, are bad input (exit 2, one line)."""
    for durations, words in ((["15", "20"], "at least twice"), (["15.1", "40"], "whole number of 0.25 s chunks")):
        result = subprocess.run(
            [sys.executable, "-m", "coopmanip.diagrams.cli.main", "bench", "--long-run-durations", *durations],
            capture_output=True, text=True, timeout=120, check=False,
        )
        assert result.returncode == 2, result.stderr
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and "--long-run-durations" in lines[0] and words in lines[0], lines
