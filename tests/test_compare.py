"""Sensorless against adaptive (`coop compare`, the paper's Fig. 4 against
Fig. 5): with the wrist sensors the forces are two orders of magnitude
better, and the mass estimate converges where the sensorless one does not.

The 15 s runs are the session's (``kawasaki_runs`` in conftest.py, shared
with test_kawasaki_closed_loop.py); the command itself runs one revolution.
"""

import csv
import json

import pytest

from coopmanip.diagrams.analysis.compare import comparison_rows, format_table, write_comparison_figure
from coopmanip.diagrams.cli import main as cli

NO_REPLAY = "{visualization: {record: false}}"


def last(rows, variant, column):
    (row,) = [r for r in rows if r["variant"] == variant]
    return row[column]


@pytest.fixture(scope="module")
def fifteen_seconds(kawasaki_runs):
    """{variant: (scenario, log, summary, built)} of the README's comparison."""
    return {variant: kawasaki_runs.get(variant) for variant in ("sensorless", "adaptive")}


@pytest.mark.slow
def test_with_the_sensors_the_forces_are_two_orders_of_magnitude_better(fifteen_seconds):
    rows = comparison_rows({v: run[2] for v, run in fifteen_seconds.items()})

    def ratio(column):
        return last(rows, "sensorless", column) / last(rows, "adaptive", column)

    # Last revolution: external force error 0.40 N against 0.0026 N (157
    # times), internal force 2.27 N against 0.006 N (374 times; the
    # sensorless arms squeeze the block with forces they do not know of).
    # The margin is a quarter of each: both ratios still grow by the
    # revolution (external: 31, 98, 157 over revolutions 3-5).
    assert ratio("external force error RMS, last rev [N]") == pytest.approx(157, rel=0.25)
    assert ratio("internal force RMS, last rev [N]") == pytest.approx(374, rel=0.25)
    assert ratio("internal force RMS, first rev [N]") > 30  # measured 63
    # Position is a trade: the stiff sensorless motion controller is 16
    # times better in the first revolution, the adaptive one 4.4 times
    # better in the last, once its mass estimate has caught up.
    assert 1 / ratio("position error RMS, first rev [mm]") == pytest.approx(16, rel=0.25)
    assert ratio("position error RMS, last rev [mm]") == pytest.approx(4.35, rel=0.25)
    # The sensorless mass estimate reaches 8.25 g of 50 g in 15 s; the
    # adaptive one 49.89 g.
    assert last(rows, "sensorless", "mass estimate, end [g]") == pytest.approx(8.25, rel=0.1)
    assert last(rows, "adaptive", "mass estimate, end [g]") == pytest.approx(50.0, rel=0.003)
    # Both hold the grasp (6.1 um and 1.6 um).
    assert last(rows, "sensorless", "max grasp violation [um]") < 10
    assert last(rows, "adaptive", "max grasp violation [um]") < 3
    table = format_table(rows).splitlines()
    assert table[0].split() == ["sensorless", "adaptive"]
    assert len(table) == 1 + len(rows[0]) - 1


@pytest.mark.slow
def test_the_comparison_figure(fifteen_seconds, tmp_path):
    path = tmp_path / "compare.png"
    write_comparison_figure(path, {v: run[1] for v, run in fifteen_seconds.items()}, fifteen_seconds["adaptive"][0])
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000


def coop_compare(capsys, *args):
    try:
        code = cli.main(["compare", *args])
    except SystemExit as e:  # argparse
        code = e.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.slow
def test_coop_compare_writes_the_table_the_figure_and_the_summaries(tmp_path, capsys):
    out = tmp_path / "compare"
    code, stdout, stderr = coop_compare(capsys, "--scenario-text", NO_REPLAY, "--duration", "3", "--out", str(out))
    assert code == 0, stderr
    assert sorted(p.name for p in out.iterdir()) == ["compare.csv", "compare.json", "compare.png",
                                                     "provenance.json", "scenario.yaml"]
    result = json.loads((out / "compare.json").read_text())
    assert list(result["summaries"]) == ["sensorless", "adaptive"]
    with (out / "compare.csv").open() as f:
        table = list(csv.DictReader(f))
    assert [r["variant"] for r in table] == ["sensorless", "adaptive"]
    for row, written in zip(result["rows"], table):
        for column, value in row.items():
            if column != "variant":
                assert float(written[column]) == pytest.approx(value, rel=1e-12)
    # One revolution already shows the internal force: 2.3 N against 0.04 N.
    internal = "internal force RMS, first rev [N]"
    assert float(table[0][internal]) > 20 * float(table[1][internal])
    assert "sensorless" in stdout and "adaptive" in stdout
    assert [p.name for p in tmp_path.iterdir()] == ["compare"]


@pytest.mark.parametrize("args, field", [
    (["--duration", "2"], "duration"),  # shorter than one revolution (3 s)
    (["--variants", "adaptive", "magic"], "--variants"),
    (["--scenario-text", "{trajectory: {type: hold}}"], "duration"),
])
def test_coop_compare_refuses_what_it_cannot_compare(tmp_path, capsys, args, field):
    code, _stdout, stderr = coop_compare(capsys, "--scenario-text", NO_REPLAY, *args, "--out", str(tmp_path / "c"))
    assert code == 2, stderr
    (line,) = stderr.strip().splitlines()
    assert line.startswith("coop: error:") and f"'{field}'" in line, line
    assert list(tmp_path.iterdir()) == []
