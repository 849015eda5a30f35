"""`coop bench` runs end to end and reports every case (no wall time is
asserted: speed targets live in the benchmark itself)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_reports_every_case(tmp_path):
    out = tmp_path / "bench.json"
    result = subprocess.run(
        [sys.executable, "-m", "coopmanip.diagrams.cli", "bench", "--duration", "0.02", "--repeats", "1",
         "--scaling-duration", "0.01", "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    report = json.loads(out.read_text())
    text = json.dumps(report)
    for case in ["plant", "kawasaki", "choi", "idc"]:
        assert f'"{case}"' in text, case
    assert "plant alone" in result.stdout
