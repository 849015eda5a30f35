"""Metrics, Theorem 1 monitor and figures of a Kawasaki et al. run (K §6)."""

import numpy as np

from coopmanip.diagrams.analysis import external_and_internal_forces, per_cycle, rms
from coopmanip.diagrams.scenario import KAWASAKI_VARIANTS
from coopmanip.diagrams.station import MakeArmPlant
from coopmanip.diagrams.trajectory import make_reference
from coopmanip.systems.lyapunov import kawasaki_lyapunov
from coopmanip.systems.object_model import object_mass_matrix


def true_object_parameters(scenario):
    """sigma_o = (m, I) of the simulated object."""
    return np.array([scenario.object.mass, scenario.object.rotational_inertia()])


def desired_object_motion(log, scenario):
    """(r^d, r'^d) at the log's sample times."""
    reference = make_reference(scenario)
    samples = [reference(t) for t in log["time"]]
    return np.array([s[0] for s in samples]), np.array([s[1] for s in samples])


def task_space_inertia(arm_config, kinematics, q):
    """M_i = J^-T H J^-1 (K 8) at every sample of q (N, n), from the arm's
    true model."""
    plant = MakeArmPlant(arm_config)
    context = plant.CreateDefaultContext()
    M = np.empty((len(q), 3, 3))
    for j, qj in enumerate(q):
        plant.SetPositions(context, qj)
        J_inv = np.linalg.inv(kinematics.jacobian(qj))
        M[j] = J_inv.T @ plant.CalcMassMatrix(context) @ J_inv
    return M


def lyapunov_from_log(log, scenario, built):
    """V of K 35 (K 39, K 41 for the variants that know parameters), with the
    gains the built systems hold (not re-read from the scenario)."""
    gains = scenario.controller.kawasaki
    variant = KAWASAKI_VARIANTS[gains.variant]
    sigma_o = true_object_parameters(scenario)
    arms = []
    for arm in scenario.arms:
        controller = built.controllers[f"{arm.name}.controller"]
        n = built.model.arm_kinematics[arm.name].num_joints
        q = log[f"{arm.name}.state_estimated"][:, :n]
        sigma_i = controller.regressor().true_parameters()
        arms.append({
            "s": log[f"{arm.name}.controller.residual"],
            "M": task_space_inertia(arm, built.model.arm_kinematics[arm.name], q),
            "dsigma": log[f"{arm.name}.controller.parameter_estimate"] - sigma_i if variant.adapt_arms else None,
            "Gamma": controller.gains().Gamma,
            "eta": log[f"{arm.name}.controller.force_integral"] if variant.use_force else None,
            "Psi": controller.gains().Psi,
        })
    return kawasaki_lyapunov(
        s_o=log["object.reference_model.residual"],
        M_o=object_mass_matrix(sigma_o),
        dsigma_o=(log["object.reference_model.parameter_estimate"] - sigma_o) if variant.adapt_object else None,
        Gamma_o=built.controllers["object.reference_model"].adaptation_gain(),
        arms=arms,
    )


def kawasaki_metrics(log, scenario, built):
    """The summary entries of issue 3 for a Kawasaki run; adds "lyapunov.V"
    and the derived force signals to ``log``."""
    t = log["time"]
    traj = scenario.trajectory
    cycles = max(1, traj.revolutions) if traj.type == "circle" else max(1, int(t[-1] // traj.period))
    r_d, _ = desired_object_motion(log, scenario)
    r_o = log["object.state_estimated"][:, :3]
    position_error = np.linalg.norm(r_d[:, :2] - r_o[:, :2], axis=1)
    F_o, F_int = external_and_internal_forces(log, scenario)
    F_o_desired = log["object.reference_model.wrench_desired"]
    V = lyapunov_from_log(log, scenario, built)
    log["lyapunov.V"] = V
    log["object.wrench_external"] = F_o
    log["object.wrench_internal"] = F_int
    log["object.position_desired"] = r_d
    sigma_hat_o = log["object.reference_model.parameter_estimate"][-1]
    increases = np.diff(V)
    return {
        "object_position_error_rms_per_cycle_m": per_cycle(t, position_error, traj.period, cycles),
        "internal_force_rms_per_cycle_N": per_cycle(t, np.linalg.norm(F_int, axis=1), traj.period, cycles),
        "external_force_error_rms_per_cycle_N": per_cycle(
            t, np.linalg.norm(F_o - F_o_desired, axis=1), traj.period, cycles),
        "object_position_error_rms_m": float(rms(position_error)),
        "object_mass_estimate_kg": float(sigma_hat_o[0]),
        "object_parameter_estimates": {"mass_kg": float(sigma_hat_o[0]), "inertia_kg_m2": float(sigma_hat_o[1])},
        "object_true_parameters": {"mass_kg": scenario.object.mass,
                                   "inertia_kg_m2": scenario.object.rotational_inertia()},
        "arm_parameter_estimates": {
            arm: log[f"{arm}.controller.parameter_estimate"][-1].tolist() for arm in scenario.arm_names()
        },
        "lyapunov": {
            "V_start": float(V[0]),
            "V_end": float(V[-1]),
            "V_max": float(V.max()),
            "largest_increase": float(max(0.0, increases.max())) if len(increases) else 0.0,
            "largest_increase_time_s": float(t[1:][np.argmax(increases)]) if len(increases) else 0.0,
        },
    }


def write_kawasaki_figure(path, log, scenario):
    """A figure like the paper's Fig. 4/5: path, x error, x external force,
    mass estimate, internal force."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = log["time"]
    r_o = log["object.state_estimated"][:, :3]
    r_d = log["object.position_desired"]
    F_o = log["object.wrench_external"]
    F_o_desired = log["object.reference_model.wrench_desired"]
    F_int = log["object.wrench_internal"]
    sigma_o = log["object.reference_model.parameter_estimate"]
    fig, axes = plt.subplots(5, 1, figsize=(7, 13), constrained_layout=True)
    ax = axes[0]
    ax.plot(r_d[:, 0] * 1e3, r_d[:, 1] * 1e3, "k--", lw=1, label="desired")
    ax.plot(r_o[:, 0] * 1e3, r_o[:, 1] * 1e3, lw=1, label="object")
    ax.set(xlabel="x [mm]", ylabel="z [mm]", title="(a) object trajectory", aspect="equal")
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5))
    axes[1].plot(t, (r_d[:, 0] - r_o[:, 0]) * 1e3, lw=0.8)
    axes[1].set(xlabel="t [s]", ylabel="e_x [mm]", title="(b) x element of object position error")
    axes[2].plot(t, F_o[:, 0], lw=0.8, label="measured W F")
    axes[2].plot(t, F_o_desired[:, 0], "k--", lw=0.8, label="desired F_o^d")
    axes[2].set(xlabel="t [s]", ylabel="f_x [N]", title="(c) x element of external force")
    axes[2].legend(loc="upper right")
    axes[3].plot(t, sigma_o[:, 0] * 1e3, lw=1, label="estimate")
    axes[3].axhline(scenario.object.mass * 1e3, color="k", ls="--", lw=0.8, label="true")
    axes[3].set(xlabel="t [s]", ylabel="m [g]", title="(d) estimated mass of object")
    axes[3].legend(loc="lower right")
    axes[4].plot(t, np.linalg.norm(F_int, axis=1), lw=0.8)
    axes[4].set(xlabel="t [s]", ylabel="|(I - W+W) F| [N]", title="(e) internal force")
    controller = f"kawasaki/{scenario.controller.kawasaki.variant}"
    fig.suptitle(f"{scenario.name}: {controller}")
    fig.savefig(path, dpi=110)
    plt.close(fig)
