"""Each Kawasaki arm's cross-checks wired into the diagram
(diagrams/controllers/kawasaki/cross_checks.py, docs/identification.md):
the pose check (the measured object pose against the arm's own kinematics,
feeding its own controller and its own copy of the object layer) and the
wrist-bias check (the arm's momentum observer against its wrist reading).

Quick: the wiring reads no other arm (the decentralization walk through the
new systems), the thresholds follow the formula, bad fields are one line.
Slow (one run per case, shared by the module): a 0.1 s pose dropout, a
frozen pose and a jittering pose ridden out, planar and spatial, with who
flagged what and when; a wrist drift flagged by its own arm alone."""

import math

import pytest
from run_cache import RunCache
from test_decentralization import OBJECT_STATE, foreign_reads, station_reads

from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.controllers.kawasaki.cross_checks import jacobian_sensitivity, path_speeds, pose_check
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.systems.hardware.pose_check import pose_thresholds

CHECKS = "{faults: {detection: {pose_check: true, bias_check: true}}}"
PLANAR, SPATIAL = "kawasaki_experiment", "spatial_kawasaki"
START = 1.0
# Each case: its faults.inject record, and the run's length (s).
CASES = {
    "dropout": ("{signal: object_pose, kind: dropout, start: 1.0, duration: 0.1}", 1.6),
    "frozen": ("{signal: object_pose, kind: dropout, start: 1.0, duration: 0.5}", 2.0),
    "jitter": ("{signal: object_pose, kind: jitter, start: 1.0, duration: 0.5, size: [0.005]}", 2.0),
    "drift": ("{signal: wrench, kind: drift, arm: arm_a, start: 1.0, duration: 0.5, size: SIZE}", 1.3),
}
# The drift: 1 N/s on f_x.
DRIFT_SIZE = {PLANAR: "[1, 0, 0]", SPATIAL: "[1, 0, 0, 0, 0, 0]"}


def scenario_of(name, text=""):
    return load_scenario(name=name, text=[CHECKS, text] if text else [CHECKS])


@pytest.mark.parametrize("name", [PLANAR, SPATIAL])
def test_the_cross_checks_read_no_other_arm(name):
    scenario = scenario_of(name)
    built = MakeCooperativeDiagram(scenario)
    for arm in scenario.arm_names():
        controller = built.controllers[f"{arm}.controller"]
        reads = station_reads(built.diagram, controller)
        # The arm's object state is its pose check's: the measurement and its own encoders.
        own = {OBJECT_STATE, f"{arm}.state_estimated"}
        assert set(reads["object.estimated_state"]) == own
        assert set(reads["wrench_desired"]) == own  # its own copy of the object layer
        assert set(reads["estimated_state"]) == {f"{arm}.state_estimated"}
        observer = built.controllers[f"{arm}.momentum_observer"]
        assert set().union(*station_reads(built.diagram, observer).values()) == {
            f"{arm}.state_estimated", f"{arm}.wrench_measured", f"{arm}.net_actuation"}
    assert foreign_reads(built.diagram, scenario.arm_names()) == []
    # One object layer per arm, none shared.
    layers = [built.diagram.GetSubsystemByName(f"{prefix}object.reference_model")
              for prefix in ["", *[f"{arm}." for arm in scenario.arm_names()[1:]]]]
    assert len({id(layer) for layer in layers}) == len(scenario.arms)


def test_without_the_checks_one_object_layer_and_no_observer():
    built = MakeCooperativeDiagram(load_scenario())
    assert not any(".pose_check" in key or ".momentum_observer" in key or key.endswith(".object.reference_model")
                   for key in built.controllers)


def test_the_pose_thresholds_follow_the_sensors():
    scenario = load_scenario(name="reliability_noise", text=CHECKS)
    built = MakeCooperativeDiagram(scenario)
    ts, e = built.model.task_space, scenario.sensors
    speed, _ = path_speeds(scenario, ts)
    # The circle's fastest speed: 2 pi R times the quintic's peak rate 15/8 per period.
    assert speed == pytest.approx(2 * math.pi * 0.015 * 15 / 8 / 3.0, rel=1e-3)
    for arm in scenario.arm_names():
        p_sens, _ = jacobian_sensitivity(built.model.arm_kinematics[arm], built.model.initial_positions[arm], 2)
        check = pose_check(scenario, built.model, arm)
        by_hand = speed * e.object_pose_delay + p_sens * e.encoder_resolution / 2 + 6 * math.sqrt(2) * 1e-5 + 2e-5
        assert check.max_distance == pytest.approx(by_hand, rel=1e-12)
        # reliability_noise (60 s) disagrees by 0.130 mm at most: the threshold is above it.
        assert 0.15e-3 < check.max_distance < 0.2e-3
    assert pose_thresholds(speed=0.1, angular_speed=1.0, delay=0.002, encoder_resolution=0.0, position_sensitivity=0.0,
                           angle_sensitivity=0.0, position_noise_std=0.0, angle_noise_std=0.0, position_size=3,
                           angle_size=3) == pytest.approx((2e-4 + 2e-5, 2e-3 + 2e-4))


@pytest.mark.parametrize("text, field", [
    ("{faults: {detection: {pose_check: true, pose_max_distance: -1.0}}}", "faults.detection.pose_max_distance"),
    ("{faults: {detection: {bias_check: true, bias_observer_gain: 5000}}}", "faults.detection.bias_observer_gain"),
    ("{faults: {detection: {bias_check: true, bias_tare: [0.5, 0.2]}}}", "faults.detection.bias_tare"),
    ("{duration: 0.4, faults: {detection: {bias_check: true}}}", "faults.detection.bias_tare"),
])
def test_bad_cross_check_fields_are_one_line(text, field):
    with pytest.raises(ScenarioError) as e:
        load_scenario(text=text)
    assert e.value.field == field


def faulty_scenario(name, case):
    """``name`` with the fault of CASES[case] injected, for its duration."""
    record, duration = CASES[case]
    record = record.replace("SIZE", DRIFT_SIZE[name])
    return scenario_of(name, f"{{duration: {duration}, faults: {{inject: [{record}]}}}}")


@pytest.fixture(scope="module")
def cases():
    """One run per (scenario, case), simulated on first use."""
    return RunCache(faulty_scenario)


def one_fault(cases, name, case):
    scenario, _log, summary, _built = cases.get(name, case)
    (fault,) = summary["faults"]["faults"]
    return scenario, summary, fault


@pytest.mark.slow
@pytest.mark.parametrize("name", [PLANAR, SPATIAL])
@pytest.mark.parametrize("case", ["dropout", "frozen", "jitter"])
def test_a_pose_fault_is_flagged_by_every_arm_and_ridden_out(cases, name, case):
    scenario, summary, fault = one_fault(cases, name, case)
    h = scenario.controller.control_period
    assert summary["complete"]
    assert fault["detected"]
    flagged = fault["pose_check_flagged_by"]
    assert set(flagged) == set(scenario.arm_names())
    for arm, entry in flagged.items():
        # The sample held (or late) disagrees with the arm's kinematics by the
        # motion since it: beyond the ideal sensors' 20 um within ticks.
        assert 0.0 <= entry["delay_s"] <= 5 * h, (arm, entry)
        # The measurement is trusted again once it has agreed for the hold-off.
        if case != "jitter":
            end = START + float(CASES[case][0].split("duration: ")[1].split("}")[0])
            assert entry["healthy_again_s"] == pytest.approx(end + scenario.faults.detection.pose_hold_off, abs=5 * h)
    # The grasp holds and tracking recovers: after the fault the error is
    # back near what it was before (planar 1.17 mm on the circle).
    assert fault["max_grasp_violation_m"] < 1e-5
    assert fault["max_position_error_m_after"] < 1.5 * fault["max_position_error_m_before"] + 1e-4
    # No wrist alarm from a pose fault, no pose alarm outside it.
    checks = summary["faults"]
    assert all(entry["false_alarm_ticks"] == 0 for entry in checks["bias_check"].values()), checks["bias_check"]
    assert all(entry["false_alarm_ticks"] == 0 for entry in checks["pose_check"].values()), checks["pose_check"]


@pytest.mark.slow
@pytest.mark.parametrize("name", [PLANAR, SPATIAL])
def test_a_wrist_drift_is_flagged_by_its_own_arm_alone(cases, name):
    _scenario, summary, fault = one_fault(cases, name, "drift")
    assert summary["complete"]
    flagged = fault["bias_check_flagged_by"]
    assert set(flagged) == {"arm_a"} and fault["detected"]
    # 1 N/s crosses the force threshold (10 mN planar, 3.6 mN spatial: the
    # model floors) at threshold / rate plus the observer's 1 / K_I = 20 ms.
    threshold = summary["faults"]["bias_check"]["arm_a"]["threshold"][0]
    assert flagged["arm_a"]["delay_s"] < threshold / 1.0 + 0.03, flagged
    checks = summary["faults"]
    assert checks["bias_check"]["arm_b"]["alarm_ticks"] == 0
    assert all(entry["failed_ticks"] == 0 for entry in checks["pose_check"].values()), checks["pose_check"]


def healthy_checks(name, duration):
    """The fault report's pose_check and bias_check entries of a fault-free run with both checks."""
    summary = run(scenario_of(name, f"{{duration: {duration}}}"))[1]
    assert summary["complete"]
    return summary["faults"]["pose_check"], summary["faults"]["bias_check"]


@pytest.mark.slow
def test_noisy_biased_sensors_raise_no_cross_check_alarm():
    """reliability_noise's sensors (wrench bias and noise, encoder
    quantization, object-pose noise and 1 ms delay), 6 s: measured 0.124 mm
    and 0.40 mrad of pose disagreement against 0.183 mm and 0.95 mrad, |b^ -
    tare| 9.0 mN and 0.100 mN m against 18.0 mN and 0.180 mN m."""
    pose, bias = healthy_checks("reliability_noise", 6.0)
    for arm in pose:
        assert pose[arm]["failed_ticks"] == 0 and bias[arm]["alarm_ticks"] == 0, (pose[arm], bias[arm])
        assert pose[arm]["largest_distance_m"] < 0.8 * pose[arm]["max_distance_m"]
        assert max(d / c for d, c in zip(bias[arm]["largest_deviation"], bias[arm]["threshold"])) < 0.7


@pytest.mark.slow
def test_unmodelled_joint_friction_reads_as_a_wrist_disagreement():
    """reliability_friction's Coulomb friction is an external torque to each
    arm's observer: b^ = J^-T tau_friction swings with the joints' motion, far
    beyond the thresholds (measured |b^ - tare| up to 0.88 N and 0.08 N m,
    both arms in alarm on every tick from the tare's end at 0.5 s), while the
    pose check stays quiet."""
    pose, bias = healthy_checks("reliability_friction", 2.0)
    for arm in pose:
        assert pose[arm]["failed_ticks"] == 0
        assert bias[arm]["first_alarm_s"] == pytest.approx(0.5, abs=0.01)
        assert max(bias[arm]["largest_deviation"][:2]) > 10 * bias[arm]["threshold"][0]
