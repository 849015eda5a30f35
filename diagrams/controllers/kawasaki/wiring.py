"""Wires Kawasaki, Ramli & Ito's decentralized adaptive scheme (K §3-§5), planar or spatial.

desired trajectory -> object reference model (F_o^d, sigma_o^) -> force
distributor (F_i^d; with friction grasps, f_int^d from the squeeze of
``controller.squeeze`` beside it, systems/kawasaki/squeeze.py) -> one
adaptive arm controller per arm, each reading
only its own arm's state and wrist wrench (plus the object state and the
desired motion, which K A2 makes available to every arm). Each arm checks its
own wrist sensor (``faults.detection``, systems/hardware/sensor_monitor.py) and knows
its own torque limits (``actuators.torque_limit``), for the fallback and the
anti-windup rule of systems/kawasaki/arm_controller.py.

One wiring for both task spaces (``scenario.task_space``, the station's
``model.task_space``): planar (m = 3, sigma_o = (m, I), the 3-link arms'
ArmRegressor) or spatial (m = 6, sigma_o = (m, Ixx, Iyy, Izz, Ixy, Ixz, Iyz),
SPEC §7.2's circle with a yaw), each arm with the kinematics and regressor
of its own arm kind (``model.arm_kinds``: any arm model, Pinocchio's). Every gain
diagonal of ``controller.kawasaki`` then has m entries and Gamma_o one per
entry of sigma_o (the entry's validation,
diagrams/controllers/kawasaki/validation.py). An arm with more joints than m
runs the redundant law (systems/kawasaki/redundancy.py) with its self-motion
gains (``self_motion_gains``: its null-space damping, one per joint, checked
here against its arm kind; the posture objective of its joint limits; H of
its own model for N-bar).

``KAWASAKI`` is the controller's registry object.
"""

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource

from coopmanip.diagrams.config.checks import EVERY_ARM
from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import per_arm, stacked_per_arm, task_space_of
from coopmanip.diagrams.controllers.base import Controller
from coopmanip.diagrams.controllers.kawasaki.config import KAWASAKI_VARIANTS, KawasakiConfig
from coopmanip.diagrams.controllers.kawasaki.cross_checks import AddBiasChecks, AddPoseChecks
from coopmanip.diagrams.controllers.kawasaki.fault_report import fault_report
from coopmanip.diagrams.controllers.kawasaki.figure import write_kawasaki_figure
from coopmanip.diagrams.controllers.kawasaki.report import kawasaki_metrics, true_object_parameters
from coopmanip.diagrams.controllers.kawasaki.validation import validate_kawasaki
from coopmanip.diagrams.station.desired_motion import make_reference, sample_times
from coopmanip.diagrams.station.pads import squeeze_rule
from coopmanip.diagrams.station.path_check import STEP_S, check_path
from coopmanip.diagrams.station.station import OBJECT_NAME, SCENES
from coopmanip.systems.common.desired_trajectory import DesiredObjectTrajectory
from coopmanip.systems.hardware.sensor_monitor import WristSensorMonitor
from coopmanip.systems.kawasaki.arm_controller import AdaptiveArmController, AdaptiveArmGains
from coopmanip.systems.kawasaki.composite_adaptation import CompositeLaw
from coopmanip.systems.kawasaki.force_distributor import ForceDistributor
from coopmanip.systems.kawasaki.object_reference_model import ObjectGains, ObjectReferenceModel
from coopmanip.systems.kawasaki.redundancy import SelfMotionGains
from coopmanip.systems.kawasaki.robust_adaptation import from_config as robust_from_config
from coopmanip.systems.kawasaki.squeeze import SqueezeSource

# The friction grasp's squeeze (systems/kawasaki/squeeze.py), beside the distributor.
SQUEEZE_NAME = "squeeze"
# Spacing (s) of the samples of the desired path checked before a run.
PATH_CHECK_STEP_S = STEP_S


def object_initial_estimate(scenario):
    """sigma_o^(0): ``controller.kawasaki.object_initial_estimate`` when
    given, else zeros for the variants that adapt it (the paper) and the true
    values for those that know it."""
    gains = scenario.controller.kawasaki
    if gains.object_initial_estimate:
        return np.asarray(gains.object_initial_estimate, dtype=float)
    if KAWASAKI_VARIANTS[gains.variant].adapt_object:
        return np.zeros(task_space_of(scenario).sigma_o_size)
    return true_object_parameters(scenario)


def object_gains(scenario):
    """The ObjectGains (rho, K_o, Gamma_o) of ``controller.kawasaki``."""
    k = scenario.controller.kawasaki
    return ObjectGains(rho=k.rho, K=k.object_gain, Gamma=k.object_adaptation_gain)


def composite_law(scenario):
    """The CompositeLaw of ``controller.kawasaki.composite`` (every arm's
    reading, in the scenario's order), or None when it is off."""
    c = scenario.controller.kawasaki.composite
    if not c.enabled:
        return None
    weight = c.weight or SCENES[scenario.task_space].COMPOSITE_WEIGHT
    return CompositeLaw(cutoff=c.cutoff, weight=weight, arm_names=scenario.arm_names(),
                        grasp_points=[a.grasp.position for a in scenario.arms])


def arm_gains(scenario):
    """The AdaptiveArmGains (K_i, rho, Omega_i, Psi_i, Gamma_i, tau_f) of
    ``controller.kawasaki``, the same for every arm."""
    k = scenario.controller.kawasaki
    return AdaptiveArmGains(K=np.asarray(k.arm_gain, dtype=float), rho=k.rho,
                            Omega=np.asarray(k.force_gain, dtype=float),
                            Psi=np.asarray(k.force_integral_gain, dtype=float), Gamma=k.arm_adaptation_gain,
                            filter_time_constant=k.force_filter_time_constant)


def self_motion_gains(scenario, model):
    """{arm: SelfMotionGains, or None for an arm with n = m} of
    ``controller.kawasaki``: K_n = ``null_space_damping`` (its entry for the
    arm, else "all", else zeros), the posture objective of the arm kind's
    joint limits (``ArmKind.nominal_posture`` with k_nu, delta and kappa of
    the section; none for k_nu = 0) and, for N-bar, H of the arm's own model.

    Raises:
        ScenarioError: naming ``controller.kawasaki.null_space_damping.<key>``
            when its length is not the arm's joints, or when it names an arm
            with n = m (which has no self-motion; "all" skips those).
    """
    k = scenario.controller.kawasaki
    m = model.task_space.m
    field = "controller.kawasaki.null_space_damping"
    gains = {}
    for arm in scenario.arms:
        kind = model.arm_kinds[arm.name]
        n = kind.num_joints
        key = arm.name if arm.name in k.null_space_damping else EVERY_ARM
        damping = k.null_space_damping.get(key)
        if n == m:
            if key == arm.name:
                raise ScenarioError(f"{field}.{key}", damping, f"{arm.name} has n = m = {m} joints: no self-motion")
            gains[arm.name] = None
            continue
        if damping is None:
            damping = [0.0] * n
        elif len(damping) != n:
            raise ScenarioError(f"{field}.{key}", damping, f"must have {n} entries (one per joint of {arm.name})")
        posture = None if k.posture_gain == 0 else kind.nominal_posture(
            gain=k.posture_gain, margin=k.posture_margin, barrier_weight=k.posture_barrier)
        weighted = k.null_space_projector == "dynamically_consistent"
        gains[arm.name] = SelfMotionGains(damping=damping, posture=posture,
                                          mass_matrix=kind.mass_matrix if weighted else None)
    return gains


def check_desired_path(scenario, model, *, step=PATH_CHECK_STEP_S):
    """Refuses a desired object path an arm cannot follow: every ``step`` of
    the desired motion over the run, each arm's grasp frame must pass its
    arm kind's ``solve`` (the start's checks; diagrams/station/path_check.py).

    Raises:
        ScenarioError: naming the arm, the time and the object pose.
    """
    check_path(scenario, make_reference(scenario), sample_times(scenario, step), model)


def wrist_monitor(scenario, size):
    """The WristSensorMonitor of ``faults.detection`` for a wrench of
    ``size`` entries, or None when detection is off or the variant uses no
    force sensor. Its range and rate limits are ``max_wrench`` and
    ``max_jump``, or where empty the scene's wrist sensor's."""
    d = scenario.faults.detection
    if not d.enabled or not KAWASAKI_VARIANTS[scenario.controller.kawasaki.variant].use_force:
        return None
    scene = SCENES[scenario.task_space]
    max_wrench, max_jump = d.max_wrench or scene.WRIST_FULL_SCALE, d.max_jump or scene.WRIST_MAX_JUMP
    try:
        return WristSensorMonitor.from_times(
            size=size, max_wrench=max_wrench, max_jump=max_jump, frozen_time=d.frozen_time,
            frozen_tolerance=d.frozen_tolerance, hold_off=d.hold_off, period=scenario.controller.control_period,
            fallback_checks=d.fallback_checks)
    except ValueError as e:
        raise ScenarioError("faults.detection.max_wrench", [list(max_wrench), list(max_jump)], str(e)) from None


def _add_object_layer(builder, scenario, station, model, *, prefix, object_state, trajectory, internal_force, rule,
                      gains, variant, gravity):
    """One object layer (K 13-18): the reference model and the force
    distributor on ``object_state``, named with ``prefix``, the internal
    force from the ``internal_force`` source or, with a friction grasp's
    squeeze ``rule``, from its own SqueezeSource; returns the three (the
    squeeze source or None)."""
    c = scenario.controller
    task_space = model.task_space
    sigma_o_0 = object_initial_estimate(scenario)
    robust = c.kawasaki.robust
    law = composite_law(scenario)
    reference_model = builder.AddNamedSystem(
        f"{prefix}{OBJECT_NAME}.reference_model",
        ObjectReferenceModel(
            period=c.control_period, gains=gains, initial_estimate=sigma_o_0,
            adapt=variant.adapt_object, feedback=variant.object_feedback, gravity=gravity,
            robust=robust_from_config(robust, sigma_0=sigma_o_0, sigma_gain=robust.object_sigma_gain,
                                      lower=robust.object_lower, upper=robust.object_upper),
            task_space=task_space, composite=law,
        ),
    )
    if law is not None:
        # The composite law's information: every arm's wrist reading.
        for name in law.arm_names:
            builder.Connect(station.GetOutputPort(f"{name}.wrench_measured"),
                            reference_model.GetInputPort(f"{name}.wrench_measured"))
    builder.Connect(trajectory.GetOutputPort("desired_state"), reference_model.GetInputPort("desired_state"))
    builder.Connect(trajectory.GetOutputPort("desired_acceleration"),
                    reference_model.GetInputPort("desired_acceleration"))
    builder.Connect(object_state, reference_model.GetInputPort("object.estimated_state"))
    distributor = builder.AddNamedSystem(
        f"{prefix}force_distributor",
        ForceDistributor(arm_names=scenario.arm_names(), grasp_points=[a.grasp.position for a in scenario.arms],
                         task_space=task_space),
    )
    squeeze = None
    if rule is None:
        builder.Connect(internal_force.get_output_port(), distributor.GetInputPort("internal_force"))
    else:
        # A friction grasp: f_int^d = lambda e beside F^d, from F_o^d and the object state alone.
        squeeze = builder.AddNamedSystem(f"{prefix}{SQUEEZE_NAME}", SqueezeSource(
            rule, value=c.squeeze.value if c.squeeze.mode == "fixed" else None, task_space=task_space))
        builder.Connect(reference_model.GetOutputPort("wrench_desired"), squeeze.GetInputPort("wrench_desired"))
        builder.Connect(object_state, squeeze.GetInputPort("object.estimated_state"))
        builder.Connect(squeeze.GetOutputPort("internal_force"), distributor.GetInputPort("internal_force"))
    builder.Connect(reference_model.GetOutputPort("wrench_desired"), distributor.GetInputPort("wrench_desired"))
    builder.Connect(object_state, distributor.GetInputPort("object.estimated_state"))
    return reference_model, distributor, squeeze


def AddKawasakiControllers(builder, scenario, station, model, *, object_gains, arm_gains):
    """Adds the K §3-§5 controllers with the given gains (``object_gains``,
    ``arm_gains`` of the scenario, or explicitly others: the Theorem 1 test's
    wrong laws); returns {name: system} of what it added."""
    c = scenario.controller
    gains = c.kawasaki
    variant = KAWASAKI_VARIANTS[gains.variant]
    task_space = model.task_space
    h = c.control_period
    gravity = -model.plant.gravity_field().gravity_vector()[2]
    object_state = station.GetOutputPort(f"{OBJECT_NAME}.state_estimated")

    trajectory = builder.AddNamedSystem("trajectory",
                                        DesiredObjectTrajectory(make_reference(scenario), task_space))
    names = scenario.arm_names()
    rule = squeeze_rule(scenario, model)
    internal_force = None if rule is not None else builder.AddNamedSystem(
        "internal_force", ConstantVectorSource(stacked_per_arm(c.internal_force, names, task_space.m)))
    added = {"trajectory": trajectory}
    robust = gains.robust
    # With the pose check every arm reads its own checked object state, and
    # runs its own copy of the object layer on it (K A2: each arm computes
    # F_o^d and its F_i^d): the first arm's is logged as the object layer.
    checks = AddPoseChecks(builder, scenario, station, model) if scenario.faults.detection.pose_check else {}
    states, layers = {}, {}
    for i, name in enumerate(names):
        states[name] = checks[name].GetOutputPort("object_state") if checks else object_state
        if i == 0 or checks:
            prefix = "" if i == 0 else f"{name}."
            layers[name] = _add_object_layer(builder, scenario, station, model, prefix=prefix, object_state=states[name],
                                             trajectory=trajectory, internal_force=internal_force, rule=rule,
                                             gains=object_gains, variant=variant, gravity=gravity)
            added.update({f"{prefix}{OBJECT_NAME}.reference_model": layers[name][0],
                          f"{prefix}force_distributor": layers[name][1]})
            if layers[name][2] is not None:
                added[f"{prefix}{SQUEEZE_NAME}"] = layers[name][2]
        else:
            layers[name] = layers[names[0]]
    added.update({f"{name}.pose_check": check for name, check in checks.items()})
    if scenario.faults.detection.bias_check:
        added.update({f"{name}.momentum_observer": observer
                      for name, observer in AddBiasChecks(builder, scenario, station, model).items()})
    limits = per_arm(scenario.actuators.torque_limit, names)
    self_motion = self_motion_gains(scenario, model)
    for arm in scenario.arms:
        regressor = model.arm_kinds[arm.name].regressor
        sigma_i = regressor.true_parameters()
        sigma_i_0 = np.zeros_like(sigma_i) if variant.adapt_arms else sigma_i
        controller = builder.AddNamedSystem(
            f"{arm.name}.controller",
            AdaptiveArmController(
                kinematics=model.arm_kinematics[arm.name], regressor=regressor,
                grasp_point=arm.grasp.position, gains=arm_gains, period=h,
                initial_estimate=sigma_i_0,
                adapt=variant.adapt_arms, use_force=variant.use_force,
                robust=robust_from_config(robust, sigma_0=sigma_i_0, sigma_gain=robust.arm_sigma_gain,
                                          lower=sigma_i_0 - robust.arm_bound, upper=sigma_i_0 + robust.arm_bound),
                monitor=wrist_monitor(scenario, station.GetOutputPort(f"{arm.name}.wrench_measured").size()),
                fallback=scenario.faults.detection.fallback,
                return_ticks=round(scenario.faults.detection.return_time / h),
                torque_limit=limits[arm.name],
                task_space=task_space,
                self_motion=self_motion[arm.name],
            ),
        )
        connect = builder.Connect
        connect(station.GetOutputPort(f"{arm.name}.state_estimated"), controller.GetInputPort("estimated_state"))
        connect(station.GetOutputPort(f"{arm.name}.wrench_measured"), controller.GetInputPort("wrench_measured"))
        connect(states[arm.name], controller.GetInputPort("object.estimated_state"))
        connect(trajectory.GetOutputPort("desired_state"), controller.GetInputPort("desired_state"))
        connect(trajectory.GetOutputPort("desired_acceleration"), controller.GetInputPort("desired_acceleration"))
        connect(layers[arm.name][1].GetOutputPort(f"{arm.name}.wrench_desired"), controller.GetInputPort("wrench_desired"))
        connect(controller.GetOutputPort("actuation"), station.GetInputPort(f"{arm.name}.actuation"))
        added[f"{arm.name}.controller"] = controller
    return added


class Kawasaki(Controller):
    """The registry object of the Kawasaki et al. controllers."""

    config_type = KawasakiConfig

    def validate(self, scenario, config):
        validate_kawasaki(scenario, config)

    def label(self, scenario):
        return f"kawasaki/{scenario.controller.kawasaki.variant}"

    def check_path(self, scenario, model):
        check_desired_path(scenario, model)

    def object_gains(self, scenario):
        """The ObjectGains the object reference model runs with."""
        return object_gains(scenario)

    def arm_gains(self, scenario):
        """The AdaptiveArmGains every arm's controller runs with."""
        return arm_gains(scenario)

    def add_systems(self, builder, scenario, station, model):
        return AddKawasakiControllers(builder, scenario, station, model, object_gains=self.object_gains(scenario),
                                      arm_gains=self.arm_gains(scenario))

    def metrics(self, scenario, built, log):
        metrics = kawasaki_metrics(log, scenario, built)
        d = scenario.faults.detection
        if (scenario.faults.inject or wrist_monitor(scenario, task_space_of(scenario).m) is not None
                or d.pose_check or d.bias_check):
            metrics["faults"] = fault_report(log, scenario, built)
        return metrics

    def figures(self, scenario, built, log):
        return {"kawasaki.png": lambda path: write_kawasaki_figure(path, log, scenario, built)}


KAWASAKI = Kawasaki()
