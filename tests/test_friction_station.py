"""The friction grasp in the station (diagrams/station/pads.py, systems/hardware/pad_monitor.py):
the pads' stiffness, a static hold above and below the friction cone's bound, the contact wrench
against the wrist sensor and the utilization against it by hand, the guard's slip stop, and the
schema's refusals.

The rig is ``spatial_hold`` (two UR5s, the 2 kg box 0.2 x 0.3 x 0.2 m) with both grasps made
friction grasps (80 mm cylinder pads, mu = 0.5 on pads and faces) and a fixed squeeze: the hold
controller's F_i^d = W+ g_o + lambda e, each pad carrying half the weight tangentially, so the
cone asks lambda* = m g / (2 mu) = 19.62 N (docs/friction_grasp.md).
"""

import copy
import math
import re

import numpy as np
import pytest

from coopmanip.diagrams.config.errors import DivergenceError, ScenarioError
from coopmanip.diagrams.config.grasp import PadConfig, combined_friction
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.diagrams.station.pads import PAD_PORTS, pad_stiffness

G = 9.81
MASS = 2.0
MU = 0.5
# lambda* = m g / (2 mu): the weight shared by two pads, each at its cone.
LAMBDA_STAR = MASS * G / (2 * MU)

FRICTION_ARMS = """
arms:
  - name: arm_a
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, -0.55, 0.0, 0.0, 0.0, 1.5707963267948966]
    grasp: {{position: [0.0, {y_a}, 0.0], orientation: [1.5707963267948966, 0.0, 3.141592653589793],
             kind: {kind}}}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
  - name: arm_b
    model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
    base: [0.0, 0.55, 0.0, 0.0, 0.0, -1.5707963267948966]
    grasp: {{position: [0.0, 0.15, 0.0], orientation: [1.5707963267948966, 0.0, 0.0], kind: friction}}
    ik_guess: [0.0, -1.0, 1.5, -0.5, 1.5707963267948966, 0.0]
"""


def friction_hold(squeeze, *, duration=0.4, extra="", y_a=-0.15, kind="friction", mode="fixed"):
    text = (f"duration: {duration}\nplant: {{contact_model: hydroelastic}}\n"
            f"controller: {{squeeze: {{mode: {mode}, value: {squeeze}}}}}\n"
            + FRICTION_ARMS.format(y_a=y_a, kind=kind) + extra)
    return load_scenario(name="spatial_hold", text=text)


def test_pad_stiffness_is_the_modulus_over_half_the_thickness():
    # Drake's compliant-hydroelastic pressure grows linearly from 0 at the
    # pad's face to E at its mid-plane (t / 2 in): a press delta gives
    # p = E delta / (t / 2) over the disk, k = E pi a^2 / (t / 2).
    pad = PadConfig()
    k, polygons = pad_stiffness(pad)
    by_hand = pad.hydroelastic_modulus * math.pi * (pad.size / 2) ** 2 / (pad.thickness / 2)
    # The cylinder's mesh is a polygon inscribed in the disk: at the 20 mm
    # hint its area, and k, are 4.1 % below pi a^2 (an inscribed 12-gon:
    # 4.5 %), at 5 mm 0.5 %.
    assert 0.95 * by_hand < k < by_hand
    assert polygons > 50
    fine, _ = pad_stiffness(PadConfig(resolution_hint=0.005))
    assert 0.99 * by_hand < fine < by_hand
    # A box pad's field is the distance to its nearest face: E s^2 / (t / 2)
    # but for the thin rim where a side face is nearer (0.25 % here).
    box, _ = pad_stiffness(PadConfig(shape="box"))
    assert box == pytest.approx(pad.hydroelastic_modulus * pad.size ** 2 / (pad.thickness / 2), rel=0.005)
    stiffer, _ = pad_stiffness(PadConfig(hydroelastic_modulus=2 * pad.hydroelastic_modulus))
    assert stiffer == pytest.approx(2 * k, rel=1e-9)
    thicker, _ = pad_stiffness(PadConfig(thickness=2 * pad.thickness))
    assert thicker == pytest.approx(k / 2, rel=1e-9)


def test_combined_friction_is_drakes():
    assert combined_friction(0.5, 0.5) == 0.5
    assert combined_friction(1.0, 0.25) == pytest.approx(0.4)


@pytest.fixture(scope="module")
def holding():
    """A hold at 1.25 lambda* (the rule's squeeze at c = 0.8): 24.525 N."""
    return run(friction_hold(1.25 * LAMBDA_STAR))


def test_above_the_cone_the_pads_hold(holding):
    log, summary, built = holding
    assert summary["complete"]
    assert set(built.model.pads) == {"arm_a", "arm_b"}
    assert not built.model.weld_constraints
    for arm in ("arm_a", "arm_b"):
        slip = log[f"{arm}.pad_slip"]
        # Phase 1 measured 0.3 um settling and 0.6 um/s of SAP's regularized
        # creep at this squeeze: micrometres, a thousand times below 1 mm.
        assert np.max(np.hypot(slip[:, 0], slip[:, 1])) < 2e-6
        assert np.max(np.abs(slip[:, 2])) < 1e-5
    # The box did not move: the pads alone held it.
    assert summary["object_max_distance_from_start_m"] < 1e-5


def test_contact_wrench_is_the_wrist_reading_and_utilization_is_the_cone_by_hand(holding):
    log, _, built = holding
    steps = log["time"] >= built.model.plant.time_step() * (1 - 1e-9)
    squeeze = 1.25 * LAMBDA_STAR
    for arm in ("arm_a", "arm_b"):
        contact = log[f"{arm}.contact_wrench"][steps]
        wrist = log[f"{arm}.wrench_measured"][steps]
        # The same SAP step gives both: the pad's contact force on the box
        # and the weld reaction of the massless sensor body (the moments are
        # about points d_z = 0.05 mm apart: 0.05 mm x 9.8 N).
        np.testing.assert_allclose(contact[:, :3], wrist[:, :3], atol=1e-6)
        np.testing.assert_allclose(contact[:, 3:], wrist[:, 3:], atol=1e-6)
        use = log[f"{arm}.friction_utilization"][steps]
        # The designed normal: the monitor reads the pad's normal now, tilted
        # by under 1e-6 rad, which moves N by f_t x tilt (below 1e-5 N) and
        # u_t by about 2e-6 of itself.
        # The box starts unrotated (R_WO = I) and stays so to 1e-6 rad.
        n = built.model.pads[arm].X_OP.rotation().matrix()[:, 2]
        N = contact[:, :3] @ n
        f_t = np.linalg.norm(contact[:, :3] - np.outer(N, n), axis=1)
        np.testing.assert_allclose(use[:, 0], N, atol=2e-5)
        np.testing.assert_allclose(use[:, 1], f_t / (MU * N), rtol=1e-5)
        # By hand: each pad carries m g / 2 tangentially and presses with the squeeze.
        end = use[-100:]
        np.testing.assert_allclose(end[:, 0], squeeze, rtol=1e-3)
        np.testing.assert_allclose(end[:, 1], (MASS * G / 2) / (MU * squeeze), rtol=1e-3)
        assert np.all(end[:, 2] < 0.01)  # no moment about the normal to speak of


def test_the_station_exports_the_pad_ports_only_for_friction_grasps():
    scenario = friction_hold(1.25 * LAMBDA_STAR, kind="weld", mode="none")
    from coopmanip.diagrams.station.station import MakeStation

    station, model = MakeStation(scenario)
    names = {station.get_output_port(i).get_name() for i in range(station.num_output_ports())}
    assert {f"arm_b.{p}" for p in PAD_PORTS} <= names
    assert not {f"arm_a.{p}" for p in PAD_PORTS} & names
    assert set(model.weld_constraints) == {"arm_a"} and set(model.pads) == {"arm_b"}


def test_below_the_cone_the_box_slips_and_the_guard_stops_the_run_naming_the_pad():
    # 0.95 lambda*: the pads carry 5 % less friction than the weight needs.
    with pytest.raises(DivergenceError) as stopped:
        run(friction_hold(0.95 * LAMBDA_STAR, duration=1.0))
    error = stopped.value
    match = re.search(r"run stopped at t = ([0-9.]+) s: (arm_[ab])\.pad slip ([0-9.]+) mm at t = ([0-9.]+) s "
                      r"exceeds guard.max_pad_slip = 1 mm", str(error))
    assert match, str(error)
    t_stop, slip_mm = float(match.group(1)), float(match.group(3))
    assert 1.0 < slip_mm < 5.0  # the guard checks every guard.check_period: just past 1 mm
    assert 0.0 < t_stop < 1.0
    # The log is kept up to the stop, and it shows the slip.
    log, summary = error.log, error.summary
    assert summary["complete"] is False and summary["stop_signal"].endswith(".pad")
    assert log["time"][-1] == pytest.approx(t_stop, abs=2e-3)
    slip = log[f"{match.group(2)}.pad_slip"]
    assert np.hypot(slip[-1, 0], slip[-1, 1]) > 0.9e-3
    # Downward: the box falls out of the hands (the pad slides up the face).
    assert log["object.state_estimated"][-1, 2] < 0.40 - 0.9e-3


def _set(path, value):
    def change(scenario):
        *parents, last = path.split(".")
        target = scenario
        for name in parents:
            target = target[int(name)] if name.isdigit() else getattr(target, name)
        setattr(target, last, value)
    return change


@pytest.mark.parametrize("path, value, field", [
    ("plant.contact_model", "point", "plant.contact_model"),
    ("arms.0.grasp.pad.mu_static", 1.0, "arms[0].grasp.pad.mu_static"),
    ("object.friction.mu_static", 0.8, "object.friction.mu_static"),
    ("arms.1.grasp.pad.shape", "sphere", "arms[1].grasp.pad.shape"),
    ("arms.0.grasp.kind", "glue", "arms[0].grasp.kind"),
    ("controller.squeeze.margin", 1.5, "controller.squeeze.margin"),
    ("controller.squeeze.mode", "off", "controller.squeeze.mode"),
    ("arms.1.grasp.pad.size", 0.1, "arms[1].grasp.pad"),
])
def test_a_friction_grasp_that_cannot_run_is_refused_naming_the_field(path, value, field):
    from coopmanip.diagrams.run.scenarios import validate

    scenario = copy.deepcopy(friction_hold(1.25 * LAMBDA_STAR))
    _set(path, value)(scenario)
    with pytest.raises(ScenarioError) as refused:
        validate(scenario)
    assert f"field '{field}' = " in str(refused.value), str(refused.value)


def test_a_squeeze_with_a_welded_arm_is_refused():
    with pytest.raises(ScenarioError, match=r"field 'controller\.squeeze\.mode' = 'fixed'"):
        friction_hold(1.25 * LAMBDA_STAR, kind="weld")


def test_a_pad_off_its_face_is_refused_by_the_station():
    from coopmanip.diagrams.station.station import MakeStation

    with pytest.raises(ScenarioError, match=r"field 'arms\[0\]\.grasp\.position' = .*face y = -0.15 m"):
        MakeStation(friction_hold(1.25 * LAMBDA_STAR, y_a=-0.14))


def test_the_summary_gives_the_largest_slip_where_and_when_and_the_cone_prediction(holding):
    log, summary, built = holding
    friction = summary["friction_grasp"]
    # The static hold's bound by hand: each pad carries m g / 2, so lambda* = m g / (2 mu).
    assert friction["squeeze_predicted_n"] == pytest.approx(LAMBDA_STAR, rel=1e-9)
    slips = {arm: np.hypot(log[f"{arm}.pad_slip"][:, 0], log[f"{arm}.pad_slip"][:, 1]) for arm in built.model.pads}
    worst = max(slips, key=lambda arm: slips[arm].max())
    assert friction["max_slip_pad"] == worst
    assert friction["max_slip_m"] == slips[worst].max()
    assert friction["max_slip_time_s"] == log["time"][int(np.argmax(slips[worst]))]
    # u_t = (m g / 2) / (mu lambda) = 0.8 at 1.25 lambda*; the pads start at it.
    assert friction["max_combined_utilization"] == pytest.approx(0.8, abs=2e-3)
    assert friction["pads"]["arm_a"]["min_normal_force_n"] > 0.99 * 1.25 * LAMBDA_STAR


def test_the_run_figure_has_the_pads(holding, tmp_path):
    from coopmanip.diagrams.results.friction_metrics import FIGURE_NAME, friction_figures

    log, _, built = holding
    figures = friction_figures(friction_hold(1.25 * LAMBDA_STAR), built.model, log)
    figures[FIGURE_NAME](tmp_path / FIGURE_NAME)
    assert (tmp_path / FIGURE_NAME).stat().st_size > 10_000


# The planar block (50 g, 30 x 20 x 30 mm) held on its -x and +x faces by
# 16 mm pads, through the same station code: lambda* = m g / (2 mu).
PLANAR_MASS = 0.05
PLANAR_PAD = "{size: 0.016, thickness: 0.005, resolution_hint: 0.004}"


def planar_friction_hold(squeeze, *, duration=0.3):
    text = f"""
duration: {duration}
plant: {{contact_model: hydroelastic}}
trajectory: {{type: hold}}
controller: {{type: hold, squeeze: {{mode: fixed, value: {squeeze}}}}}
arms:
  - {{name: arm_a, grasp: {{position: [-0.015, 0.0], kind: friction, pad: {PLANAR_PAD}}}}}
  - {{name: arm_b, model: "package://coop/arms/arm_b.sdf", base: [0.12, 0.0],
     grasp: {{position: [0.015, 0.0], angle: 3.141592653589793, kind: friction, pad: {PLANAR_PAD}}}}}
"""
    return load_scenario(name="kawasaki_experiment", text=text)


@pytest.mark.slow
def test_planar_pads_hold_above_the_cone_and_let_go_below_it():
    planar_star = PLANAR_MASS * G / (2 * MU)
    log, summary, built = run(planar_friction_hold(1.25 * planar_star))
    friction = summary["friction_grasp"]
    assert friction["squeeze_predicted_n"] == pytest.approx(planar_star, rel=1e-9)
    assert friction["max_slip_m"] < 1e-6
    # The pads' normals along +-x of the block (planar_scene.PAD_FRAME).
    np.testing.assert_allclose(built.model.pads["arm_a"].X_OP.rotation().matrix()[:, 2], [1, 0, 0], atol=1e-12)
    use = log["arm_b.friction_utilization"][-50:]
    np.testing.assert_allclose(use[:, 1], (PLANAR_MASS * G / 2) / (MU * 1.25 * planar_star), rtol=2e-3)
    with pytest.raises(DivergenceError, match=r"arm_[ab]\.pad slip [0-9.]+ mm at t = "):
        run(planar_friction_hold(0.95 * planar_star, duration=1.0))


def test_slip_onsets_bracket_the_prediction_and_the_figure_draws(tmp_path):
    from coopmanip.diagrams.results.friction_metrics import slip_onsets, write_onset_figure

    def row(mu, squeeze, slip):
        return {"object.friction.mu_dynamic": str(mu), "controller.squeeze.value": str(squeeze),
                "friction_grasp.max_slip_m": str(slip), "friction_grasp.squeeze_predicted_n": str(MASS * G / (2 * mu))}

    rows = [row(0.5, 17.658, 0.137), row(0.5, 21.582, 3.2e-7), row(0.5, 10.0, 0.8), row(0.5, 30.0, 3e-7),
            row(1.0, 8.829, 0.135), row(1.0, 10.791, 3.2e-7)]
    onsets = slip_onsets(rows)
    assert onsets[0.5] == {"predicted_n": pytest.approx(19.62), "slipped_n": 17.658, "held_n": 21.582}
    assert onsets[1.0]["slipped_n"] == 8.829 and onsets[1.0]["held_n"] == 10.791
    write_onset_figure(tmp_path / "onset.png", rows)
    assert (tmp_path / "onset.png").stat().st_size > 5_000
