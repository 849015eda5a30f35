"""Faults a real cell has (issue 13): injected in the hardware layer, seen by
the Kawasaki arms' own wrist monitors, survived through the fallback, and
commands clipped without windup.

The unit tests drive the FaultInjector and the WristSensorMonitor by hand;
the closed-loop ones inject each fault into the reference experiment
(kawasaki_experiment) for a short run and check what the summary's
``faults`` report says against the log.
"""

import re

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

# The contract tests' arm (Drake's model of arm_a) and inputs; pytest puts
# tests/ on the path.
from test_adaptive_arm_controller import GAINS, Arm, fix, random_inputs

from coopmanip.diagrams.config.errors import DivergenceError, ScenarioError
from coopmanip.diagrams.config.faults import FaultRecord
from coopmanip.diagrams.config.scenario import Scenario, named_scenarios
from coopmanip.diagrams.run.build import MakeCooperativeDiagram
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.diagrams.station.desired_motion import make_reference
from coopmanip.diagrams.station.faults import make_fault
from coopmanip.systems.hardware.fault_injector import (
    DELAY,
    HOLD,
    OFFSET,
    RAMP,
    SCALE,
    ZERO,
    Fault,
    FaultInjector,
)
from coopmanip.systems.hardware.sensor_monitor import FROZEN, JUMP, RANGE, WristSensorMonitor
from coopmanip.systems.kawasaki.arm_controller import AdaptiveArmController

H = 5e-4


# --- the injector on its own -------------------------------------------------------


def run_injector(faults, signal, *, size=3, ticks=40):
    """The injector's output at every tick for the input ``signal(t)``
    (through a TrajectorySource-free trick: the input is a ramp in time made
    by a tiny LeafSystem)."""
    from pydrake.systems.framework import BasicVector, LeafSystem

    class Source(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareVectorOutputPort("y", BasicVector(size),
                                         lambda c, o: o.SetFromVector(signal(c.get_time())))

    builder = DiagramBuilder()
    source = builder.AddSystem(Source())
    injector = builder.AddSystem(FaultInjector(size=size, period=H, faults=faults))
    builder.Connect(source.get_output_port(), injector.get_input_port())
    logger = LogVectorOutput(injector.GetOutputPort("y"), builder, H)
    active = LogVectorOutput(injector.GetOutputPort("active"), builder, H)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(ticks * H)
    context = simulator.get_context()
    log = logger.FindLog(context)
    return log.sample_times(), log.data().T, active.FindLog(context).data().T


def ramp(t):
    """A signal that changes every tick: entry j is (j + 1) t / H."""
    return np.array([1.0, 2.0, 3.0]) * t / H


@pytest.mark.parametrize("mode, check", [
    (ZERO, lambda u, y, k: np.allclose(y[:, 1], 0.0) and np.allclose(y[:, [0, 2]], u[:, [0, 2]])),
    # Holds the sample of the tick before the window on every tick of it.
    (HOLD, lambda u, y, k: np.allclose(y[:, 1], u[0, 1] - 2.0)),
    (SCALE, lambda u, y, k: np.allclose(y[:, 1], 0.25 * u[:, 1])),
    (RAMP, lambda u, y, k: np.allclose(y[:, 1] - u[:, 1], 0.25 * (k - 10) * H)),
])
def test_each_mode_acts_on_its_entries_inside_its_window_only(mode, check):
    fault = Fault(mode, 10, 20, (False, True, False), value=(1.0, 0.25, 1.0))
    t, y, active = run_injector([fault], ramp)
    k = np.round(t / H).astype(int)
    u = np.array([ramp(ti) for ti in t])
    inside = (k >= 10) & (k < 20)
    assert check(u[inside], y[inside], k[inside])
    np.testing.assert_array_equal(y[~inside], u[~inside])
    np.testing.assert_array_equal(active[:, 0], inside.astype(float))


def test_offsets_at_chosen_ticks_and_delays_reach_back_whole_ticks():
    spikes = Fault(OFFSET, 10, 20, (True, False, False), value=(5.0, 0.0, 0.0), ticks=(12, 17), signs=(1.0, -1.0))
    delays = (0, 1, 3, 2, 0, 1, 1, 3, 0, 2)
    jitter = Fault(DELAY, 25, 35, (False, True, True), delays=delays)
    t, y, _ = run_injector([spikes, jitter], ramp)
    k = np.round(t / H).astype(int)
    u = np.array([ramp(ti) for ti in t])
    extra = y[:, 0] - u[:, 0]
    assert extra[k == 12] == pytest.approx(5.0) and extra[k == 17] == pytest.approx(-5.0)
    assert np.count_nonzero(extra) == 2
    for j, d in enumerate(delays):
        # Entry 2 is 2 t / H: a delay of d ticks reads 2 (k - d).
        assert y[k == 25 + j, 1][0] == pytest.approx(2.0 * (25 + j - d))


def record(**kw):
    return FaultRecord(**kw)


def test_sizes_follow_the_port_and_random_draws_follow_the_seed():
    spike = record(signal="wrench", kind="spike", arm="arm_a", start=0.1, duration=0.05, size=[2.0], count=4)
    # A 6-entry wrench (a spatial sensor): one number stands for every entry.
    six = make_fault(spike, 0, size=6, num_joints=0, period=H, random_seed=3)
    assert six.value == (2.0,) * 6 and len(six.mask) == 6
    again = make_fault(spike, 0, size=6, num_joints=0, period=H, random_seed=3)
    other = make_fault(spike, 0, size=6, num_joints=0, period=H, random_seed=4)
    assert six.ticks == again.ticks and six.signs == again.signs
    assert six.ticks != other.ticks
    assert all(200 <= k < 300 for k in six.ticks) and len(set(six.ticks)) == 4
    with pytest.raises(ScenarioError, match="1 or 6 entries"):
        make_fault(record(signal="wrench", kind="drift", arm="arm_a", size=[1.0, 0.0, 0.0]), 2, size=6,
                   num_joints=0, period=H, random_seed=0)
    # A 7-joint arm's encoder (state of 14): the glitch hits joint 7's position.
    glitch = make_fault(record(signal="encoder", kind="glitch", arm="arm_a", joint=7, size=[0.01]), 0,
                        size=14, num_joints=7, period=H, random_seed=0)
    assert np.flatnonzero(glitch.mask).tolist() == [6] and glitch.end_tick - glitch.start_tick == 1
    with pytest.raises(ScenarioError, match="has 3 joints"):
        make_fault(record(signal="actuator", kind="dead", arm="arm_a", joint=4), 0, size=3, num_joints=3,
                   period=H, random_seed=0)


@pytest.mark.parametrize("text, field", [
    ("{signal: wrench, kind: jitter, arm: arm_a}", "kind"),
    ("{signal: wrench, kind: dropout, arm: arm_c}", "arm"),
    ("{signal: object_pose, kind: dropout, arm: arm_a}", "arm"),
    ("{signal: actuator, kind: weak, arm: arm_a, size: [1.5]}", "size"),
    ("{signal: wrench, kind: spike, arm: arm_a, duration: 0.001, size: [1.0], count: 5}", "count"),
])
def test_a_fault_that_cannot_be_injected_is_refused_before_the_run(text, field):
    with pytest.raises(ScenarioError, match=rf"faults\.inject\[0\]\.{field}"):
        load_scenario(text=f"{{faults: {{inject: [{text}]}}}}")


# --- the monitor on its own --------------------------------------------------------


def make_monitor(**kw):
    values = {"size": 3, "max_wrench": [20.0, 20.0, 2.0], "max_jump": [1.0, 1.0, 1.0], "frozen_time": 0.01,
                  "frozen_tolerance": 1e-9, "hold_off": 0.1, "period": H}
    values.update(kw)
    return WristSensorMonitor.from_times(**values)


def feed(monitor, readings):
    state = monitor.initial_state()
    out = []
    for F in readings:
        result = monitor.evaluate(state, np.asarray(F, dtype=float))
        out.append((result.healthy, result.failed))
        state = result.next_state
    return out


def live(k):
    """A healthy reading that moves a little every tick."""
    return [0.01 * np.sin(0.1 * k), 0.245 + 1e-4 * np.cos(0.1 * k), 0.0]


def test_the_monitor_flags_each_check_at_once_and_releases_after_its_hold_off():
    readings = [live(k) for k in range(100)]
    readings[50] = [live(50)[0] + 1.5, live(50)[1], 0.0]  # one spike
    readings += [live(k) for k in range(100, 400)]
    # By default a jump is reported, and the sensor stays healthy.
    out = feed(make_monitor(), readings)
    assert [k for k, (_, failed) in enumerate(out) if failed] == [50, 51]
    assert out[50] == (True, JUMP) and out[51] == (True, JUMP)
    # Made a reason to fall back: unhealthy from the spike's tick, through
    # the tick after (the jump back), then 200 ticks (hold_off 0.1 s).
    out = feed(make_monitor(fallback_checks=("range", "jump", "frozen")), readings)
    assert [k for k, (healthy, _) in enumerate(out) if not healthy] == list(range(50, 52 + 200 - 1))
    assert feed(make_monitor(), [[25.0, 0.0, 0.0]])[0] == (False, RANGE)
    assert feed(make_monitor(), [[np.nan, 0.0, 0.0]])[0] == (False, RANGE)
    # The counts keep every failed tick.
    state = make_monitor().initial_state()
    for F in readings[:60]:
        state = make_monitor().evaluate(state, np.asarray(F)).next_state
    np.testing.assert_array_equal(make_monitor().counts(state), [0, 2, 0])


def test_a_reading_that_is_not_a_number_never_enters_the_state_and_the_tick_after_is_judged_afresh():
    """A bridge reads NaN on one entry for 0.1 s, and comes back 3 N (three
    jump limits) from where it left: the force moved meanwhile. The NaN
    ticks fail the range check and keep the state finite; the first number
    after the gap is judged as a first reading (no jump against the value
    from before it), the one after that against it."""
    monitor = make_monitor()
    before, gap = 50, 200
    readings = [live(k) for k in range(before)]
    readings += [[np.nan, live(k)[1], 0.0] for k in range(before, before + gap)]
    back = [[live(k)[0] + 3.0, live(k)[1], 0.0] for k in range(before + gap, before + gap + 300)]
    readings += back
    state = monitor.initial_state()
    out, states = [], []
    for F in readings:
        result = monitor.evaluate(state, np.asarray(F, dtype=float))
        state = result.next_state
        out.append((result.healthy, result.failed))
        states.append(state)
    assert np.all(np.isfinite(states))
    # The flagged ticks: the gap, with its first also a jump (NaN against a number).
    assert [k for k, (_, failed) in enumerate(out) if failed] == list(range(before, before + gap))
    assert out[before] == (False, RANGE | JUMP)
    assert {out[k] for k in range(before + 1, before + gap)} == {(False, RANGE)}
    # The reading after the gap is taken in as the new previous reading.
    np.testing.assert_array_equal(states[before + gap][:3], back[0])
    # Healthy again after the hold-off (0.1 s, 200 ticks) counted from the gap's end.
    first_healthy = next(k for k in range(before + gap, len(out)) if out[k][0])
    assert first_healthy == before + gap + 200 - 1
    # A jump right after the gap is still seen (judged against the first number).
    spiked = readings[: before + gap + 1] + [[back[1][0] + 1.5, back[1][1], 0.0]] + readings[before + gap + 2:]
    assert feed(monitor, spiked)[before + gap + 1] == (False, JUMP)


def test_a_frozen_reading_is_flagged_after_frozen_time():
    monitor = make_monitor()
    readings = [live(k) for k in range(30)] + [live(29)] * 40
    out = feed(monitor, readings)
    first = next(k for k, (healthy, _) in enumerate(out) if not healthy)
    # 20 unchanged ticks (0.01 s) after the last change at tick 29.
    assert first == 29 + 20 and out[first][1] == FROZEN


@pytest.mark.parametrize("fallback_checks", [("range", "frozen"), ("range", "jump", "frozen")])
def test_the_compiled_monitor_is_the_python_one(fallback_checks):
    """systems/hardware/sensor_monitor_kernel.py against ``python_evaluate``
    tick by tick, over a reading sequence with every check failing and
    recovering: a spike, a drop to zero, a NaN gap, a frozen stretch, an
    overload."""
    monitor = make_monitor(fallback_checks=fallback_checks)
    rng = np.random.default_rng(9)
    readings = [live(k) for k in range(40)]
    readings += [[live(40)[0] + 1.5, live(40)[1], 0.0], [0.0, 0.0, 0.0]]
    readings += [[np.nan, live(k)[1], 0.0] for k in range(42, 60)]
    readings += [live(60)] * 30 + [[25.0, 0.0, -3.0]] + [live(k) for k in range(91, 400)]
    readings += [list(live(k) + rng.normal(0.0, 0.5, 3)) for k in range(400, 450)]
    compiled = plain = monitor.initial_state()
    verdicts = set()
    for F in readings:
        a = monitor.evaluate(compiled, np.asarray(F, dtype=float))
        b = monitor.python_evaluate(plain, np.asarray(F, dtype=float))
        assert (a.healthy, a.failed) == (b.healthy, b.failed)
        np.testing.assert_array_equal(a.next_state, b.next_state)
        compiled, plain = a.next_state, b.next_state
        verdicts.add((a.healthy, a.failed))
    assert {failed for _, failed in verdicts} >= {0, RANGE, JUMP, FROZEN, RANGE | JUMP}
    assert {healthy for healthy, _ in verdicts} == {True, False}


# --- closed loop: the reference experiment with one fault ---------------------------------

FAULT_START, FAULT_END = 1.0, 1.5


def faulty_run(fault, *, fallback="hold_integral", duration=2.5, extra=""):
    scenario = load_scenario(text=[
        (f"{{duration: {duration}, visualization: {{record: false}}, "
        f"faults: {{detection: {{fallback: {fallback}}}, inject: [{fault}]}}}}"), extra])
    log, summary, built = run(scenario)
    return scenario, log, summary, built

START, LENGTH = 0.6, 0.3
# One control tick, and one more for the log: the logged verdict is the one
# the arm acted on at its last tick.
TICKS = 2 * H


DURATION = START + LENGTH + 0.5


def one_fault(fault, *, fallback="hold_integral", extra=""):
    """(scenario, log, summary, the fault's report) of the reference
    experiment with ``fault`` from START for LENGTH, run to half a second
    past the fault (the span the report covers)."""
    scenario = load_scenario(text=[
        (f"{{duration: {DURATION}, visualization: {{record: false}}, "
        f"faults: {{detection: {{fallback: {fallback}}}, inject: [{fault}]}}}}"), extra])
    log, summary, _ = run(scenario)
    (report,) = summary["faults"]["faults"]
    return scenario, log, summary, report


@pytest.fixture(scope="module")
def healthy_run():
    """The same run without a fault: its position error, sample by sample."""
    scenario = load_scenario(text=f"{{duration: {DURATION}, visualization: {{record: false}}}}")
    log, _summary, _ = run(scenario)
    return log, position_error(log, scenario)


def position_error(log, scenario):
    reference = make_reference(scenario)
    r_d = np.array([reference(float(t))[0][:2] for t in log["time"]])
    return np.linalg.norm(r_d - log["object.state_estimated"][:, :2], axis=1)


def window(log, start, end):
    t = log["time"]
    return (t >= start - 1e-9) & (t < end - 1e-9)


def assert_grasp_and_tracking_recover(scenario, log, report, healthy_run, *, internal_force_N):
    # The weld holds to micrometres (5 mm stops a run).
    assert report["max_grasp_violation_m"] < 1e-5
    # The fault's effect on the squeeze, bounded by what the run measures
    # (the reference run keeps it below 0.01 N between faults).
    assert report["max_internal_force_N"] < internal_force_N
    assert report["max_internal_force_N_after"] < 0.05
    # Over the last quarter second the object tracks its path as well as in
    # the healthy run (about 1.2 mm off on the circle), to 0.1 mm, sample by
    # sample. (A paused estimate may leave it closer: the dead sensor's run
    # is 0.18 mm better there, the difference shrinking.)
    healthy_log, healthy_error = healthy_run
    np.testing.assert_array_equal(log["time"], healthy_log["time"])
    after = log["time"] > report["end_s"] + 0.25
    assert np.max(position_error(log, scenario)[after] - healthy_error[after]) < 1e-4


@pytest.mark.parametrize("kind, delay_ticks", [
    # A dead sensor reads zero from its first tick: 20 unchanged ticks later
    # (frozen_time 0.01 s) the check fires.
    ("dropout", 20),
    # A stuck one repeats the tick before: one tick sooner.
    pytest.param("stuck", 19, marks=pytest.mark.slow),
])
@pytest.mark.slow
def test_a_wrist_sensor_that_dies_is_seen_by_its_own_arm_alone_and_the_fallback_releases(kind, delay_ticks,
                                                                                          healthy_run):
    scenario, log, summary, report = one_fault(
        f"{{signal: wrench, kind: {kind}, arm: arm_a, start: {START}, duration: {LENGTH}}}")
    d = scenario.faults.detection
    assert report["detected"] is True
    # Decentralized: arm_b reads nothing of arm_a and sees nothing.
    assert list(report["flagged_by"]) == ["arm_a"]
    assert summary["faults"]["false_alarms"] == {"arm_a": {"count": 0, "intervals_s": [], "checks": []},
                                                 "arm_b": {"count": 0, "intervals_s": [], "checks": []}}
    flagged = report["flagged_by"]["arm_a"]
    assert flagged["checks"] == ["frozen"]
    assert abs(report["detection_delay_s"] - delay_ticks * H) <= TICKS
    # Healthy again a hold-off after the sensor reads again.
    assert abs(flagged["healthy_again_s"] - (START + LENGTH + d.hold_off)) <= TICKS
    # While it is flagged, arm_a's adaptation and force integral stand still
    # (paused, not reset); arm_b's move on.
    t = log["time"]
    paused = window(log, START + report["detection_delay_s"] + TICKS, flagged["healthy_again_s"] - TICKS)
    for key in ("arm_a.controller.force_integral", "arm_a.controller.parameter_estimate"):
        np.testing.assert_array_equal(np.ptp(log[key][paused], axis=0), 0.0)
    assert np.ptp(log["arm_b.controller.force_integral"][paused], axis=0).max() > 1e-5
    assert np.all(log["arm_a.controller.sensor_healthy"][(t > flagged["healthy_again_s"] + TICKS), 0] == 1.0)
    # Run on the held force integral, the squeeze stays under 0.5 N (0.38 N
    # measured for a dead sensor, against 0.40 N with no fallback, where the
    # force loop chases the zero reading).
    assert_grasp_and_tracking_recover(scenario, log, report, healthy_run, internal_force_N=0.5)


@pytest.mark.slow
def test_a_spike_is_seen_on_its_tick(healthy_run):
    scenario, log, _summary, report = one_fault(
        f"{{signal: wrench, kind: spike, arm: arm_a, start: {START}, duration: {LENGTH}, "
        f"size: [2.0, 2.0, 0.0], count: 3}}")
    assert report["detected"] is True and list(report["flagged_by"]) == ["arm_a"]
    flagged = report["flagged_by"]["arm_a"]
    assert flagged["checks"] == ["jump"]
    # Seen on the first spike's tick (the log shows the verdict a tick on),
    # and only reported: no fallback for a jump.
    assert 0.0 <= report["detection_delay_s"] <= TICKS
    assert flagged["fallback_s"] == 0.0 and "healthy_again_s" not in flagged
    assert len(report["spike_times_s"]) == 3
    # Each spike fails the jump check twice (up, and back down).
    counts = log["arm_a.controller.sensor_check_counts"]
    assert counts[-1].tolist() == [0.0, 6.0, 0.0]
    # 2 N spikes (twice the jump limit): one tick of Omega dF each, a few
    # tenths of a newton of squeeze (0.11 N measured for 1 N spikes).
    assert_grasp_and_tracking_recover(scenario, log, report, healthy_run, internal_force_N=0.3)


@pytest.mark.slow
def test_a_drifting_bias_is_not_seen_and_the_force_loop_turns_it_into_squeeze():
    """The monitor's checks are all local to the reading, and a slow drift
    passes them: the closed force loop makes the reading follow F_i^d, so
    the arm pushes the bias into the block."""
    rate = 1.0  # N/s on arm_a's f_x: 0.3 N by the fault's end
    _scenario, log, summary, report = one_fault(
        f"{{signal: wrench, kind: drift, arm: arm_a, start: {START}, duration: {LENGTH}, size: [{rate}, 0.0, 0.0]}}")
    assert report["detected"] is False and report["flagged_by"] == {}
    # The true f_x of arm_a is F^d_x - b(t); its internal part, with b on one
    # arm's f_x alone, is b / sqrt(2) of the squeeze at theta ~ 0 (the
    # grasp's null space along x holds (1, 0, 0, -1, 0, 0) / sqrt(2)):
    # 0.21 N at the end. The loop follows within a tenth.
    end = window(log, START + LENGTH - 0.01, START + LENGTH)
    bias = rate * LENGTH
    measured = log["measured.arm_a.wrench_measured"][end, 0] - log["arm_a.wrench_measured"][end, 0]
    np.testing.assert_allclose(measured, bias, rtol=0.05)
    # The summary's metrics add the internal force of the true wrenches.
    internal = np.linalg.norm(log["object.wrench_internal"][end], axis=1)
    assert internal.mean() == pytest.approx(bias / np.sqrt(2), rel=0.1)
    assert summary["complete"] is True


@pytest.mark.slow
@pytest.mark.parametrize("fault, internal_force_N", [
    # Half the torque of arm_b's second joint for 0.3 s: 0.66 N of squeeze
    # while arm_a takes the difference, nothing flagged.
    (f"{{signal: actuator, kind: weak, arm: arm_b, joint: 2, start: {START}, duration: {LENGTH}, size: [0.5]}}", 1.0),
    # arm_a's elbow reads 0.01 rad off for one tick.
    (f"{{signal: encoder, kind: glitch, arm: arm_a, joint: 2, start: {START}, size: [0.01]}}", 0.05),
], ids=["weak_actuator", "encoder_glitch"])
def test_a_weak_motor_or_an_encoder_glitch_is_ridden_out(fault, internal_force_N, healthy_run):
    scenario, log, _summary, report = one_fault(fault)
    # No wrist sensor is at fault, and none is flagged.
    assert report["flagged_by"] == {}
    assert_grasp_and_tracking_recover(scenario, log, report, healthy_run, internal_force_N=internal_force_N)


# --- saturation without windup, and the guard ------------------------------------------

WEAK_ACTUATORS = "{actuators: {torque_limit: {all: [0.3, 0.3, 0.3]}}, visualization: {record: false}}"


@pytest.mark.parametrize("guard, signal, reason, window, command_bound", [
    # The default: holding the block needs 0.39 N m of arm_b's second joint;
    # at 0.3 N m the start-up kick asks more than ten times the limit at
    # 0.05 s (4.4 and 4.8 N m measured), and the command check stops it.
    ("{}", r"arm_[ab]\.actuation",
     r"commanded torque [0-9.]+ N m on joint \d is beyond guard.max_torque_over_limit = 10 times its limit 0.3 N m",
     (0.03, 0.1), 20 * 0.3),
    # Without the command check the block sags off its path (15.7 mm at
    # 0.22 s measured) and the tracking check stops it, the commands then
    # at 150 N m (K_i s_i on the sag), the estimates still at their start-up
    # size: no windup.
    ("{guard: {max_torque_over_limit: 0}}", r"object\.position",
     r"object [0-9.]+ mm from its desired position exceeds guard.max_position_error = 15 mm",
     (0.15, 0.4), 200.0),
])
def test_actuators_too_weak_end_in_a_clear_stop_with_bounded_estimates(guard, signal, reason, window, command_bound):
    scenario = load_scenario(name="kawasaki_experiment", text=[WEAK_ACTUATORS, guard])
    with pytest.raises(DivergenceError) as caught:
        run(scenario)
    e = caught.value
    assert re.fullmatch(signal, e.signal), e.signal
    assert re.search(reason, str(e)), str(e)
    assert "\n" not in str(e)
    assert window[0] < e.time < window[1]
    assert e.summary["complete"] is False and e.summary["stop_signal"] == e.signal
    log = e.log
    # The arms clip on most ticks and adapt only on what the delivered
    # torque answers: the estimates stay at their start-up size (7e-4 at
    # most measured, against the paper's law's 1e21), the force integrals
    # within 0.5 (0.2 measured).
    for arm in scenario.arm_names():
        assert log[f"{arm}.controller.saturated"].mean() > 0.6
        assert np.abs(log[f"{arm}.controller.parameter_estimate"]).max() < 1e-3
        assert np.abs(log[f"{arm}.controller.force_integral"]).max() < 0.5
        assert np.abs(log[f"{arm}.actuation"]).max() < command_bound


def test_on_a_clipped_tick_the_arm_integrates_the_error_of_the_delivered_torque():
    """Back-calculation on one controller: clipped, K 28 adapts on
    s~ = s + K^-1 J^-T (tau - sat(tau)), the error of the torque the arm
    receives, and K 24 integrates the measured dF unchanged; unclipped, the
    paper's laws."""
    arm = Arm(Scenario().arms[0])
    inputs = random_inputs(arm, np.random.default_rng(0))
    limit = np.array([0.02, 0.05, 1e3])
    steps, taus = {}, {}
    for clipped in (False, True):
        controller = AdaptiveArmController(
            kinematics=arm.kinematics, regressor=arm.regressor, grasp_point=arm.grasp, gains=GAINS, period=H,
            initial_estimate=np.zeros(arm.regressor.num_parameters), torque_limit=limit if clipped else None)
        context = controller.CreateDefaultContext()
        fix(controller, context, inputs)
        after = controller.EvalUniquePeriodicDiscreteUpdate(context)
        steps[clipped] = [(after.get_vector(i).CopyToVector() - context.get_discrete_state(i).CopyToVector()) / H
                          for i in range(2)]
        taus[clipped] = controller.GetOutputPort("actuation").Eval(context)
        if clipped:
            assert controller.GetOutputPort("saturated").Eval(context)[0] == 1.0
    # The command itself is the law's (the actuator clips it, not the law).
    np.testing.assert_array_equal(taus[True], taus[False])
    tau = taus[False]
    assert abs(tau[0]) > limit[0] and abs(tau[1]) > limit[1]
    x = inputs["x"]
    q, _v = x[:3], x[3:]
    J = arm.kinematics.jacobian(q)
    w = np.linalg.solve(J.T, tau - np.clip(tau, -limit, limit))
    # K 24: the measured force error as it is (the sensor already measures
    # what the clipped torque delivers).
    np.testing.assert_array_equal(steps[True][1], steps[False][1])
    assert np.abs(w).max() > 1e-3  # the clip is there to be not counted twice
    # K 28 is linear in the error: adapting on s + K^-1 w adds the rate of
    # the error K^-1 w, -Gamma Y_q^T J^-1 K^-1 w, with Y_q read off the
    # command (tau is affine in sigma^: column j is tau(e_j) - tau(0)).
    base = controller.GetOutputPort("actuation").Eval(context)
    columns = []
    for j in range(arm.regressor.num_parameters):
        # A fresh get_mutable_ each time: that is what invalidates the cache.
        context.get_mutable_discrete_state(0).SetFromVector(
            np.eye(arm.regressor.num_parameters)[j] + np.asarray(inputs["sigma"]))
        columns.append(controller.GetOutputPort("actuation").Eval(context) - base)
    Y_q = np.column_stack(columns)
    expected = -GAINS.Gamma * Y_q.T @ np.linalg.solve(J, w / GAINS.K)
    np.testing.assert_allclose(steps[True][0] - steps[False][0], expected, rtol=1e-6,
                               atol=1e-9 * np.abs(expected).max())
    assert np.abs(expected).max() > 1e-6


@pytest.mark.parametrize("text, signal, reason", [
    ("{guard: {max_position_error: 1.0e-5}}", "object.position",
     r"object [0-9.]+ mm from its desired position exceeds guard.max_position_error = 0.01 mm"),
    ("{guard: {max_angle_error: 1.0e-6}}", "object.angle",
     (r"object [0-9.e-]+ rad from its desired orientation \(the rotation angle between them\) exceeds "
      r"guard.max_angle_error = 1e-06 rad")),
    ("{guard: {max_mass_estimate_ratio: 0.001}}", "object.mass_estimate",
     r"mass estimate [0-9.]+ g exceeds guard.max_mass_estimate_ratio = 0.001 times the object's 50 g"),
    ("{guard: {max_torque: 0.05}}", r"arm_[ab].actuation",
     r"commanded torque [0-9.]+ N m on joint \d exceeds guard.max_torque = 0.05 N m"),
])
def test_each_guard_limit_stops_the_run_with_its_reason(text, signal, reason):
    scenario = load_scenario(text=[text, "{duration: 0.2, visualization: {record: false}}"])
    with pytest.raises(DivergenceError) as caught:
        run(scenario)
    assert re.fullmatch(signal, caught.value.signal), caught.value.signal
    assert re.search(reason, str(caught.value)), str(caught.value)
    # Stopped at a check (every guard.check_period), the log kept to there.
    assert caught.value.log["time"][-1] == pytest.approx(caught.value.time, abs=1e-3)


@pytest.mark.parametrize("text, signal, reason", [
    ("{guard: {max_position_error: 1.0e-6}}", "object.position",
     r"object [0-9.e-]+ mm from its desired position exceeds guard.max_position_error = 0.001 mm"),
    ("{guard: {max_angle_error: 1.0e-7}}", "object.angle",
     (r"object [0-9.e-]+ rad from its desired orientation \(the rotation angle between them\) exceeds "
      r"guard.max_angle_error = 1e-07 rad")),
    ("{guard: {max_mass_estimate_ratio: 0.001}}", "object.mass_estimate",
     r"mass estimate [0-9.]+ g exceeds guard.max_mass_estimate_ratio = 0.001 times the object's 2000 g"),
])
def test_each_spatial_guard_limit_stops_the_run_with_its_reason(text, signal, reason):
    """The same limits on the spatial scenario (the pose read through the
    task space: tests/test_guard.py checks the values it reports)."""
    scenario = load_scenario(name="spatial_kawasaki",
                             text=[text, "{duration: 0.1, visualization: {record: false}, trajectory: {revolutions: 1}}"])
    with pytest.raises(DivergenceError) as caught:
        run(scenario)
    assert caught.value.signal == signal, caught.value.signal
    assert re.search(reason, str(caught.value)), str(caught.value)


def test_the_tracking_check_waits_for_its_start():
    scenario = load_scenario(text="{duration: 0.1, guard: {max_position_error: 1.0e-5, tracking_check_start: 0.2}, "
                                  "visualization: {record: false}}")
    _, summary, _ = run(scenario)
    assert summary["complete"] is True


@pytest.mark.slow
@pytest.mark.parametrize("name", named_scenarios())
def test_the_default_guard_stops_no_shipped_scenario(name):
    """One second of every shipped scenario (the grasp's first load and a
    third of a revolution) with the default limits."""
    scenario = load_scenario(name=name, text="{duration: 1.0, visualization: {record: false}}")
    _, summary, _ = run(scenario)
    assert summary["complete"] is True


@pytest.mark.parametrize("name", ["fault_wrist_sensor", "fault_hardware"])
def test_the_faults_keep_the_arms_decentralized(name):
    """The fault injectors sit in the hardware layer: each arm controller
    still reaches only its own arm's signals and the object's."""
    from test_decentralization import foreign_reads, station_reads

    scenario = load_scenario(name=name)
    built = MakeCooperativeDiagram(scenario)
    assert foreign_reads(built.diagram, scenario.arm_names()) == []
    reads = station_reads(built.diagram, built.controllers["arm_a.controller"])
    assert "arm_a.wrench_measured.fault.y" in next(iter(reads["wrench_measured"].values())) or \
        name != "fault_wrist_sensor"


# --- the 25 g bursts (issue 13 item 5) -----------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("force_gain, largest_N", [
    # The paper's Omega: a 50 Hz squeeze oscillation grows from 1.8 s
    # (doubling every 50 ms) to 10 N at 2.34 s and dies out by 2.7 s.
    ([1e-3, 1e-3, 0.1], None),
    # Half of Omega_x, Omega_z: none (0.012 N measured, the 50 g run's level).
    ([5e-4, 5e-4, 0.1], 0.05),
])
def test_the_light_block_bursts_come_from_the_force_loop_gain(force_gain, largest_N):
    scenario = load_scenario(text=[
        ("{object: {mass: 0.025}, duration: 2.7, visualization: {record: false}, "
        "faults: {detection: {enabled: false}}}"),
        f"{{controller: {{kawasaki: {{force_gain: {force_gain}}}}}}}"])
    log, _, _ = run(scenario)
    t = log["time"]
    internal = np.linalg.norm(log["object.wrench_internal"], axis=1)
    late = t > 1.5
    if largest_N is not None:
        assert internal[late].max() < largest_N
        return
    peak = np.argmax(np.where(late, internal, 0.0))
    assert internal[peak] > 5.0 and 2.1 < t[peak] < 2.5
    # A squeeze: the arms' f_x opposite, at 50 Hz.
    burst = (t > 2.1) & (t < 2.4)
    f_a, f_b = log["arm_a.wrench_measured"][burst, 0], log["arm_b.wrench_measured"][burst, 0]
    assert np.corrcoef(f_a, f_b)[0, 1] < -0.99
    spectrum = np.abs(np.fft.rfft(f_a - f_a.mean()))
    frequency = np.fft.rfftfreq(len(f_a), t[1] - t[0])[np.argmax(spectrum)]
    assert 40.0 < frequency < 60.0


@pytest.mark.slow
def test_dropping_the_force_integral_at_the_switch_kicks_the_arm():
    """Why the default fallback holds Psi_i eta_i: with the literal
    sensorless reference (both force terms dropped) r'_ir steps by
    Psi_i eta_i (eta_z ~ -0.11 m/s carries the arm's weight while sigma_i^ is
    still near zero) and u_i by K_i times that; holding it, nothing steps."""
    fault = f"{{signal: wrench, kind: dropout, arm: arm_a, start: {START}, duration: {LENGTH}}}"
    peaks = {}
    for fallback in ("hold_integral", "sensorless"):
        _, log, _, report = one_fault(fault, fallback=fallback)
        switch = window(log, START + report["detection_delay_s"], START + report["detection_delay_s"] + 0.02)
        peaks[fallback] = np.abs(log["arm_a.actuation"][switch]).max()
        eta = log["arm_a.controller.force_integral"][switch][0]
        if fallback == "sensorless":
            assert eta[1] < -0.05
    # Holding: the command stays at its size on the circle (under 0.4 N m).
    assert peaks["hold_integral"] < 0.4
    # Dropping: several N m at once, ten times the arms' whole range.
    assert peaks["sensorless"] > 10 * peaks["hold_integral"]


@pytest.mark.slow
@pytest.mark.parametrize("fault, signal, reason", [
    # The tracker's last pose held 0.1 s while the block moves: e_o grows,
    # rho e_o (rho = 100) drives the arms after a pose the block has left,
    # 16 mm off the path 88 ms in.
    ("{signal: object_pose, kind: dropout, start: 1.0, duration: 0.1}", "object.position",
     r"object 1[0-9.]+ mm from its desired position exceeds guard.max_position_error = 15 mm"),
    # arm_b's second motor gives nothing: the arm's other joints and arm_a
    # fight the block's weight through the grasp, 105 N m asked 88 ms in.
    ("{signal: actuator, kind: dead, arm: arm_b, joint: 2, start: 1.0, duration: 0.5}", "arm_b.actuation",
     r"commanded torque 1[0-9.]+ N m on joint 2 exceeds guard.max_torque = 100 N m"),
])
def test_faults_no_arm_can_ride_out_end_in_a_guard_stop(fault, signal, reason):
    scenario = load_scenario(text=f"{{duration: 2.0, visualization: {{record: false}}, faults: {{inject: [{fault}]}}}}")
    with pytest.raises(DivergenceError) as caught:
        run(scenario)
    assert caught.value.signal == signal
    assert re.search(reason, str(caught.value)), str(caught.value)
    assert caught.value.time == pytest.approx(1.0885, abs=0.011)
    # The log is kept, and the summary says which fault was on.
    (report,) = caught.value.summary["faults"]["faults"]
    assert report["start_s"] == 1.0 and report["kind"] in ("dropout", "dead")
