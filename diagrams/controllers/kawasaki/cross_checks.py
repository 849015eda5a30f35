"""Each Kawasaki arm's cross-checks of what it measures against what its own
model says (issue 21; docs/identification.md), wired per arm, reading no
other arm:

- the pose check (``faults.detection.pose_check``): the measured object pose
  against X_WC(q_i) X_OC⁻¹ of the arm's own encoders (C 3's r_i(q_i), K 20);
  its output, the checked object state, is what the arm's controller and its
  own copy of the object layer read (diagrams/controllers/kawasaki/wiring.py);
- the wrist-bias check (``faults.detection.bias_check``): the arm's momentum
  observer from its own model plant, encoders and the torque its drives
  applied (the station's ``{arm}.net_actuation``) against its wrist reading;
  it reports a drift (the fault report), it does not change the control.

Thresholds come from the scenario's ``sensors`` (and the path, for the pose):
``pose_thresholds`` and ``BiasCheck.from_noise`` with the floors below.
"""

import numpy as np

from coopmanip.diagrams.config.scenario import per_arm
from coopmanip.diagrams.station.desired_motion import make_reference, sample_times
from coopmanip.diagrams.station.station import OBJECT_NAME, SCENES
from coopmanip.systems.hardware.momentum_observer import (
    BiasCheck,
    MomentumObserver,
    MomentumObserverGains,
    filtered_noise_std,
)
from coopmanip.systems.hardware.pose_check import PoseCheck, PoseCrossCheck, pose_thresholds

# Spacing (s) of the desired path's samples for its fastest motion.
PATH_SPEED_STEP_S = 0.005


def path_speeds(scenario, task_space):
    """(largest |v^d|, largest |omega^d|) of the desired object motion."""
    reference = make_reference(scenario)
    p = task_space.position_size
    twists = np.array([reference(float(t))[1] for t in sample_times(scenario, PATH_SPEED_STEP_S)])
    return float(np.linalg.norm(twists[:, :p], axis=1).max()), float(np.linalg.norm(twists[:, p:], axis=1).max())


def jacobian_sensitivity(kinematics, q, position_size):
    """(Σ_j |∂p/∂q_j|, Σ_j |∂θ/∂q_j|): the column norms of J's position and
    rotation rows at q, summed: how far one count of every encoder moves the
    arm's kinematic object pose at most."""
    J = np.asarray(kinematics.jacobian(q))
    return (float(np.linalg.norm(J[:position_size], axis=0).sum()),
            float(np.linalg.norm(J[position_size:], axis=0).sum()))


def pose_check(scenario, model, arm_name):
    """The PoseCheck of one arm: ``faults.detection.pose_max_*`` when given,
    else ``pose_thresholds`` of the sensors, the path and the arm at its start."""
    d, e, ts = scenario.faults.detection, scenario.sensors, model.task_space
    p = ts.position_size
    speed, angular_speed = path_speeds(scenario, ts)
    position_sensitivity, angle_sensitivity = jacobian_sensitivity(
        model.arm_kinematics[arm_name], model.initial_positions[arm_name], p)
    noise = np.asarray(e.object_pose_noise_std or [0.0] * ts.pose_size, dtype=float)
    distance, angle = pose_thresholds(
        speed=speed, angular_speed=angular_speed, delay=e.object_pose_delay,
        encoder_resolution=e.encoder_resolution, position_sensitivity=position_sensitivity,
        angle_sensitivity=angle_sensitivity, position_noise_std=float(np.max(noise[:p], initial=0.0)),
        angle_noise_std=float(np.max(noise[p:], initial=0.0)), position_size=p, angle_size=ts.m - p)
    return PoseCheck(max_distance=d.pose_max_distance or distance, max_angle=d.pose_max_angle or angle,
                     hold_off_ticks=round(d.pose_hold_off / scenario.controller.control_period))


def AddPoseChecks(builder, scenario, station, model):
    """One PoseCrossCheck per arm (``{arm}.pose_check``), each reading the
    object state and its own arm's state; returns {arm: system}."""
    h = scenario.controller.control_period
    object_state = station.GetOutputPort(f"{OBJECT_NAME}.state_estimated")
    checks = {}
    for arm in scenario.arms:
        kinematics = model.arm_kinematics[arm.name]
        system = builder.AddNamedSystem(f"{arm.name}.pose_check", PoseCrossCheck(
            task_space=model.task_space, grasp_pose=kinematics.pose, jacobian=kinematics.jacobian,
            X_OC=model.grasp_frames[arm.name], grasp_point=arm.grasp.position,
            check=pose_check(scenario, model, arm.name), num_joints=kinematics.num_joints, period=h))
        builder.Connect(object_state, system.GetInputPort("object_state"))
        builder.Connect(station.GetOutputPort(f"{arm.name}.state_estimated"), system.GetInputPort("estimated_state"))
        checks[arm.name] = system
    return checks


def bias_check(scenario, task_space, arm_name):
    """The BiasCheck of one arm: ``bias_sigmas`` filtered sigmas of its
    sensor's noise (``sensors.wrench_noise_std``), at least the scene's
    ``WRIST_BIAS_FLOOR`` (diagrams/station/{planar,spatial}_scene.py)."""
    d = scenario.faults.detection
    h = scenario.controller.control_period
    std = per_arm(scenario.sensors.wrench_noise_std, [arm_name])[arm_name]
    m = task_space.m
    std = np.zeros(m) if std is None else np.broadcast_to(std, (m,))
    floor = np.asarray(SCENES[scenario.task_space].WRIST_BIAS_FLOOR, dtype=float)
    threshold = np.maximum(d.bias_sigmas * filtered_noise_std(std, d.bias_observer_gain, h), floor)
    return BiasCheck(threshold=tuple(threshold), tare_start_ticks=round(d.bias_tare[0] / h),
                     tare_end_ticks=round(d.bias_tare[1] / h))


def AddBiasChecks(builder, scenario, station, model):
    """One MomentumObserver with its BiasCheck per arm
    (``{arm}.momentum_observer``), each on its own arm's state, wrist reading
    and applied torque, from its arm kind's own model plant; returns {arm: system}."""
    d = scenario.faults.detection
    gains = MomentumObserverGains(gain=d.bias_observer_gain, period=scenario.controller.control_period)
    ts = model.task_space
    observers = {}
    for arm in scenario.arms:
        observer = builder.AddNamedSystem(f"{arm.name}.momentum_observer", MomentumObserver(
            plant=model.arm_kinds[arm.name].make_plant(), gains=gains, kinematics=model.arm_kinematics[arm.name],
            wrench_size=ts.m, check=bias_check(scenario, ts, arm.name)))
        for port in ("state_estimated", "wrench_measured"):
            builder.Connect(station.GetOutputPort(f"{arm.name}.{port}"),
                            observer.GetInputPort("estimated_state" if port == "state_estimated" else port))
        builder.Connect(station.GetOutputPort(f"{arm.name}.net_actuation"), observer.GetInputPort("actuation_applied"))
        observers[arm.name] = observer
    return observers
