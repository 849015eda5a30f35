"""What a Kawasaki et al. run says about its redundant arms (n > m; docs/redundant_arms.md).

V's arm part. For an arm on the redundant law (its controller's
``self_motion()`` set) K 35's 1/2 s_i^T M_i s_i becomes 1/2 s_q^T H s_q, with
s_q = q' - q'_r the controller's ``joint_residual`` and H the arm's own model
plant's mass matrix at every sample; it splits H-orthogonally into
1/2 s_i^T Lambda s_i + 1/2 s_n^T H s_n, s_n = N-bar s_q (redundancy.
``arm_lyapunov_parts``): the second term, the self-motion residual's kinetic
energy, is reported apart (``null_space_lyapunov``).

Self-motion drift: d(t) = |N(q) (q - q_bar)|, N = I - J^+ J, q_bar the
arm kind's nominal posture (the middle of its joint ranges): how far the
posture has moved from the nominal along the self-motion
(redundancy.``self_motion_distance``); with the posture term it stays
bounded, the plain pseudo-inverse lets it drift revolution after revolution.
Beside it |q(kT) - q(0)| at the end of each revolution (the cyclicity of the
joint path) and each arm's least distance from its joint limits.
"""

import numpy as np

from coopmanip.diagrams.results.log_metrics import per_cycle
from coopmanip.systems.kawasaki.redundancy import arm_lyapunov_parts, self_motion_distance


def joint_space_inertias(plant, q):
    """H(q) at every sample of q (N, n), from ``plant`` (the arm's own model)."""
    context = plant.CreateDefaultContext()
    H = np.empty((len(q), q.shape[1], q.shape[1]))
    for j, qj in enumerate(q):
        plant.SetPositions(context, qj)
        H[j] = plant.CalcMassMatrix(context)
    return H


def redundant_arms(scenario, built):
    """The names of the arms whose controllers run the redundant law."""
    return [arm.name for arm in scenario.arms
            if built.controllers[f"{arm.name}.controller"].self_motion() is not None]


def joint_space_arm_term(log, arm, built):
    """(s_q (N, n), H (N, n, n)) of a redundant arm: what K 35's arm term
    1/2 s^T M s becomes (``lyapunov.kawasaki_lyapunov`` takes them as s, M)."""
    n = built.model.arm_kinematics[arm].num_joints
    q = log[f"{arm}.state_estimated"][:, :n]
    return log[f"{arm}.controller.joint_residual"], joint_space_inertias(built.model.arm_kinds[arm].plant, q)


def null_space_lyapunov(log, scenario, built):
    """{arm: 1/2 s_n^T H s_n (N)} of the redundant arms: the self-motion part
    of V's arm term (module docstring)."""
    parts = {}
    for arm in redundant_arms(scenario, built):
        s_q, H = joint_space_arm_term(log, arm, built)
        kin = built.model.arm_kinematics[arm]
        q = log[f"{arm}.state_estimated"][:, :kin.num_joints]
        parts[arm] = np.array([arm_lyapunov_parts(H[j], kin.jacobian(q[j]), s_q[j])[1] for j in range(len(q))])
    return parts


def self_motion_drift(log, arm, built):
    """d(t) = |N(q) (q - q_bar)| (rad) of one arm at every sample."""
    kind = built.model.arm_kinds[arm]
    q = log[f"{arm}.state_estimated"][:, :kind.num_joints]
    nominal = kind.nominal_posture().nominal
    return np.array([self_motion_distance(kind.kinematics.jacobian(qj), qj, nominal) for qj in q])


def joint_margins(log, arm, built):
    """The distance (rad) of each joint from its nearer limit at every sample
    (N, n); negative past it, inf without limits."""
    kind = built.model.arm_kinds[arm]
    q = log[f"{arm}.state_estimated"][:, :kind.num_joints]
    lower, upper = kind.position_limits
    return np.minimum(q - lower, upper - q)


def change_per_cycle(t, d, *, period, cycles):
    """[max |d(t) - d(t - T)| over revolution k, k = 2, 3, ...] of a signal
    sampled uniformly: near 0 for a cyclic joint path, the drift otherwise.
    Only revolutions the samples cover whole."""
    if len(t) < 2:
        return []
    shift = round(float(period / (t[1] - t[0])))
    change = []
    for k in range(2, cycles + 1):
        i0, i1 = np.searchsorted(t, (k - 1) * period - 1e-9), np.searchsorted(t, k * period - 1e-9)
        if i1 > len(t) - 1:
            break
        change.append(float(np.max(np.abs(d[i0:i1] - d[i0 - shift:i1 - shift]))))
    return change


def self_motion_metrics(log, scenario, built, *, period, cycles):
    """The summary's ``self_motion`` entry: per redundant arm, the drift
    d(t) (its largest, its end, its largest per revolution), |q(kT) - q(0)|
    after each revolution k, max |d(t) - d(t - T)| over each revolution from
    the second, and the least joint margin with its joint."""
    t = log["time"]
    out = {}
    for arm in redundant_arms(scenario, built):
        kind = built.model.arm_kinds[arm]
        d = self_motion_drift(log, arm, built)
        q = log[f"{arm}.state_estimated"][:, :kind.num_joints]
        returns = []
        for k in range(1, cycles + 1):
            i = np.searchsorted(t, k * period - 1e-9)
            if i >= len(t):
                break
            returns.append(float(np.linalg.norm(q[i] - q[0])))
        change = change_per_cycle(t, d, period=period, cycles=cycles)
        margins = joint_margins(log, arm, built)
        j = int(np.argmin(margins.min(axis=0)))
        out[arm] = {
            "drift_max_rad": float(d.max()),
            "drift_end_rad": float(d[-1]),
            "drift_max_per_cycle_rad": per_cycle(t, d, period, cycles, reduce=np.max),
            "return_per_cycle_rad": returns,
            "drift_change_per_cycle_rad": change,
            "least_joint_margin_rad": float(margins[:, j].min()),
            "least_margin_joint": kind.joint_names[j],
        }
    return out
