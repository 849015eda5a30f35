"""Wires Kawasaki, Ramli & Ito's decentralized adaptive scheme (K §3-§5).

desired trajectory -> object reference model (F_o^d, sigma_o^) -> force
distributor (F_i^d) -> one adaptive arm controller per arm, each reading
only its own arm's state and wrist wrench (plus the object state and the
desired motion, which K A2 makes available to every arm).
"""

import dataclasses as dc

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource

from coopmanip.diagrams.station import OBJECT_NAME
from coopmanip.systems.adaptive_arm_controller import AdaptiveArmController, AdaptiveArmGains
from coopmanip.systems.arm_regressor import ArmRegressor
from coopmanip.systems.desired_trajectory import CircleReference, DesiredObjectTrajectory
from coopmanip.systems.force_distributor import ForceDistributor
from coopmanip.systems.object_reference_model import ObjectReferenceModel
from coopmanip.systems.robust_adaptation import from_config as robust_adaptation


@dc.dataclass(frozen=True)
class Variant:
    adapt_object: bool
    adapt_arms: bool
    use_force: bool
    object_feedback: bool


VARIANTS = {
    "adaptive": Variant(adapt_object=True, adapt_arms=True, use_force=True, object_feedback=True),
    "adaptive_object": Variant(adapt_object=True, adapt_arms=False, use_force=True, object_feedback=True),
    # K §5 (K 40): F_o^d = Y_o sigma_o, with no K_o s_o term.
    "known": Variant(adapt_object=False, adapt_arms=False, use_force=True, object_feedback=False),
    # The paper's comparison (its ref. 15): K 23 without Omega dF + Psi eta.
    "sensorless": Variant(adapt_object=True, adapt_arms=True, use_force=False, object_feedback=True),
}


def true_object_parameters(scenario):
    """sigma_o = (m, I) of the simulated object."""
    return np.array([scenario.object.mass, scenario.object.rotational_inertia()])


def object_initial_estimate(scenario):
    """sigma_o^(0): ``controller.kawasaki.object_initial_estimate`` when
    given, else zeros for the variants that adapt it (the paper) and the true
    values for those that know it."""
    gains = scenario.controller.kawasaki
    if gains.object_initial_estimate:
        return np.asarray(gains.object_initial_estimate, dtype=float)
    if VARIANTS[gains.variant].adapt_object:
        return np.zeros(2)
    return true_object_parameters(scenario)


def make_reference(scenario):
    t = scenario.trajectory
    radius = t.radius if t.type == "circle" else 0.0
    return CircleReference(start=tuple(scenario.object.initial_pose), radius=radius, period=t.period,
                           revolutions=t.revolutions)


def AddDesiredTrajectory(builder, scenario):
    return builder.AddNamedSystem("trajectory", DesiredObjectTrajectory(make_reference(scenario)))


def AddKawasakiControllers(builder, scenario, station, model):
    """Adds the K §3-§5 controllers; returns {name: system} of what it added."""
    c = scenario.controller
    gains = c.kawasaki
    variant = VARIANTS[gains.variant]
    h = c.control_period
    gravity = -model.plant.gravity_field().gravity_vector()[2]
    object_state = station.GetOutputPort(f"{OBJECT_NAME}.state_estimated")

    trajectory = AddDesiredTrajectory(builder, scenario)
    sigma_o_0 = object_initial_estimate(scenario)
    robust = gains.robust
    reference_model = builder.AddNamedSystem(
        f"{OBJECT_NAME}.reference_model",
        ObjectReferenceModel(
            period=h, rho=gains.rho, object_gain=gains.object_gain,
            adaptation_gain=gains.object_adaptation_gain,
            initial_estimate=sigma_o_0,
            adapt=variant.adapt_object, feedback=variant.object_feedback, gravity=gravity,
            robust=robust_adaptation(robust, Gamma=np.asarray(gains.object_adaptation_gain, dtype=float),
                                     sigma_0=sigma_o_0, sigma_gain=robust.object_sigma_gain,
                                     lower=robust.object_lower, upper=robust.object_upper),
        ),
    )
    builder.Connect(trajectory.GetOutputPort("desired_state"), reference_model.GetInputPort("desired_state"))
    builder.Connect(trajectory.GetOutputPort("desired_acceleration"),
                    reference_model.GetInputPort("desired_acceleration"))
    builder.Connect(object_state, reference_model.GetInputPort("object_state"))

    names = scenario.arm_names()
    distributor = builder.AddNamedSystem(
        "force_distributor",
        ForceDistributor(arm_names=names, grasp_points=[a.grasp.position for a in scenario.arms]),
    )
    f_int = np.asarray(c.internal_force or np.zeros(3 * len(names)), dtype=float)
    internal_force = builder.AddNamedSystem("internal_force", ConstantVectorSource(f_int))
    builder.Connect(internal_force.get_output_port(), distributor.GetInputPort("internal_force"))
    builder.Connect(reference_model.GetOutputPort("wrench_desired"), distributor.GetInputPort("wrench_desired"))
    builder.Connect(object_state, distributor.GetInputPort("object_state"))

    added = {
        "trajectory": trajectory,
        f"{OBJECT_NAME}.reference_model": reference_model,
        "force_distributor": distributor,
    }
    arm_gains = AdaptiveArmGains(
        K=np.asarray(gains.arm_gain, dtype=float), rho=gains.rho,
        Omega=np.asarray(gains.force_gain, dtype=float), Psi=np.asarray(gains.force_integral_gain, dtype=float),
        Gamma=gains.arm_adaptation_gain, filter_time_constant=gains.force_filter_time_constant,
    )
    for arm in scenario.arms:
        regressor = ArmRegressor.from_arm_config(arm)
        sigma_i = regressor.true_parameters()
        sigma_i_0 = np.zeros_like(sigma_i) if variant.adapt_arms else sigma_i
        controller = builder.AddNamedSystem(
            f"{arm.name}.controller",
            AdaptiveArmController(
                kinematics=model.arm_kinematics[arm.name], regressor=regressor,
                grasp_point=arm.grasp.position, gains=arm_gains, period=h,
                initial_estimate=sigma_i_0,
                adapt=variant.adapt_arms, use_force=variant.use_force,
                robust=robust_adaptation(robust, Gamma=gains.arm_adaptation_gain, sigma_0=sigma_i_0,
                                         sigma_gain=robust.arm_sigma_gain, lower=sigma_i_0 - robust.arm_bound,
                                         upper=sigma_i_0 + robust.arm_bound),
            ),
        )
        connect = builder.Connect
        connect(station.GetOutputPort(f"{arm.name}.state_estimated"), controller.GetInputPort("estimated_state"))
        connect(station.GetOutputPort(f"{arm.name}.wrench_measured"), controller.GetInputPort("wrench_measured"))
        connect(object_state, controller.GetInputPort("object_state"))
        connect(trajectory.GetOutputPort("desired_state"), controller.GetInputPort("desired_state"))
        connect(trajectory.GetOutputPort("desired_acceleration"), controller.GetInputPort("desired_acceleration"))
        connect(distributor.GetOutputPort(f"{arm.name}.wrench_desired"), controller.GetInputPort("wrench_desired"))
        connect(controller.GetOutputPort("actuation"), station.GetInputPort(f"{arm.name}.actuation"))
        added[f"{arm.name}.controller"] = controller
    return added
