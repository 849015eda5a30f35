"""Metrics and the Theorem 1 monitor of a Kawasaki et al. run (K §6), planar or spatial (its figure: figure.py).

Tracking errors: the position error is the distance of the object centre
from its desired position (planar (x, z), spatial (x, y, z)); the
orientation error is the angle |theta^d - theta| (wrapped) in the plane and
the norm of the rotation vector of R^d R_o^T spatially (the e_R of K 13).
The internal force is (I - W^+ W) F of the measured wrenches (K 18), its norm
over the 3k or 6k entries (newtons and newton-metres together).

The Theorem 1 monitor V of K 35 (K 39, K 41) takes the true object inertia
M_o (planar diag(m, m, I), spatial blockdiag(m I, R I_b R^T) at every sample)
and each arm's task-space inertia M_i = J^-T H J^-1 from the arm's own model
plant (its arm kind's ``plant``); a redundant arm's term is 1/2 s_q^T H s_q,
its null-space part reported apart, with the self-motion drift
(self_motion_report.py).
"""

import numpy as np

from coopmanip.diagrams.config.scenario import task_space_of
from coopmanip.diagrams.controllers.kawasaki.config import KAWASAKI_VARIANTS
from coopmanip.diagrams.controllers.kawasaki.self_motion_report import (
    joint_space_arm_term,
    null_space_lyapunov,
    self_motion_metrics,
)
from coopmanip.diagrams.results.log_metrics import external_and_internal_forces, per_cycle, rms
from coopmanip.diagrams.station.desired_motion import make_reference
from coopmanip.diagrams.station.hardware import MEASURED_PREFIX
from coopmanip.systems.kawasaki.composite_adaptation import filter_transient_energy, filtered_samples
from coopmanip.systems.kawasaki.lyapunov import kawasaki_lyapunov


def true_object_parameters(scenario):
    """sigma_o of the simulated object (the task space's entries of its
    inertia about its centre, in its own frame: planar (m, I), spatial
    (m, Ixx, Iyy, Izz, Ixy, Ixz, Iyz))."""
    return task_space_of(scenario).object_parameters(scenario.object.mass, scenario.object.inertia_tensor())


def desired_object_motion(log, scenario):
    """(r^d, r'^d) at the log's sample times."""
    reference = make_reference(scenario)
    samples = [reference(t) for t in log["time"]]
    return np.array([s[0] for s in samples]), np.array([s[1] for s in samples])


def tracking_errors(log, scenario, r_d):
    """(position error (N) in m, orientation error (N) in rad) of the logged
    object against the desired poses ``r_d`` (the task space's
    ``pose_errors``: the distance of the centres, the rotation angle)."""
    task_space = task_space_of(scenario)
    return task_space.pose_errors(task_space.poses(r_d), task_space.poses(log["object.state_estimated"]))


def task_space_inertia(plant, kinematics, q):
    """M_i = J^-T H J^-1 (K 8) at every sample of q (N, n), from ``plant``
    (the arm's true model: the one its regressor was derived from)."""
    context = plant.CreateDefaultContext()
    m = np.shape(kinematics.jacobian(q[0]))[0]
    M = np.empty((len(q), m, m))
    for j, qj in enumerate(q):
        plant.SetPositions(context, qj)
        J = kinematics.jacobian(qj)
        H = plant.CalcMassMatrix(context)
        J_inv_H = np.linalg.solve(J.T, H)
        M[j] = np.linalg.solve(J.T, J_inv_H.T).T
    return M


def lyapunov_from_log(log, scenario, built):
    """V of K 35 (K 39, K 41 for the variants that know parameters), with the
    gains the built systems hold (not re-read from the scenario)."""
    gains = scenario.controller.kawasaki
    variant = KAWASAKI_VARIANTS[gains.variant]
    task_space = task_space_of(scenario)
    sigma_o = true_object_parameters(scenario)
    arms = []
    for arm in scenario.arms:
        controller = built.controllers[f"{arm.name}.controller"]
        n = built.model.arm_kinematics[arm.name].num_joints
        q = log[f"{arm.name}.state_estimated"][:, :n]
        sigma_i = controller.regressor().true_parameters()
        if controller.self_motion() is None:
            s, M = log[f"{arm.name}.controller.residual"], task_space_inertia(
                built.model.arm_kinds[arm.name].plant, built.model.arm_kinematics[arm.name], q)
        else:
            s, M = joint_space_arm_term(log, arm.name, built)
        arms.append({
            "s": s,
            "M": M,
            "dsigma": log[f"{arm.name}.controller.parameter_estimate"] - sigma_i if variant.adapt_arms else None,
            "Gamma": controller.gains().Gamma,
            "eta": log[f"{arm.name}.controller.force_integral"] if variant.use_force else None,
            "Psi": controller.gains().Psi,
        })
    return kawasaki_lyapunov(
        s_o=log["object.reference_model.residual"],
        M_o=task_space.object_mass_matrices(sigma_o, task_space.poses(log["object.state_estimated"])),
        dsigma_o=(log["object.reference_model.parameter_estimate"] - sigma_o) if variant.adapt_object else None,
        Gamma_o=built.controllers["object.reference_model"].gains().Gamma,
        arms=arms,
    )


def measured(log, port):
    """What the controllers read of a station output: the sensor layer's
    ``measured.{port}`` where it has one, else the station's own."""
    return log.get(f"{MEASURED_PREFIX}{port}", log[port])


def composite_transient(log, scenario, built):
    """ε = F_f − Y_f σ_o at every sample (the composite filter's transient,
    docs/identification.md) of the readings the object layer took, the
    filters run over the log as the law ran them; and the law (cutoff, R)."""
    law = built.controllers["object.reference_model"].composite()
    task_space = task_space_of(scenario)
    gravity = -built.model.plant.gravity_field().gravity_vector()[2]
    Y_f, F_f = filtered_samples(
        task_space, measured(log, "object.state_estimated"),
        [measured(log, f"{arm}.wrench_measured") for arm in law.arm_names], law.grasp_points,
        cutoff=law.cutoff, period=scenario.controller.control_period, gravity=gravity)
    return F_f - Y_f @ true_object_parameters(scenario), law


def composite_lyapunov(log, scenario, built, V):
    """V_c = V + εᵀ R ε / (4 λ) and its summary entries, or None without the
    law or with a log coarser than the ticks (the filters need every tick's
    reading to be rerun)."""
    t, h = log["time"], scenario.controller.control_period
    if built.controllers["object.reference_model"].composite() is None or (
            len(t) > 1 and abs((t[1] - t[0]) - h) > 1e-9 * h):
        return None
    epsilon, law = composite_transient(log, scenario, built)
    V_c = V + filter_transient_energy(np.nan_to_num(epsilon), law.weight, law.cutoff)
    increases = np.diff(V_c)
    return V_c, {
        "V_c_start": float(V_c[0]), "V_c_end": float(V_c[-1]), "V_c_max": float(V_c.max()),
        "V_c_largest_increase": float(max(0.0, increases.max())) if len(increases) else 0.0,
        "V_c_largest_increase_time_s": float(t[1:][np.argmax(increases)]) if len(increases) else 0.0,
        "max_filter_transient_N": float(np.nanmax(np.abs(epsilon))),
    }


def cycle_count(scenario, t):
    """How many revolutions the per-revolution entries cover at most."""
    traj = scenario.trajectory
    return max(1, traj.revolutions) if traj.type == "circle" else max(1, int(t[-1] // traj.period))


def kawasaki_metrics(log, scenario, built):
    """The summary entries of issue 3 for a Kawasaki run; adds "lyapunov.V"
    and the derived force signals to ``log``."""
    t = log["time"]
    traj = scenario.trajectory
    task_space = task_space_of(scenario)
    cycles = cycle_count(scenario, t)
    r_d, _ = desired_object_motion(log, scenario)
    position_error, orientation_error = tracking_errors(log, scenario, r_d)
    F_o, F_int = external_and_internal_forces(log, scenario)
    F_o_desired = log["object.reference_model.wrench_desired"]
    V = lyapunov_from_log(log, scenario, built)
    log["lyapunov.V"] = V
    log["object.wrench_external"] = F_o
    log["object.wrench_internal"] = F_int
    log["object.position_desired"] = r_d
    sigma_hat_o = log["object.reference_model.parameter_estimate"][-1]
    increases = np.diff(V)
    lyapunov = {
        "V_start": float(V[0]),
        "V_end": float(V[-1]),
        "V_max": float(V.max()),
        "largest_increase": float(max(0.0, increases.max())) if len(increases) else 0.0,
        "largest_increase_time_s": float(t[1:][np.argmax(increases)]) if len(increases) else 0.0,
    }
    composite = composite_lyapunov(log, scenario, built, V)
    if composite is not None:
        log["lyapunov.V_c"] = composite[0]
        lyapunov.update(composite[1])
    redundant = {}
    null_parts = null_space_lyapunov(log, scenario, built)
    if null_parts:
        V_null = sum(null_parts.values())
        log["lyapunov.V_null_space"] = V_null
        redundant = {
            "self_motion": self_motion_metrics(log, scenario, built, period=traj.period, cycles=cycles),
            "lyapunov_null_space": {"start": float(V_null[0]), "end": float(V_null[-1]), "max": float(V_null.max()),
                                    "max_share_of_V": float(np.max(V_null / np.maximum(V, 1e-300)))},
        }
    return redundant | {
        "object_position_error_rms_per_cycle_m": per_cycle(t, position_error, traj.period, cycles),
        "object_orientation_error_rms_per_cycle_rad": per_cycle(t, orientation_error, traj.period, cycles),
        "internal_force_rms_per_cycle_N": per_cycle(t, np.linalg.norm(F_int, axis=1), traj.period, cycles),
        "external_force_error_rms_per_cycle_N": per_cycle(
            t, np.linalg.norm(F_o - F_o_desired, axis=1), traj.period, cycles),
        "object_position_error_rms_m": float(rms(position_error)),
        "object_orientation_error_rms_rad": float(rms(orientation_error)),
        "object_mass_estimate_kg": float(sigma_hat_o[0]),
        "object_parameter_estimates": task_space.object_parameter_entries(sigma_hat_o),
        "object_true_parameters": task_space.object_parameter_entries(true_object_parameters(scenario)),
        "arm_parameter_estimates": {
            arm: log[f"{arm}.controller.parameter_estimate"][-1].tolist() for arm in scenario.arm_names()
        },
        "lyapunov": lyapunov,
    }
