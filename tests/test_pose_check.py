"""One arm's object-pose check against its own kinematics (systems/hardware/pose_check.py,
docs/identification.md): the kinematic object state through the grasp (C 3,
K 20) in both task spaces, the check's verdicts, and the system's contract."""

import numpy as np
import pytest

from coopmanip.diagrams.config.scenario import Scenario
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.station.station import MakeStation
from coopmanip.systems.hardware.pose_check import (
    PoseCheck,
    PoseCrossCheck,
    kinematic_object_state,
    pose_disagreement,
)

H = 5e-4


def arm_views(model, scenario, name):
    """(grasp_pose, jacobian, X_OC, grasp_point) of one arm of a station model."""
    kin = model.arm_kinematics[name]
    arm = next(a for a in scenario.arms if a.name == name)
    return kin.pose, kin.jacobian, model.grasp_frames[name], np.asarray(arm.grasp.position, dtype=float)


@pytest.fixture(scope="module", params=["planar", "spatial"])
def station(request):
    scenario = Scenario() if request.param == "planar" else load_scenario(name="spatial_kawasaki")
    _, model = MakeStation(scenario)
    return scenario, model


def test_the_kinematic_object_state_is_the_object_s_through_the_grasp(station):
    """At the start pose each arm's kinematics give the object's start pose
    (to the IK's tolerance); the twist W_i^-T J q' is the object's: the pose
    of X_WC(q + e q') X_OC^-1 moves by it (central differences), and
    W_i^T of it is the grasp point's twist (K 20)."""
    scenario, model = station
    ts = model.task_space
    x_start = np.concatenate([np.asarray(scenario.object.initial_pose, dtype=float)[: ts.pose_size], np.zeros(ts.m)])
    rng = np.random.default_rng(0)
    for arm in scenario.arms:
        grasp_pose, jacobian, X_OC, p_object = arm_views(model, scenario, arm.name)
        q = model.initial_positions[arm.name]
        x = kinematic_object_state(ts, grasp_pose(q), np.zeros(ts.m), X_OC, p_object)
        distance, angle = pose_disagreement(ts, ts.split_object_state(x_start).pose, ts.split_object_state(x).pose)
        assert distance < 1e-6 and angle < 1e-6
        v = rng.normal(0.0, 0.5, len(q))
        x = kinematic_object_state(ts, grasp_pose(q), jacobian(q) @ v, X_OC, p_object)
        eps = 1e-6

        def pose_at(s, q=q, v=v, grasp_pose=grasp_pose, X_OC=X_OC, p_object=p_object):
            state = kinematic_object_state(ts, grasp_pose(q + s * v), np.zeros(ts.m), X_OC, p_object)
            return ts.split_object_state(state).pose

        rate = ts.pose_error(pose_at(eps), pose_at(-eps)) / (2 * eps)
        twist = ts.split_object_state(x).twist
        np.testing.assert_allclose(twist, rate, rtol=0, atol=1e-6 * np.abs(rate).max())
        R = ts.split_object_state(x).R
        W = ts.grasp_block(ts.grasp_vector(R, p_object))
        np.testing.assert_allclose(W.T @ twist, jacobian(q) @ v, rtol=1e-12, atol=1e-12)


def test_the_check_flags_at_once_and_trusts_again_after_its_hold_off():
    check = PoseCheck(max_distance=1e-4, max_angle=1e-3, hold_off_ticks=20)
    state = check.initial_state()
    readings = [(2e-5, 1e-4)] * 10 + [(3e-4, 1e-4)] * 5 + [(1e-5, 2e-3)] + [(2e-5, 1e-4)] * 40 + [(np.nan, 0.0)]
    verdicts = []
    for distance, angle in readings:
        verdict = check.evaluate(state, distance, angle)
        state = verdict.next_state
        verdicts.append(verdict)
        assert np.all(np.isfinite(state))
    flagged = [k for k, v in enumerate(verdicts) if v.failed]
    assert flagged == [10, 11, 12, 13, 14, 15, len(readings) - 1]
    unhealthy = [k for k, v in enumerate(verdicts) if not v.healthy]
    # From the first disagreement through 20 ticks of agreement after the last.
    assert unhealthy == list(range(10, 16 + 19)) + [len(readings) - 1]
    assert PoseCheck.last_verdict(state)[:2] == (False, 7)
    with pytest.raises(ValueError, match="max_distance > 0"):
        PoseCheck(max_distance=0.0, max_angle=1e-3, hold_off_ticks=1)


def test_the_cross_check_passes_an_agreeing_measurement_and_replaces_a_faulty_one(station):
    """The system on arm_a at its start pose, moving: a measurement equal to
    the kinematic state is passed on as it is; one 1 mm off (a dropout's
    held sample) is replaced by the kinematic state at once, flagged in the
    state by the update, and used again only after the hold-off."""
    scenario, model = station
    ts = model.task_space
    name = scenario.arms[0].name
    grasp_pose, jacobian, X_OC, p_object = arm_views(model, scenario, name)
    q = model.initial_positions[name]
    n = len(q)
    check = PoseCheck(max_distance=1e-4, max_angle=1e-3, hold_off_ticks=3)
    system = PoseCrossCheck(task_space=ts, grasp_pose=grasp_pose, jacobian=jacobian, X_OC=X_OC,
                            grasp_point=p_object, check=check, num_joints=n, period=H)
    assert [system.get_input_port(i).get_name() for i in range(2)] == ["object_state", "estimated_state"]
    assert [system.get_output_port(i).get_name() for i in range(4)] == ["object_state", "pose_healthy",
                                                                        "pose_disagreement", "pose_failed_ticks"]
    context = system.CreateDefaultContext()
    v = np.random.default_rng(1).normal(0.0, 0.3, n)
    kinematic = kinematic_object_state(ts, grasp_pose(q), jacobian(q) @ v, X_OC, p_object)
    system.GetInputPort("estimated_state").FixValue(context, np.concatenate([q, v]))
    system.GetInputPort("object_state").FixValue(context, kinematic)
    np.testing.assert_array_equal(system.GetOutputPort("object_state").Eval(context), kinematic)
    off = kinematic.copy()
    off[0] += 1e-3
    system.GetInputPort("object_state").FixValue(context, off)
    np.testing.assert_allclose(system.GetOutputPort("object_state").Eval(context), kinematic, rtol=0, atol=1e-12)
    assert system.GetOutputPort("pose_healthy").Eval(context)[0] == 1.0  # the last tick's verdict
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    assert system.GetOutputPort("pose_healthy").Eval(context)[0] == 0.0
    np.testing.assert_allclose(system.GetOutputPort("pose_disagreement").Eval(context)[0], 1e-3, rtol=1e-6)
    assert system.GetOutputPort("pose_failed_ticks").Eval(context)[0] == 1.0
    # Agreeing again, 10 um off (within the threshold): the kinematic state
    # until the third agreeing tick, then the measurement.
    close = kinematic.copy()
    close[0] += 1e-5
    system.GetInputPort("object_state").FixValue(context, close)
    used = []
    for _ in range(4):
        out = system.GetOutputPort("object_state").Eval(context)
        used.append("measured" if np.array_equal(out, close) else "kinematic")
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    assert used == ["kinematic", "kinematic", "measured", "measured"]
    assert system.GetOutputPort("pose_healthy").Eval(context)[0] == 1.0
    # A measurement that is not a number is never passed on.
    bad = kinematic.copy()
    bad[1] = np.nan
    system.GetInputPort("object_state").FixValue(context, bad)
    assert np.all(np.isfinite(system.GetOutputPort("object_state").Eval(context)))
