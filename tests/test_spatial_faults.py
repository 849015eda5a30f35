"""Faults on the spatial reference scenario (issue 13 item 7): two UR5s
(spatial_kawasaki, 6-D wrist wrenches, 6 joints per arm) run 2 s with
detection on by default, a fault from 1.0 s for 0.3 s, and the summary's
``faults`` report (diagrams/controllers/kawasaki/fault_report.py) is checked against the log and
a healthy run of the same 2 s.
"""

import numpy as np
import pytest

from coopmanip.diagrams.controllers.kawasaki.report import tracking_errors
from coopmanip.diagrams.controllers.kawasaki.wiring import wrist_monitor
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.diagrams.station.desired_motion import make_reference

SCENARIO = "spatial_kawasaki"
SHORT = "{duration: 2.0, visualization: {record: false}}"
START, LENGTH = 1.0, 0.3
H = 1e-3  # spatial_kawasaki's control period
GRASP_LIMIT_M = 0.5e-3


def spatial(fault=None):
    text = [SHORT] + ([f"{{faults: {{inject: [{fault}]}}}}"] if fault else [])
    return load_scenario(name=SCENARIO, text=text)


def errors(log, scenario):
    """(position error (m), orientation error (rad)) sample by sample."""
    reference = make_reference(scenario)
    r_d = np.array([reference(float(t))[0] for t in log["time"]])
    return tracking_errors(log, scenario, r_d)


def between(log, lo, hi):
    t = log["time"]
    return (t > lo + 1e-9) & (t <= hi + 1e-9)


@pytest.fixture(scope="module")
def healthy():
    scenario = spatial()
    log, summary, _ = run(scenario)
    return log, summary, errors(log, scenario)


@pytest.fixture(scope="module")
def dropout():
    scenario = spatial(f"{{signal: wrench, kind: dropout, arm: arm_a, start: {START}, duration: {LENGTH}}}")
    log, summary, _ = run(scenario)
    (report,) = summary["faults"]["faults"]
    return scenario, log, summary, report


def test_the_spatial_monitor_has_the_six_axis_sensor_s_limits_and_the_planar_ones_are_unchanged():
    scenario = load_scenario(name=SCENARIO)
    assert scenario.faults.detection.enabled is True
    built = MakeCooperativeDiagram(scenario)
    for arm in scenario.arm_names():
        assert built.controllers[f"{arm}.controller"].GetInputPort("wrench_measured").size() == 6
    monitor = wrist_monitor(scenario, 6)
    assert monitor.max_wrench == (200.0,) * 3 + (20.0,) * 3
    assert monitor.max_jump == (20.0,) * 3 + (2.0,) * 3
    assert monitor.frozen_ticks == 10  # frozen_time 0.01 s at 1 ms
    planar = wrist_monitor(load_scenario(), 3)
    assert planar.max_wrench == (20.0, 20.0, 2.0)
    assert planar.max_jump == (1.0, 1.0, 1.0)


@pytest.mark.slow
def test_a_healthy_spatial_run_raises_no_alarm_and_stays_in_range(healthy):
    log, summary, _ = healthy
    assert summary["faults"]["false_alarms"] == {arm: {"count": 0, "intervals_s": [], "checks": []}
                                                 for arm in ("arm_a", "arm_b")}
    # The weight share (about 10 N, 10.5 N measured) is a twentieth of the
    # range, and no check ever failed.
    for arm in ("arm_a", "arm_b"):
        assert np.abs(log[f"{arm}.wrench_measured"]).max() < 0.1 * 200.0  # a tenth of the sensor's range
        np.testing.assert_array_equal(log[f"{arm}.controller.sensor_check_counts"][-1], 0.0)
        assert np.all(log[f"{arm}.controller.sensor_healthy"][:, 0] == 1.0)


@pytest.mark.slow
def test_a_spatial_wrist_sensor_dropout_is_seen_by_its_own_arm_alone_and_ridden_out(dropout, healthy):
    scenario, log, summary, report = dropout
    healthy_log, _, (healthy_position, _) = healthy
    np.testing.assert_array_equal(log["time"], healthy_log["time"])
    assert report["detected"] is True
    # Decentralized: arm_b reads nothing of arm_a's sensor and sees nothing.
    assert list(report["flagged_by"]) == ["arm_a"]
    assert summary["faults"]["false_alarms"]["arm_b"]["count"] == 0
    flagged = report["flagged_by"]["arm_a"]
    # The 10 N step to zero is below the rate limit (20 N): the frozen check
    # sees it, 10 ticks of 1 ms on (the log shows the verdict a tick on).
    assert flagged["checks"] == ["frozen"]
    assert 10 * H - 1e-9 <= report["detection_delay_s"] <= 11 * H + 1e-9 < 0.02
    # The fallback engages and releases a hold-off after the sensor reads again.
    hold_off = scenario.faults.detection.hold_off
    assert flagged["healthy_again_s"] == pytest.approx(START + LENGTH + hold_off, abs=2 * H)
    assert flagged["fallback_s"] == pytest.approx(LENGTH + hold_off - report["detection_delay_s"], abs=2 * H)
    t = log["time"]
    assert np.all(log["arm_a.controller.sensor_healthy"][t > flagged["healthy_again_s"] + H, 0] == 1.0)
    assert np.all(log["arm_b.controller.sensor_healthy"][:, 0] == 1.0)
    # The grasp holds (0.24 um measured).
    assert report["max_grasp_violation_m"] < GRASP_LIMIT_M
    # The squeeze: 1.09 N at most (0.06 N before), 0.39 N over the last
    # quarter second of the report's span.
    assert report["max_internal_force_N"] < 1.5
    assert report["max_internal_force_N_after"] < 0.5
    # Tracking recovers: from 0.25 s after the fault the box is within
    # 0.1 mm of the healthy run's position (0.066 mm measured); its angle
    # off by at most 0.5 mrad (0.23 mrad, the held force integral's moment)
    # and falling.
    position, angle = errors(log, scenario)
    late, last = between(log, START + LENGTH + 0.25, 1.8), between(log, 1.8, 2.0)
    assert np.max(np.abs(position - healthy_position)[late | last]) < 1e-4
    assert np.max(angle[late | last]) < 5e-4
    assert np.max(angle[last]) < np.max(angle[between(log, START + LENGTH, START + LENGTH + 0.25)])


@pytest.mark.slow
def test_a_weak_spatial_shoulder_is_ridden_out_unflagged(healthy):
    _, _, (healthy_position, healthy_angle) = healthy
    scenario = spatial(f"{{signal: actuator, kind: weak, arm: arm_b, joint: 2, start: {START}, "
                       f"duration: {LENGTH}, size: [0.5]}}")
    log, summary, _ = run(scenario)
    (report,) = summary["faults"]["faults"]
    # Half arm_b's shoulder torque steps both wrist readings by 11 N in one
    # period, a real force: under the rate limit, no sensor flagged.
    assert report["flagged_by"] == {}
    assert summary["faults"]["false_alarms"]["arm_a"]["count"] == 0
    assert report["max_grasp_violation_m"] < GRASP_LIMIT_M
    # arm_a takes the difference: 12.9 N of squeeze at the steps, 0.66 N
    # over the last 0.2 s.
    assert report["max_internal_force_N"] < 15.0
    assert np.max(np.linalg.norm(log["object.wrench_internal"][between(log, 1.8, 2.0)], axis=1)) < 1.0
    # Tracking recovers: position within 0.01 mm of the healthy run's after
    # the fault (3 um measured), the angle within 0.1 mrad over the last
    # 0.2 s (0.034 mrad; 1.0 mrad at the fault).
    position, angle = errors(log, scenario)
    after, last = between(log, START + LENGTH, 2.0), between(log, 1.8, 2.0)
    assert np.max(np.abs(position - healthy_position)[after]) < 1e-5
    assert np.max(np.abs(angle - healthy_angle)[last]) < 1e-4
