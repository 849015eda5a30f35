"""The README's Kawasaki tables are the runs: every number of the results
table and of the sensorless-against-adaptive comparison, recomputed from the
session's 15 s runs of kawasaki_experiment and checked to the digits the
README shows (a quoted 1.03 means the run's value rounds to it: within half a
unit of its last digit).

The runs are deterministic (same scenario, same numbers bit for bit), so the
only tolerance is the README's rounding.
"""

import math
import re
from pathlib import Path

import pytest

from coopmanip.diagrams.analysis.compare import comparison_rows

README = Path(__file__).resolve().parents[1] / "README.md"

# README row -> (summary key, scale)
RESULTS_ROWS = {
    "object position error RMS [mm]": ("object_position_error_rms_per_cycle_m", 1e3),
    "internal force RMS [N]": ("internal_force_rms_per_cycle_N", 1.0),
    "external force error RMS ‖W F − F_o^d‖ [N]": ("external_force_error_rms_per_cycle_N", 1.0),
}


def quoted(text):
    """The float of a README number and half a unit of its last digit."""
    text = text.strip()
    mantissa = text.split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(text.split("e")[1]) if "e" in text else 0
    return float(text), 0.5 * 10.0 ** (exponent - decimals)


def misquotes(lines, actual):
    """The README rows (``| name | v1, v2, ... |``) whose numbers the run's
    ``actual[name]`` (a list) does not round to."""
    bad = []
    for line in lines:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        name, values = cells[0], cells[1:]
        if name not in actual:
            continue
        numbers = [v for cell in values for v in cell.split(",")]
        if len(numbers) != len(actual[name]):
            bad.append(f"{name}: {len(numbers)} numbers quoted, the run has {len(actual[name])}")
            continue
        for text, value in zip(numbers, actual[name]):
            number, half_unit = quoted(text)
            # 1e-9 relative: the float rounding of the quoted number itself.
            if not abs(value - number) <= half_unit * (1 + 1e-9):
                bad.append(f"{name}: README {text.strip()}, run {value:.6g}")
    return bad


def readme_section(title):
    text = README.read_text()
    start = text.index(title)
    end = text.index("\n#", start + len(title))
    return text[start:end].splitlines()


@pytest.fixture(scope="module")
def adaptive(kawasaki_runs):
    return kawasaki_runs.get("adaptive")


@pytest.fixture(scope="module")
def sensorless(kawasaki_runs):
    return kawasaki_runs.get("sensorless")


def results_numbers(summary):
    return {row: [v * scale for v in summary[key]] for row, (key, scale) in RESULTS_ROWS.items()}


@pytest.mark.slow
def test_the_results_table_is_the_run(adaptive):
    _, log, summary, _ = adaptive
    lines = readme_section("### Results")
    assert not misquotes(lines, results_numbers(summary))
    assert sum(line.split("|")[1].strip() in RESULTS_ROWS for line in lines if line.startswith("|")) == 3
    prose = "\n".join(lines)
    mass = re.search(r"Object mass estimate at the end: ([\d.]+) g", prose).group(1)
    grasp = re.search(r"Grasp violation \(sensor frame to grasp point\) at most ([\d.]+) µm", prose).group(1)
    V0, V1 = re.search(r"V goes from ([\d.]+) to ([\d.]+)", prose).groups()
    V = log["lyapunov.V"]
    for text, value in [(mass, summary["object_mass_estimate_kg"] * 1e3),
                        (grasp, summary["max_grasp_violation_m"] * 1e6), (V0, V[0]), (V1, V[-1])]:
        number, half_unit = quoted(text)
        assert abs(value - number) <= half_unit * (1 + 1e-9), (text, value)


@pytest.mark.slow
def test_the_comparison_table_is_the_runs(adaptive, sensorless):
    rows = comparison_rows({"sensorless": sensorless[2], "adaptive": adaptive[2]})
    actual = {column: [rows[0][column], rows[1][column]] for column in rows[0] if column != "variant"}
    lines = [line for line in readme_section("### Sensorless against adaptive") if line.startswith("| ")]
    quoted_rows = [line for line in lines if line.split("|")[1].strip() in actual]
    assert len(quoted_rows) == len(actual)
    # The table puts the two variants in two cells; misquotes reads one list.
    assert not misquotes([_two_cells(line) for line in quoted_rows], actual)


def _two_cells(line):
    """``| name | a | b |`` as ``| name | a, b |``."""
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    return f"| {cells[0]} | {', '.join(cells[1:])} |"


def test_a_misquote_is_caught():
    """The check is not vacuous: a number off by one unit in its last digit,
    a missing number, and the rounding edge."""
    actual = {"x [mm]": [1.03, 0.546]}
    assert not misquotes(["| x [mm] | 1.03, 0.546 |"], actual)
    assert misquotes(["| x [mm] | 1.04, 0.546 |"], actual)
    assert misquotes(["| x [mm] | 1.03, 0.547 |"], actual)
    assert misquotes(["| x [mm] | 1.03 |"], actual)
    assert not misquotes(["| x [mm] | 1.0, 0.55 |"], actual)
    assert misquotes(["| x [mm] | 1.03, 0.6 |"], actual)
    assert quoted("4.0e-06") == (4.0e-06, 0.5e-7)
    assert math.isclose(quoted("0.012")[1], 0.0005)
