"""The README's stability numbers are the analysis's: the two tables after "**Eigenvalues.**" in
the Choi section are read, each row's case run through ``analyze`` (what ``coop stability``
prints), and every number compared to the digits the README shows (half a unit of its last digit),
or, where the cell says ``<`` or ``>``, as a bound. A change of the code that moves a quoted number,
or a README edit that misquotes one, fails here."""

import functools
import re
from pathlib import Path

import numpy as np
import pytest

from coopmanip.diagrams.analysis.stability import analyze
from coopmanip.diagrams.run.scenarios import load_scenario

README = Path(__file__).resolve().parents[1] / "README.md"
UNSTABLE = "{controller: {choi: {object_stiffness: [-100.0, 500.0, 5.0]}}}"
ARM_OBJECT = "{controller: {choi: {decoupling: arm_object}}}"
ZERO_PLANAR = "{controller: {choi: {object_damping: [0, 0, 0], object_stiffness: [0, 0, 0]}}}"
ZERO_SPATIAL = "{controller: {choi: {object_damping: [0, 0, 0, 0, 0, 0], object_stiffness: [0, 0, 0, 0, 0, 0]}}}"
# The first cell of a row -> (scenario, scenario text, where).
CASES = {
    "`choi_closed`": ("choi_closed", None, "pose"),
    "`choi_closed --trajectory`": ("choi_closed", None, "trajectory"),
    "`choi_closed`, K_o,x = −100 N/m": ("choi_closed", UNSTABLE, "pose"),
    "`choi_open` (12 modes)": ("choi_open", None, "pose"),
    "`choi_open`": ("choi_open", None, "pose"),
    "`choi_closed --trajectory`, `arm_object`": ("choi_closed", ARM_OBJECT, "trajectory"),
    "`choi_closed`, object gains zero": ("choi_closed", ZERO_PLANAR, "pose"),
    "`spatial_choi_closed` (12 modes)": ("spatial_choi_closed", None, "pose"),
    "`spatial_choi_closed`": ("spatial_choi_closed", None, "pose"),
    "`spatial_choi_open` (24 modes)": ("spatial_choi_open", None, "pose"),
    "`spatial_choi_open`": ("spatial_choi_open", None, "pose"),
    "`spatial_choi_closed`, object gains zero": ("spatial_choi_closed", ZERO_SPATIAL, "pose"),
}
NUMBER = re.compile(r"[−+-]?\d+(?:\.\d+)?(?:·10[⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+)?")
SUPERSCRIPTS = str.maketrans("⁻⁰¹²³⁴⁵⁶⁷⁸⁹", "-0123456789")


def readme_tables():
    """The two tables after "**Eigenvalues.**": lists of rows, each a list of cells."""
    lines = README.read_text().split("**Eigenvalues.**", 1)[1].splitlines()
    tables, rows = [], []
    for line in lines:
        if line.startswith("|"):
            if not set(line) <= set("|-"):
                rows.append([cell.strip() for cell in line.strip("|").split("|")])
        elif rows:
            tables.append(rows[1:])  # without the header
            rows = []
            if len(tables) == 2:
                return tables
    raise AssertionError("the README has no two stability tables after **Eigenvalues.**")


def quoted(cell):
    """(relation, [(value, tolerance)]) of a cell: "=", "<" or ">"; the tolerance half a unit of
    the last digit shown."""
    relation = cell[0] if cell[0] in "<>" else "="
    out = []
    for text in NUMBER.findall(cell):
        mantissa, _, exponent = text.replace("−", "-").partition("·10")
        scale = 10.0 ** int(exponent.translate(SUPERSCRIPTS)) if exponent else 1.0
        decimals = len(mantissa.partition(".")[2])
        out.append((float(mantissa) * scale, 0.5 * 10.0 ** -decimals * scale))
    return relation, out


@functools.cache
def report(case):
    name, text, at = CASES[case]
    return analyze(load_scenario(name=name, text=text), at=at)


def eigenvalue_numbers(cell, results, which):
    """The numbers a cell of the eigenvalue table quotes, as the cell's wording reads them:
    "slowest real part A to B" (the range of the largest real part over the poses); one number
    (the largest real part); "slowest a ± bj" (the eigenvalue of the largest real part); "a ± bj to
    c ± dj" (the slowest, then the fastest); else every eigenvalue of the upper half plane, fastest
    first."""
    eig = [np.asarray(r["eigenvalues_drake"]["slow"] if which == "drake" else r["eigenvalues_analytic"])
           for r in results]
    if "slowest real part" in cell:
        largest = [e.real.max() for e in eig]
        return [min(largest), max(largest)]
    e = eig[0]
    upper = np.array(sorted({(round(z.real, 9), round(abs(z.imag), 9)) for z in e}))
    slowest, fastest = upper[np.argmax(upper[:, 0])], upper[np.argmin(upper[:, 0])]
    if "j" not in cell:
        return [e.real.max()]
    if "slowest" in cell:
        return list(slowest)
    if " to " in cell:
        return [*slowest, *fastest]
    return list(upper.ravel())


def check(cell, computed):
    relation, numbers = quoted(cell)
    assert len(numbers) == len(computed), f"{cell!r} quotes {len(numbers)} numbers, the analysis gives {computed}"
    for (value, tolerance), actual in zip(numbers, computed):
        if relation == "<":
            assert actual < value, f"{cell!r}: {actual:.3g}"
        elif relation == ">":
            assert actual > value, f"{cell!r}: {actual:.3g}"
        else:
            assert actual == pytest.approx(value, abs=tolerance * (1 + 1e-9)), f"{cell!r}: {actual!r}"


def test_the_readme_eigenvalue_table_is_the_analysis():
    rows = readme_tables()[0]
    assert len(rows) == 7
    for case, analytic, drake, difference in rows:
        results = [r for r in report(case)["results"] if r["reachable"]]
        check(analytic, eigenvalue_numbers(analytic, results, "analytic"))
        if drake != "—":
            check(drake, eigenvalue_numbers(drake, results, "drake"))
        check(difference, [100 * max(r["eigenvalues_drake"]["max_relative_error"] for r in results)])


def test_the_readme_lyapunov_and_residual_table_is_the_analysis():
    rows = readme_tables()[1]
    assert len(rows) == 6
    for case, lambda_2, Lambda_2, relative, absolute in rows:
        (r,) = report(case)["results"]
        check(lambda_2, [r["lyapunov"]["lambda_2"]])
        check(Lambda_2, [r["lyapunov"]["Lambda_2"]])
        check(relative, [r["max_relative_residual"]])
        check(absolute, [r["max_absolute_residual"]])


def test_a_misquote_is_caught():
    """The reading itself: a number off by one unit of its last digit fails, a bound the wrong
    way fails, superscript exponents are read."""
    assert quoted("7.8·10⁻⁴")[1] == [(pytest.approx(7.8e-4), pytest.approx(5e-6))]
    check("−6.46 ± 6.22j", [-6.4636, 6.2184])
    for cell, computed in (("−6.46 ± 6.22j", [-6.4736, 6.2184]), ("< 1·10⁻¹³", [2e-13]), ("> 1·10⁻⁴", [5e-5])):
        with pytest.raises(AssertionError):
            check(cell, computed)
