"""Composite adaptation of the object parameters (Slotine & Li, "Composite
adaptive control of robot manipulators", Automatica 25(4), 1989;
docs/identification.md).

    σ̂_o' = −Γ_o (Y_oᵀ s_o + Y_fᵀ R (Y_f σ̂_o − F_f))

The first term is K 15; the second, the project's, is the prediction error
of the object's own model on measured data: Y_f and F_f are the object
regressor and the measured object wrench W F (K 5, the wrist readings
through the grasp) passed through the same stable low-pass λ / (s + λ), and
R ≥ 0 (diagonal, m entries) weighs its rows. It changes the information
structure of K: the object layer then reads the measured wrenches, which the
paper's object layer does not.

No acceleration is measured. Newton–Euler at the centre of mass, in the world,
is a momentum balance (task_space.py's model at ṙ_r = ṙ, C_o the
Christoffel-consistent one):

    W F = M_o r̈ + C_o ṙ + g_o = d/dt (M_o(R) ṙ) + g_o = d/dt (Y_p σ_o) + Y_g σ_o

(linear momentum m v; angular momentum I_w ω, whose rate I_w ω̇ + ω × I_w ω
is Euler's equation; planar (m v_x, m v_z, I θ̇)), with the momentum
regressor Y_p(R, ṙ) σ_o = M_o(R) ṙ and the gravity regressor Y_g σ_o = g_o,
both the task space's ``object_regressor`` (of r̈_r = ṙ, ṙ_r = 0, g = 0; of
r̈_r = ṙ_r = 0). Filtering d/dt needs no derivative: λ/(s + λ) · s x =
λ (x − x_f) with x_f the filtered x. So, from velocities only,

    Y_f = λ (Y_p − Y_p,f) + Y_g,f,    F_f = (W F)_f.

Discrete at the control period h (``filter_step``), every filter
z_{k+1} = z_k + a (x_k − z_k), a = 1 − exp(−λ h) (λ h ≤ 1 keeps it within
1 %), and Y_f,k = (a / h)(Y_p,k − z_p,k) + z_g,k+1, F_f,k = z_F,k+1: then
Y_f,k σ = (1 − a) Y_f,k−1 σ + a (Y_p,k − Y_p,k−1) σ / h + a Y_g σ, the same
filter as F_f of the wrench whose impulse over the last step moved the
momentum from k − 1 to k (a discrete plant's reading at tick k is that
step's). The filters start at zero, the object at rest: then
ε = F_f − Y_f σ_o, the filter's transient, is zero; otherwise ε' = −λ ε.

Lyapunov function. With ε, e_f = Y_f Δσ_o (Δσ_o = σ̂_o − σ_o) and V of K 35,

    V_c = V + εᵀ R ε / (4 λ),
    V̇_c = −s_oᵀ K_o s_o − Σ (s_iᵀ K_i s_i + ΔF_iᵀ Ω_i ΔF_i) − e_fᵀ R e_f + e_fᵀ R ε − εᵀ R ε / 2
        ≤ −s_oᵀ K_o s_o − Σ (s_iᵀ K_i s_i + ΔF_iᵀ Ω_i ΔF_i) − e_fᵀ R e_f / 2 ≤ 0

(K 36 plus the prediction term −Δσ_oᵀ Y_fᵀ R (Y_f Δσ_o − ε); Young's
inequality on the cross term). With ε = 0 (a start at rest) V_c = V and
V̇ gains −e_fᵀ R e_f exactly. The explicit-Euler law needs
h λ_max(Γ_o^½ Y_fᵀ R Y_f Γ_o^½) < 2 (``prediction_step_margin``).

What the data can identify: the singular values and directions of the
stacked filtered regressor (``excitation``); the law moves σ̂_o only in the
row space of the Y_f it has seen (an entry whose column stays zero stays at
its prior), where it approaches the least-squares fit of the same filtered
data (``least_squares_estimate``).
"""

import dataclasses as dc
from typing import NamedTuple

import numpy as np

from coopmanip.systems.common.object_model import STANDARD_GRAVITY


class FilterState(NamedTuple):
    """The three filters of one object layer: z_p (m × p) of Y_p, z_g (m × p)
    of Y_g, z_F (m) of W F."""

    momentum: np.ndarray
    gravity: np.ndarray
    wrench: np.ndarray


class FilteredData(NamedTuple):
    """One tick's filtered regressor and wrench, and the filters' next state."""

    Y_f: np.ndarray
    F_f: np.ndarray
    next_state: FilterState


def filter_coefficient(cutoff, period):
    """a = 1 − exp(−λ h): the exact step of λ/(s + λ) for an input held over h.

    Raises:
        ValueError: λ or h is not a positive number.
    """
    cutoff, period = float(cutoff), float(period)
    if not (cutoff > 0.0 and period > 0.0 and np.isfinite(cutoff * period)):
        raise ValueError(f"the filter needs cutoff > 0 and period > 0, not {cutoff!r} and {period!r}")
    return -np.expm1(-cutoff * period)


def initial_filter_state(task_space):
    """The filters at rest (zero), for the object at rest at the start."""
    m, p = task_space.m, task_space.sigma_o_size
    return FilterState(np.zeros((m, p)), np.zeros((m, p)), np.zeros(m))


def filter_state_vector(state):
    """The filters as one vector (z_p, z_g row by row, then z_F): a Drake state."""
    return np.concatenate([state.momentum.ravel(), state.gravity.ravel(), state.wrench])


def split_filter_state(task_space, x):
    """The FilterState of ``filter_state_vector``'s layout."""
    m, p = task_space.m, task_space.sigma_o_size
    x = np.asarray(x, dtype=float)
    if x.shape != (2 * m * p + m,):
        raise ValueError(f"{task_space}: a filter state has {2 * m * p + m} entries, not shape {x.shape}")
    return FilterState(x[: m * p].reshape(m, p), x[m * p: 2 * m * p].reshape(m, p), x[2 * m * p:])


def momentum_regressor(task_space, R, omega, twist):
    """Y_p with Y_p σ_o = M_o(R) ṙ: planar (m v_x, m v_z, I θ̇), spatial (m v, I_w ω)."""
    m = task_space.m
    return task_space.object_regressor(R, omega, np.zeros(m), twist, gravity=0.0)


def gravity_regressor(task_space, R, omega, gravity=STANDARD_GRAVITY):
    """Y_g with Y_g σ_o = g_o, the force the arms supply against gravity."""
    m = task_space.m
    return task_space.object_regressor(R, omega, np.zeros(m), np.zeros(m), gravity=gravity)


def measured_object_wrench(task_space, R, grasp_points, wrenches):
    """W F = Σ W_i(R p_oci^O) F_i (K 4–5): the wrench the arms apply to the
    object, about its centre, from their wrist readings F_i."""
    total = np.zeros(task_space.m)
    for p_object, F in zip(grasp_points, wrenches, strict=True):
        total += task_space.grasp_block(task_space.grasp_vector(R, p_object)) @ np.asarray(F, dtype=float)
    return total


def filter_step(state, Y_p, Y_g, wrench, *, coefficient, period):
    """One tick of the filters (module docstring): returns FilteredData.

    Args:
        state: FilterState before the tick.
        Y_p, Y_g: this tick's momentum and gravity regressors (m × p).
        wrench: this tick's measured W F (m).
        coefficient: a of ``filter_coefficient``.
        period: h (s).
    """
    a = float(coefficient)
    z_g = state.gravity + a * (Y_g - state.gravity)
    z_F = state.wrench + a * (np.asarray(wrench, dtype=float) - state.wrench)
    Y_f = (a / period) * (Y_p - state.momentum) + z_g
    next_state = FilterState(state.momentum + a * (Y_p - state.momentum), z_g, z_F)
    return FilteredData(Y_f=Y_f, F_f=z_F, next_state=next_state)


def prediction_error(Y_f, F_f, sigma_hat):
    """Y_f σ̂_o − F_f: what the estimate predicts of the filtered wrench, less
    what was measured (e_f − ε of the module docstring)."""
    return Y_f @ np.asarray(sigma_hat, dtype=float) - F_f


def composite_rate(Y_o, s_o, Y_f, F_f, sigma_hat, *, Gamma, weight):
    """σ̂_o' = −Γ_o (Y_oᵀ s_o + Y_fᵀ R (Y_f σ̂_o − F_f)).

    Args:
        Y_o, s_o: K 14's regressor and K 16's residual at this tick.
        Y_f, F_f: ``filter_step``'s filtered regressor and wrench.
        Gamma: diagonal of Γ_o (p).
        weight: diagonal of R (m), ≥ 0; zeros give K 15.
    """
    weight = np.asarray(weight, dtype=float)
    return -np.asarray(Gamma, dtype=float) * (
        Y_o.T @ s_o + Y_f.T @ (weight * prediction_error(Y_f, F_f, sigma_hat)))


def filter_transient_energy(epsilon, weight, cutoff):
    """εᵀ R ε / (4 λ) per sample, ε (N, m): what the filter adds to V of K 35."""
    epsilon = np.atleast_2d(epsilon)
    return np.sum(epsilon**2 * np.asarray(weight, dtype=float), axis=1) / (4.0 * float(cutoff))


def prediction_step_margin(Y_f, *, Gamma, weight, period):
    """h λ_max(Γ^½ Y_fᵀ R Y_f Γ^½): the explicit-Euler law is stable below 2."""
    g = np.sqrt(np.asarray(Gamma, dtype=float))
    A = (g[:, None] * Y_f.T) * np.asarray(weight, dtype=float) @ (Y_f * g)
    return float(period) * float(np.linalg.eigvalsh(A)[-1])


class Excitation(NamedTuple):
    """Singular values s (descending) of the stacked R^½ Y_f / √N and their
    directions in σ_o (columns of ``directions``, unit vectors)."""

    singular_values: np.ndarray
    directions: np.ndarray


def _stack(Y_fs, weight):
    Y_fs = np.asarray(Y_fs, dtype=float)
    r = np.sqrt(np.asarray(weight, dtype=float))
    return (Y_fs * r[None, :, None]).reshape(-1, Y_fs.shape[2]), r


def excitation(Y_fs, weight):
    """The Excitation of filtered regressors Y_fs (N, m, p) weighted by R."""
    A, _ = _stack(Y_fs, weight)
    _, s, Vt = np.linalg.svd(A / np.sqrt(len(Y_fs)), full_matrices=False)
    return Excitation(singular_values=s, directions=Vt.T)


def least_squares_estimate(Y_fs, F_fs, weight, prior, *, rcond):
    """argmin Σ_k ‖R^½ (Y_f,k σ − F_f,k)‖², nearest to ``prior`` where the
    data do not decide it: the prior plus the pseudo-inverse solution for the
    rest, directions whose singular value is below ``rcond`` times the
    largest left out."""
    A, r = _stack(Y_fs, weight)
    b = (np.asarray(F_fs, dtype=float) * r[None, :]).ravel()
    prior = np.asarray(prior, dtype=float)
    return prior + np.linalg.pinv(A, rcond=rcond) @ (b - A @ prior)


@dc.dataclass(frozen=True)
class CompositeLaw:
    """The composite term of one object layer: the filter's cutoff λ (1/s),
    the weights R (m, ≥ 0), and the arms whose wrist readings it reads (names,
    in the order of its input ports, and their grasp points p_oci^O).

    Raises:
        ValueError: λ is not positive, R has a negative entry, or the names and
            grasp points differ in number.
    """

    cutoff: float
    weight: tuple
    arm_names: tuple
    grasp_points: tuple

    def __post_init__(self):
        object.__setattr__(self, "cutoff", float(self.cutoff))
        object.__setattr__(self, "weight", tuple(float(w) for w in self.weight))
        object.__setattr__(self, "arm_names", tuple(self.arm_names))
        object.__setattr__(self, "grasp_points", tuple(tuple(float(c) for c in p) for p in self.grasp_points))
        if not (self.cutoff > 0.0 and np.isfinite(self.cutoff)) or any(not (w >= 0.0) for w in self.weight):
            raise ValueError(f"a composite law needs cutoff > 0 and weights >= 0, not {self.cutoff}, {self.weight}")
        if len(self.arm_names) != len(self.grasp_points):
            raise ValueError(f"{len(self.arm_names)} arm names for {len(self.grasp_points)} grasp points")


def composite_increment(law, task_space, motion, wrenches, filters, Y_o, s_o, sigma_hat, *, Gamma, period,
                        gravity=STANDARD_GRAVITY):
    """One tick of the composite law for an object layer: (the increment of
    σ̂_o, the filters' next FilterState).

    The increment is h σ̂_o' of ``composite_rate``. A wrist reading that is
    not a number is no reading: that tick the law is K 15 alone and the
    filters hold (no state takes it in, as the arms' own rule).

    Args:
        law: CompositeLaw.  task_space: PLANAR or SPATIAL.
        motion: the object's ObjectMotion (the layer's object state).
        wrenches: every arm's wrist reading F_i, in ``law.arm_names`` order.
        filters: the FilterState before the tick.
        Y_o, s_o: K 14's regressor and K 16's residual.
        sigma_hat: σ̂_o.  Gamma: diagonal of Γ_o.  period: h.
    """
    wrenches = [np.asarray(F, dtype=float) for F in wrenches]
    if not all(np.all(np.isfinite(F)) for F in wrenches):
        return -period * np.asarray(Gamma, dtype=float) * (Y_o.T @ s_o), filters
    data = filter_step(
        filters, momentum_regressor(task_space, motion.R, motion.omega, motion.twist),
        gravity_regressor(task_space, motion.R, motion.omega, gravity),
        measured_object_wrench(task_space, motion.R, law.grasp_points, wrenches),
        coefficient=filter_coefficient(law.cutoff, period), period=period)
    rate = composite_rate(Y_o, s_o, data.Y_f, data.F_f, sigma_hat, Gamma=Gamma, weight=law.weight)
    return period * rate, data.next_state


def filtered_samples(task_space, object_states, wrenches, grasp_points, *, cutoff, period, gravity=STANDARD_GRAVITY):
    """(Y_f (N, m, p), F_f (N, m)) of logged samples: the object states (N,
    state size) and each arm's readings (a list of (N, m)), the filters run
    from rest over them as the law runs them (a log sample is one tick's
    inputs). What a report needs for ε = F_f − Y_f σ_o (V_c) and the fit."""
    a = filter_coefficient(cutoff, period)
    state = initial_filter_state(task_space)
    Y_fs, F_fs = [], []
    for k, x in enumerate(np.asarray(object_states, dtype=float)):
        motion = task_space.split_object_state(x)
        readings = [np.asarray(W[k], dtype=float) for W in wrenches]
        if all(np.all(np.isfinite(F)) for F in readings):
            data = filter_step(state, momentum_regressor(task_space, motion.R, motion.omega, motion.twist),
                               gravity_regressor(task_space, motion.R, motion.omega, gravity),
                               measured_object_wrench(task_space, motion.R, grasp_points, readings),
                               coefficient=a, period=period)
            state = data.next_state
            Y_fs.append(data.Y_f)
            F_fs.append(data.F_f)
        else:
            Y_fs.append(np.full_like(state.momentum, np.nan))
            F_fs.append(np.full_like(state.wrench, np.nan))
    return np.array(Y_fs), np.array(F_fs)
