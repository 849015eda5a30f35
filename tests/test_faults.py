"""Faults a real cell has (issue 13): injected in the hardware layer, seen by
the Kawasaki arms' own wrist monitors, survived through the fallback, and
commands clipped without windup.

The unit tests drive the FaultInjector and the WristSensorMonitor by hand;
the closed-loop ones inject each fault into the reference experiment
(kawasaki_experiment) for a short run and check what the summary's
``faults`` report says against the log.
"""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from coopmanip.diagrams.errors import DivergenceError, ScenarioError
from coopmanip.diagrams.faults import make_fault
from coopmanip.diagrams.scenario import FaultRecord, load_scenario
from coopmanip.diagrams.simulate import run
from coopmanip.diagrams.trajectory import make_reference
from coopmanip.systems.fault_injector import DELAY, HOLD, OFFSET, RAMP, SCALE, ZERO, Fault, FaultInjector
from coopmanip.systems.sensor_monitor import FROZEN, JUMP, RANGE, WristSensorMonitor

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
    values = dict(size=3, max_wrench=[5.0, 5.0, 0.5], max_jump=[0.5, 0.5, 0.05], frozen_time=0.01,
                  frozen_tolerance=1e-9, hold_off=0.1, period=H)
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
    monitor = make_monitor()
    readings = [live(k) for k in range(100)]
    readings[50] = [live(50)[0] + 0.8, live(50)[1], 0.0]  # one spike
    out = feed(monitor, readings + [live(k) for k in range(100, 400)])
    flagged = [k for k, (healthy, _) in enumerate(out) if not healthy]
    # The spike's tick (jump), the tick after (jump back), then 200 ticks
    # (hold_off 0.1 s) of passed checks.
    assert out[50][1] == JUMP and out[51][1] == JUMP
    assert flagged == list(range(50, 52 + 200 - 1))
    assert feed(monitor, [[6.0, 0.0, 0.0]])[0] == (False, RANGE)
    assert feed(monitor, [[np.nan, 0.0, 0.0]])[0] == (False, RANGE)


def test_a_frozen_reading_is_flagged_after_frozen_time():
    monitor = make_monitor()
    readings = [live(k) for k in range(30)] + [live(29)] * 40
    out = feed(monitor, readings)
    first = next(k for k, (healthy, _) in enumerate(out) if not healthy)
    # 20 unchanged ticks (0.01 s) after the last change at tick 29.
    assert first == 29 + 20 and out[first][1] == FROZEN


# --- closed loop: the reference experiment with one fault ---------------------------------

FAULT_START, FAULT_END = 1.0, 1.5


def faulty_run(fault, *, fallback="hold_integral", duration=2.5, extra=""):
    scenario = load_scenario(text=[
        f"{{duration: {duration}, visualization: {{record: false}}, "
        f"faults: {{detection: {{fallback: {fallback}}}, inject: [{fault}]}}}}", extra])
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
        f"{{duration: {DURATION}, visualization: {{record: false}}, "
        f"faults: {{detection: {{fallback: {fallback}}}, inject: [{fault}]}}}}", extra])
    log, summary, _ = run(scenario)
    (report,) = summary["faults"]["faults"]
    return scenario, log, summary, report


@pytest.fixture(scope="module")
def healthy_run():
    """The same run without a fault: its position error, sample by sample."""
    scenario = load_scenario(text=f"{{duration: {DURATION}, visualization: {{record: false}}}}")
    log, summary, _ = run(scenario)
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
    ("stuck", 19),
])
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


def test_a_spike_is_seen_on_its_tick(healthy_run):
    scenario, log, summary, report = one_fault(
        f"{{signal: wrench, kind: spike, arm: arm_a, start: {START}, duration: {LENGTH}, "
        f"size: [1.0, 1.0, 0.0], count: 3}}")
    assert report["detected"] is True and list(report["flagged_by"]) == ["arm_a"]
    assert report["flagged_by"]["arm_a"]["checks"] == ["jump"]
    # The first spike's tick (the log shows the verdict a tick on).
    assert 0.0 <= report["detection_delay_s"] <= TICKS
    assert len(report["spike_times_s"]) == 3
    assert_grasp_and_tracking_recover(scenario, log, report, healthy_run, internal_force_N=0.1)
