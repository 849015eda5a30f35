"""The figures and replays show the case they ran: ``kawasaki.png`` (written
by ``coop simulate``), ``compare.png`` and ``recording.html``, planar and
spatial, show the quantities the README reports on axes named by the task
space, say why curves differ where they do by design, and frame the cell.

Planar: one revolution (3 s) and a little through the command line has the
first-revolution numbers of the tables, the start-up internal-force spike
and the sag in z while the mass estimate catches up; a sensorless run
through ``run`` for the comparison. Spatial: spatial_kawasaki with the
circle shrunk to 20 mm and turned in 1 s, so that 1.1 s hold a complete
revolution. About 50 s of CPU together (the module's user time), most of it
the runs and their recordings: the module is marked slow.
"""

import base64
import json
import re
import struct
import subprocess
import sys
from pathlib import Path

import msgpack
import numpy as np
import pytest

from coopmanip.diagrams.analysis.compare import comparison_figure, write_comparison_figure
from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.controllers.kawasaki.figure import arm_gains, kawasaki_figure
from coopmanip.diagrams.results.replay import FLOOR_THICKNESS_M
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run, simulate
from coopmanip.diagrams.station.station import MakeStation

ROOT = Path(__file__).resolve().parents[1]
DURATION = 3.1
SPATIAL_TEXT = "{trajectory: {radius: 0.02, period: 1.0}}"
SPATIAL_DURATION = 1.1
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# The screenshots' window (docs/figures/README.md) and meshcat's vertical
# field of view.
WINDOW_ASPECT = 1280 / 800
FOV_RAD = np.radians(75.0)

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


def spatial_scenario():
    s = load_scenario(name="spatial_kawasaki", text=SPATIAL_TEXT)
    s.duration = SPATIAL_DURATION
    return s


@pytest.fixture(scope="module")
def adaptive_run(tmp_path_factory):
    """(out folder, log, summary) of ``coop simulate --duration 3.1`` (replay recorded)."""
    out = tmp_path_factory.mktemp("figures") / "adaptive"
    result = subprocess.run(
        [sys.executable, "-m", "coopmanip.diagrams.cli.main", "simulate", "--duration", str(DURATION),
         "--out", str(out)],
        check=False, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return out, dict(np.load(out / "log.npz")), json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def spatial_run(tmp_path_factory):
    """(out folder, log, summary) of the spatial run (replay recorded)."""
    out = tmp_path_factory.mktemp("figures") / "spatial"
    simulate(spatial_scenario(), out_dir=out, progress=None)
    return out, dict(np.load(out / "log.npz")), json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def sensorless_log():
    log, summary, _ = run(scenario("sensorless"))
    return log, summary


CASES = {"planar": ("adaptive_run", scenario), "spatial": ("spatial_run", spatial_scenario)}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    """(scenario, out folder, log, summary, gains the built controllers hold) of each task space."""
    fixture, make = CASES[request.param]
    out, log, summary = request.getfixturevalue(fixture)
    s = make()
    return s, out, log, summary, arm_gains(MakeCooperativeDiagram(s), s)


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


def captions(ax):
    return " ".join(text.get_text() for text in ax.texts)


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


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


# --- kawasaki.png ---------------------------------------------------------------


def test_kawasaki_png_is_written_at_a_readable_size(case):
    s, out, _, _, _ = case
    # 12 inches wide at 110 dpi; rows of 3.4 (path), 1.6 per position entry,
    # 2.9, 5.2 (the force and its parts) and 1.2 inches of titles: planar
    # 15.9 in, spatial 17.5 in.
    height = 3.4 + 1.6 * task_space_of(s).position_size + 2.9 + 5.2 + 1.2
    assert png_size(out / "kawasaki.png") == (1320, round(110 * height))
    assert (out / "kawasaki.png").stat().st_size > 50_000


def test_one_position_error_axis_per_entry_named_by_the_task_space(case):
    s, _, log, summary, gains = case
    task_space = task_space_of(s)
    fig = kawasaki_figure(log, s, gains)
    P = task_space.position_size
    e = 1e3 * (log["object.position_desired"][:, :P] - log["object.state_estimated"][:, :P])
    labelled = [[ln.get_label() for ln in ax.get_lines()] for ax in fig.axes]
    element_bands = []
    for k, name in enumerate(task_space.position_names):
        (ax,) = [ax for ax, labels in zip(fig.axes, labelled) if f"$|e_{name}|$" in labels]
        assert ax.get_yscale() == "log" and f"e_{name}" in ax.get_ylabel()
        np.testing.assert_allclose(line(ax, f"$|e_{name}|$").get_ydata(), np.abs(e[:, k]), rtol=1e-12)
        (band,) = bands(ax)
        element_bands.append(band)
    # The stack is panel (c), one axis per entry: planar x, z; spatial x, y, z.
    assert len(element_bands) == task_space.position_size == {"planar": 2, "spatial": 3}[task_space.name]
    # The elements' bands compose to the summary's per-revolution RMS of |e|.
    assert np.sqrt(np.sum(np.square(element_bands))) == pytest.approx(
        1e3 * summary["object_position_error_rms_per_cycle_m"][0], rel=1e-9)


def test_the_orientation_error_panel_shows_the_angle_and_its_rms(case):
    s, _, log, summary, gains = case
    task_space = task_space_of(s)
    fig = kawasaki_figure(log, s, gains)
    ax = panel(fig, "b")
    assert ax.get_yscale() == "log" and "[mrad]" in ax.get_title()
    _, angle = task_space.pose_errors(log["object.position_desired"], task_space.poses(log["object.state_estimated"]))
    np.testing.assert_allclose(line(ax, "angle").get_ydata(), 1e3 * angle, rtol=1e-12)
    assert bands(ax) == pytest.approx([1e3 * v for v in summary["object_orientation_error_rms_per_cycle_rad"]],
                                      rel=1e-12)
    low, high = ax.get_ylim()
    assert low < np.median(1e3 * angle) < high


def feedback_by_hand(log, s, gains):
    """−Σ W_i K_i s_i with W_i built at every sample from the grasp vector
    (not the figure's batched distributor)."""
    task_space = task_space_of(s)
    state = log["object.state_estimated"]
    total = np.zeros((len(state), task_space.m))
    for arm in s.arms:
        s_i = log[f"{arm.name}.controller.residual"]
        for j, x in enumerate(state):
            R = task_space.orientation(x[:task_space.pose_size])
            W = task_space.grasp_block(task_space.grasp_vector(R, np.asarray(arm.grasp.position, dtype=float)))
            total[j] -= W @ (gains[arm.name] * s_i[j])
    return total


def test_the_force_panel_reconciles_measured_desired_and_feedback(case):
    s, _, log, _, gains = case
    fig = kawasaki_figure(log, s, gains)
    ax = panel(fig, "g")
    measured = line(ax, "measured $(W F)_{x}$").get_ydata()
    desired = line(ax, "desired $F^d_{o,x}$").get_ydata()
    np.testing.assert_array_equal(measured, log["object.wrench_external"][:, 0])
    np.testing.assert_array_equal(desired, log["object.reference_model.wrench_desired"][:, 0])
    parts = panel(fig, "g'")
    gap = line(parts, "measured − desired").get_ydata()
    shown_feedback = line(parts, r"arms' feedback $-\sum W_i K_i s_i$").get_ydata()
    rest = line(parts, "rest = measured − desired − feedback").get_ydata()
    feedback = feedback_by_hand(log, s, gains)[:, 0]
    # The batched W (rotations of the object-frame W) against W_i per
    # sample: equal to rounding (forces up to ~20 N).
    np.testing.assert_array_equal(gap, measured - desired)
    np.testing.assert_allclose(shown_feedback, feedback, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rest, measured - desired - feedback, rtol=0, atol=1e-12)
    if task_space_of(s).name == "spatial":
        # adaptive_object knows the arms' parameters: the feedback is most of
        # the gap (measured 1.96 N RMS; rest 0.79 N, the arms' inertia).
        assert rms(rest) < 0.5 * rms(gap)
    else:
        # adaptive estimates the arms' parameters: the force loop makes
        # their error up through K_i s_i, so the feedback (about 1 N) and the
        # rest cancel and the measured force follows the desired one.
        assert rms(gap) < 0.02 * rms(feedback)
    assert "differ" in captions(parts) and "K_i s_i" in captions(parts)


def test_panels_whose_curves_differ_by_design_say_why(case):
    s, _, log, _, gains = case
    fig = kawasaki_figure(log, s, gains)
    assert "differ by design" in captions(panel(fig, "f"))
    assert f"{1e3 * log['object.reference_model.parameter_estimate'][0, 0]:.4g} g" in captions(panel(fig, "f"))
    # The path's deviation is magnified (the factor in the legend and the
    # caption), so that the desired path is not hidden under the actual one.
    ax = panel(fig, "a")
    (label,) = [ln.get_label() for ln in ax.get_lines() if ln.get_label().startswith("object $r_o$")]
    factor = int(re.search(r"×(\d+)", label).group(1))
    assert factor > 1 and f"drawn ×{factor}" in captions(ax)
    desired = line(ax, "desired $r^d$")
    actual = line(ax, label)
    d = np.column_stack([desired.get_xdata(), desired.get_ydata()])
    a = np.column_stack([actual.get_xdata(), actual.get_ydata()])
    extent = np.ptp(d, axis=0).max()
    # Apart by at least 3 % of the path's size somewhere (without the
    # magnification: 1 to 4 %, under a line's width at this scale).
    assert np.linalg.norm(a - d, axis=1).max() > 0.03 * extent


def test_kawasaki_figure_shows_the_z_error_the_first_revolution_is_made_of(adaptive_run):
    _, log, _ = adaptive_run
    s = scenario()
    fig = kawasaki_figure(log, s, arm_gains(MakeCooperativeDiagram(s), s))
    e = 1e3 * (log["object.position_desired"][:, :2] - log["object.state_estimated"][:, :2])
    e_x = next(ln for ax in fig.axes for ln in ax.get_lines() if ln.get_label() == "$|e_x|$").get_ydata()
    e_z_axis = next(ax for ax in fig.axes if "$|e_z|$" in [ln.get_label() for ln in ax.get_lines()])
    e_z = line(e_z_axis, "$|e_z|$").get_ydata()
    np.testing.assert_allclose(e_z, np.abs(e[:, 1]), rtol=1e-12)
    # The block sags while the mass estimate catches up: 1.2 mm in z
    # against 0.012 mm in x in the first revolution (measured), so a panel
    # of x alone showed almost none of the 1.03 mm RMS.
    assert e_z.max() > 50 * e_x.max()
    low, high = e_z_axis.get_ylim()
    assert low < np.median(e_z) and high > e_z.max(), "the z error must be in view"


def test_kawasaki_figure_shows_the_steady_internal_force_beside_the_spike(adaptive_run):
    _, log, summary = adaptive_run
    s = scenario()
    fig = kawasaki_figure(log, s, arm_gains(MakeCooperativeDiagram(s), s))
    ax = panel(fig, "e")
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
    ax = panel(fig, "d")
    assert ax.get_yscale() == "log" and [ln.get_label() for ln in ax.get_lines()][:2] == [
        r"$|\Delta f_x|$", r"$|\Delta f_z|$"]
    assert bands(ax) == pytest.approx(summary["external_force_error_rms_per_cycle_N"][:1], rel=1e-12)


def test_kawasaki_figure_mass_and_legends(case):
    s, _, log, summary, gains = case
    fig = kawasaki_figure(log, s, gains)
    ax = panel(fig, "f")
    assert line(ax, "true m").get_ydata()[0] == pytest.approx(1e3 * s.object.mass)
    assert line(ax, r"estimate $\hat m$").get_ydata()[-1] == pytest.approx(
        1e3 * summary["object_mass_estimate_kg"], rel=1e-12)
    assert f"{1e3 * summary['object_mass_estimate_kg']:.2f}" in ax.get_title()
    for ax in fig.axes:
        assert "[" in ax.get_title() or not ax.get_title(), f"no unit in {ax.get_title()!r}"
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


def test_compare_figure_without_bands(adaptive_run, sensorless_log):
    fig = comparison_figure({"sensorless": sensorless_log[0], "adaptive": adaptive_run[1]}, scenario(), bands=False)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["sensorless", "adaptive", "true mass"]
    assert all(bands(ax) == [] for ax in fig.axes)
    assert_legends_cover_no_plot(fig)


def test_the_compare_figure_reads_every_position_axis_in_3d():
    """A spatial run's position error is |p^d − p| over x, y and z: an error
    in y alone (the third pose entry in the plane would be the angle) shows
    in panel (a)."""
    spatial = load_scenario(name="spatial_kawasaki")
    t = np.linspace(0.0, 1.0, 11)
    desired = np.zeros((t.size, 6))
    state = np.zeros((t.size, 12))
    state[:, 1] = 2e-3  # 2 mm in y, nothing else
    # The force panels are on log axes: some force, so that they have a scale.
    zeros, ones = np.zeros((t.size, 6)), np.ones((t.size, 6))
    log = {"time": t, "object.position_desired": desired, "object.state_estimated": state,
           "object.wrench_external": ones, "object.reference_model.wrench_desired": zeros,
           "object.wrench_internal": ones, "object.reference_model.parameter_estimate": np.zeros((t.size, 10))}
    fig = comparison_figure({"adaptive": log}, spatial, bands=False)
    np.testing.assert_allclose(panel(fig, "a").get_lines()[0].get_ydata(), 2.0, rtol=1e-12)


# --- recording.html -------------------------------------------------------------


def meshcat_commands(html):
    """The meshcat commands a recording replays, in order (msgpack blobs in
    base64 ``fetch`` calls; typed arrays, ext type 23, as float32)."""
    def typed(code, data):
        return np.frombuffer(data, dtype=np.float32) if code == 23 else data

    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [msgpack.unpackb(base64.b64decode(b), raw=False, ext_hook=typed, strict_map_key=False) for b in blobs]


def from_three(v):
    """A Drake world point from meshcat's three.js frame (y up: x, z, −y)."""
    return np.array([v[0], -v[2], v[1]])


@pytest.fixture(scope="module")
def replay(case):
    """(scenario, log, commands of recording.html, StationModel) of each task space."""
    s, out, log, _, _ = case
    _, model = MakeStation(s)
    return s, log, meshcat_commands((out / "recording.html").read_text()), model


def object_line(commands, path):
    (found,) = [c for c in commands if c["type"] == "set_object" and c["path"] == path]
    position = found["object"]["geometries"][0]["data"]["attributes"]["position"]["array"]
    return position.reshape(-1, 3).astype(float), found["object"]["materials"][0]["color"]


def body_origins(model, log, j):
    """World origins of every arm body at log sample ``j``."""
    plant = model.plant
    context = plant.CreateDefaultContext()
    for arm, instance in model.arm_instances.items():
        plant.SetPositions(context, instance, log[f"{arm}.state_estimated"][j, :plant.num_positions(instance)])
    return np.array([plant.EvalBodyPoseInWorld(context, plant.get_body(index)).translation()
                     for instance in model.arm_instances.values() for index in plant.GetBodyIndices(instance)])


def base_positions(model):
    """World origin of each arm's base body (its first), at the default context."""
    plant = model.plant
    context = plant.CreateDefaultContext()
    return np.array([plant.EvalBodyPoseInWorld(context, plant.get_body(plant.GetBodyIndices(instance)[0]))
                     .translation() for instance in model.arm_instances.values()])


def object_corners(s, log):
    """(N, 8, 3) corners of the object's box at every sample."""
    task_space = task_space_of(s)
    half = np.asarray(s.object.size) / 2
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
    poses = task_space.poses(log["object.state_estimated"])
    R = task_space.world_rotations(poses)
    p = task_space.world_positions(poses)
    return p[:, None, :] + np.einsum("nij,kj->nki", R, signs * half)


def test_replay_paths_are_drawn_above_the_object(replay):
    s, log, commands, _ = replay
    task_space = task_space_of(s)
    desired, _ = object_line(commands, "/drake/overlay/desired_path")
    actual, _ = object_line(commands, "/drake/overlay/object_path")
    expected_desired = task_space.world_positions(log["object.position_desired"])
    expected_actual = task_space.world_positions(task_space.poses(log["object.state_estimated"]))
    # Both the centre's paths, raised by one height (float32 in the file).
    lift = desired[:, 2] - expected_desired[:, 2]
    np.testing.assert_allclose(desired[:, :2], expected_desired[:, :2], atol=1e-6)
    np.testing.assert_allclose(lift, lift[0], atol=1e-6)
    np.testing.assert_allclose(actual - expected_actual, np.tile([0, 0, lift[0]], (len(actual), 1)), atol=1e-6)
    # Above the object's top at every sample: never inside or behind it.
    top = object_corners(s, log)[:, :, 2].max()
    assert min(desired[:, 2].min(), actual[:, 2].min()) > top


def final_colours(commands, prefix):
    """{geometry path: (r, g, b) in 0-255} of the visualizer's objects under
    ``prefix``: a ``color`` property if set, else the material's."""
    colours = {}
    for c in commands:
        if c["type"] == "set_object" and c["path"].startswith(prefix) and "materials" in c["object"]:
            value = c["object"]["materials"][0].get("color")
            if value is not None:
                colours[c["path"]] = ((value >> 16) & 255, (value >> 8) & 255, value & 255)
    for c in commands:
        if c["type"] == "set_property" and c["property"] == "color" and c["path"] in colours:
            colours[c["path"]] = tuple(round(255 * v) for v in c["value"][:3])
    return colours


def dominant(colours):
    values = list(colours.values())
    return max(set(values), key=values.count)


def test_replay_colours_the_arms_the_object_and_the_paths_apart(replay):
    s, _, commands, _ = replay
    arms = [dominant(final_colours(commands, f"/drake/visualizer/{arm}/")) for arm in s.arm_names()]
    (box,) = set(final_colours(commands, "/drake/visualizer/object/").values())
    _, desired = object_line(commands, "/drake/overlay/desired_path")
    _, actual = object_line(commands, "/drake/overlay/object_path")
    paths = [((v >> 16) & 255, (v >> 8) & 255, v & 255) for v in (desired, actual)]
    # Without the replay's colours the UR5 meshes of both arms and the box
    # were one grey (229, 229, 229) and (191, 191, 198).
    everything = arms + [box] + paths
    assert len(set(everything)) == len(everything), everything


def test_replay_floor_is_under_every_robot_base(replay):
    _, _, commands, model = replay
    (hidden,) = [c for c in commands if c["type"] == "set_property" and c["path"] == "/Grid"]
    assert hidden["property"] == "visible" and hidden["value"] is False
    (slab,) = [c for c in commands if c["type"] == "set_transform" and c["path"] == "/drake/overlay/floor/slab"]
    top = slab["matrix"][14] + FLOOR_THICKNESS_M / 2
    bases = base_positions(model)
    # Under every base, and close under it: the planar bases' boxes reach
    # 10 mm below their joints, the UR5 mounting faces are at their origins.
    assert np.all(top < bases[:, 2]) and np.all(top > bases[:, 2] - 0.02)
    # The slab spans the bases.
    centre = np.array(slab["matrix"][12:14])
    assert np.all(np.abs(bases[:, :2] - centre) < np.ptp(bases[:, :2], axis=0).max())


def test_replay_opens_framed_on_the_cell(replay):
    s, log, commands, model = replay
    (target,) = [from_three(c["value"]) for c in commands if c["type"] == "set_target"]
    (camera,) = [from_three(c["value"]) for c in commands
                 if c["type"] == "set_property" and c["path"] == "/Cameras/default/rotated/<object>"
                 and c["property"] == "position"]
    cell = np.vstack([body_origins(model, log, 0), body_origins(model, log, -1),
                      object_corners(s, log).reshape(-1, 3)])
    lo, hi = cell.min(axis=0), cell.max(axis=0)
    assert np.all(target >= lo - 1e-9) and np.all(target <= hi + 1e-9), (target, lo, hi)
    # Every arm body and every corner of the box over the run is in view of
    # a 1280 x 800 window, and they span much of its width or height:
    # measured 0.64 planar, 0.46 spatial here (0.49 over 4 s); the bodies'
    # origins, the links' volume (a tenth of the reach framed around each
    # UR5 mesh) and the raised paths take the rest. With the cameras of
    # before: 0.32 and 0.33.
    view = (target - camera) / np.linalg.norm(target - camera)
    right = np.cross(view, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, view)
    r = cell - camera
    depth = r @ view
    assert np.all(depth > 0)
    x = (r @ right) / depth / (WINDOW_ASPECT * np.tan(FOV_RAD / 2))
    y = (r @ up) / depth / np.tan(FOV_RAD / 2)
    assert np.all(np.abs(x) < 1) and np.all(np.abs(y) < 1)
    assert max(np.ptp(x), np.ptp(y)) / 2 > 0.42, (np.ptp(x), np.ptp(y))
