"""The figures explain themselves: ``kawasaki.png`` (written by ``coop
simulate``) and ``compare.png`` show the quantities the README's tables
report, on axes that show them, with legends off the curves.

One revolution (3 s) and a little is enough: it has the first-revolution
numbers of the tables, the start-up internal-force spike and the sag in z
while the mass estimate catches up. Two such runs (adaptive through the
command line, sensorless through ``run``) take about 26 s of CPU, a minute
of wall time on a loaded machine: the module is marked slow.
"""

import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from coopmanip.diagrams.analysis.compare import comparison_figure, write_comparison_figure
from coopmanip.diagrams.controllers.kawasaki.report import kawasaki_figure
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run

ROOT = Path(__file__).resolve().parents[1]
DURATION = 3.1
NO_REPLAY = "{visualization: {record: false}}"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

pytestmark = pytest.mark.slow


def png_size(path):
    """(width, height) in pixels from the PNG's IHDR chunk."""
    data = Path(path).read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


def scenario(variant="adaptive"):
    s = load_scenario(text=f"{{visualization: {{record: false}}, controller: {{kawasaki: {{variant: {variant}}}}}}}")
    s.duration = DURATION
    return s


@pytest.fixture(scope="module")
def adaptive_run(tmp_path_factory):
    """(out folder, log, summary) of ``coop simulate --duration 3.1``."""
    out = tmp_path_factory.mktemp("figures") / "adaptive"
    result = subprocess.run(
        [sys.executable, "-m", "coopmanip.diagrams.cli.main", "simulate", "--scenario-text", NO_REPLAY,
         "--duration", str(DURATION), "--out", str(out)],
        check=False, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return out, dict(np.load(out / "log.npz")), json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def sensorless_log():
    log, summary, _ = run(scenario("sensorless"))
    return log, summary


def panel(fig, letter):
    (ax,) = [ax for ax in fig.axes if ax.get_title().startswith(f"({letter})")]
    return ax


def line(ax, label):
    (found,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return found


def bands(ax, colour=None):
    """y values of the per-revolution RMS bands in ``ax`` (the two-point
    horizontal lines drawn beneath the curves)."""
    found = [ln for ln in ax.get_lines()
             if len(ln.get_ydata()) == 2 and ln.get_zorder() < 2 and ln.get_ydata()[0] == ln.get_ydata()[1]
             and (colour is None or ln.get_color() == colour)]
    return [float(ln.get_ydata()[0]) for ln in found]


def overlap(a, b):
    """Area (pixels^2) shared by two display-space bounding boxes."""
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(0.0, w) * max(0.0, h)


def assert_legends_cover_no_plot(fig):
    fig.draw_without_rendering()
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    assert legends
    for legend in legends:
        box = legend.get_window_extent()
        for ax in fig.axes:
            # Touching along an edge is fine; covering a data area is not.
            assert overlap(box, ax.get_window_extent()) < 0.02 * box.width * box.height, (
                f"the legend {[t.get_text() for t in legend.get_texts()]} covers {ax.get_title()!r}")


def test_kawasaki_png_is_written_at_a_readable_size(adaptive_run):
    out, _, _ = adaptive_run
    # 12 x 11 inches at 110 dpi: six panels, each about 600 x 330 pixels.
    assert png_size(out / "kawasaki.png") == (1320, 1210)
    assert (out / "kawasaki.png").stat().st_size > 50_000


def test_kawasaki_figure_shows_the_z_error_the_first_revolution_is_made_of(adaptive_run):
    _, log, summary = adaptive_run
    fig = kawasaki_figure(log, scenario())
    assert len(fig.axes) == 6
    for ax in fig.axes:
        assert "[" in ax.get_title(), f"no unit in {ax.get_title()!r}"
    ax = panel(fig, "b")
    assert ax.get_yscale() == "log"
    assert "e_z" in ax.get_ylabel() and "e_x" in ax.get_ylabel()
    e = 1e3 * (log["object.position_desired"][:, :2] - log["object.state_estimated"][:, :2])
    e_x, e_z = line(ax, "$|e_x|$").get_ydata(), line(ax, "$|e_z|$").get_ydata()
    np.testing.assert_allclose(e_z, np.abs(e[:, 1]), rtol=1e-12)
    np.testing.assert_allclose(e_x, np.abs(e[:, 0]), rtol=1e-12)
    # The block sags while the mass estimate catches up: 1.2 mm in z
    # against 0.012 mm in x in the first revolution (measured), so a panel
    # of x alone showed almost none of the 1.03 mm RMS.
    assert e_z.max() > 50 * e_x.max()
    low, high = ax.get_ylim()
    assert low < np.median(e_x) and high > e_z.max(), "both elements must be in view"
    # The band is the summary's first-revolution RMS (the README table).
    assert bands(ax) == pytest.approx([1e3 * summary["object_position_error_rms_per_cycle_m"][0]], rel=1e-12)


def test_kawasaki_figure_shows_the_steady_internal_force_beside_the_spike(adaptive_run):
    _, log, summary = adaptive_run
    fig = kawasaki_figure(log, scenario())
    ax = panel(fig, "d")
    assert ax.get_yscale() == "log"
    F_int = np.linalg.norm(log["object.wrench_internal"], axis=1)
    t = log["time"]
    steady = F_int[t > 1.0]
    # Start-up spike 0.68 N, then about 0.006 N: two decades apart, both
    # inside the axis (on a linear one the steady part looked like zero).
    assert F_int.max() > 50 * np.median(steady)
    low, high = ax.get_ylim()
    assert low < np.percentile(steady, 10) and high > F_int.max()
    assert bands(ax) == pytest.approx(summary["internal_force_rms_per_cycle_N"][:1], rel=1e-12)
    ax = panel(fig, "c")
    assert ax.get_yscale() == "log" and "f_z" in ax.get_ylabel()
    assert bands(ax) == pytest.approx(summary["external_force_error_rms_per_cycle_N"][:1], rel=1e-12)


def test_kawasaki_figure_mass_path_and_legends(adaptive_run):
    _, log, summary = adaptive_run
    s = scenario()
    fig = kawasaki_figure(log, s)
    ax = panel(fig, "e")
    assert line(ax, "true m").get_ydata()[0] == pytest.approx(1e3 * s.object.mass)
    assert line(ax, r"estimate $\hat m$").get_ydata()[-1] == pytest.approx(
        1e3 * summary["object_mass_estimate_kg"], rel=1e-12)
    assert f"{1e3 * summary['object_mass_estimate_kg']:.2f}" in ax.get_title()
    # The desired path is drawn on top of the actual one, and thinner, so
    # that it shows where the two coincide.
    ax = panel(fig, "a")
    lines = ax.get_lines()
    actual, desired = line(ax, "object $r_o$"), line(ax, "desired $r^d$")
    assert lines.index(desired) > lines.index(actual) and desired.get_zorder() >= actual.get_zorder()
    assert desired.get_linewidth() < actual.get_linewidth()
    assert_legends_cover_no_plot(fig)


def test_compare_figure_shows_both_variants_uncovered(adaptive_run, sensorless_log, tmp_path):
    _, adaptive_log, adaptive_summary = adaptive_run
    sensorless, sensorless_summary = sensorless_log
    logs = {"sensorless": sensorless, "adaptive": adaptive_log}
    path = tmp_path / "compare.png"
    fig = write_comparison_figure(path, logs, scenario())
    assert png_size(path) == (1320, 935)
    assert len(fig.axes) == 4
    for ax in fig.axes[:3]:
        assert ax.get_yscale() == "log"
        assert "[" in ax.get_title()
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["sensorless", "adaptive", "RMS per revolution",
                                                          "true mass"]
    assert_legends_cover_no_plot(fig)
    internal = panel(fig, "c")
    (sensorless_band,) = bands(internal, "C0")
    (adaptive_band,) = bands(internal, "C1")
    assert sensorless_band == pytest.approx(sensorless_summary["internal_force_rms_per_cycle_N"][0], rel=1e-12)
    assert adaptive_band == pytest.approx(adaptive_summary["internal_force_rms_per_cycle_N"][0], rel=1e-12)
    # The sensorless arms squeeze the block with forces they do not know of:
    # 2.3 N against 0.04 N in the first revolution (measured); both stay in
    # view on the log axis.
    assert sensorless_band > 20 * adaptive_band
    low, high = internal.get_ylim()
    assert low < adaptive_band and high > sensorless_band
    mass = panel(fig, "d")
    np.testing.assert_allclose(mass.get_lines()[0].get_ydata(),
                               1e3 * sensorless["object.reference_model.parameter_estimate"][:, 0])


def test_compare_figure_without_the_scenario_has_no_bands(adaptive_run, sensorless_log):
    # compare() may pass only the logs: the variants are still told apart.
    fig = comparison_figure({"sensorless": sensorless_log[0], "adaptive": adaptive_run[1]})
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["sensorless", "adaptive"]
    assert all(bands(ax) == [] for ax in fig.axes)
    assert_legends_cover_no_plot(fig)
