"""Composite adaptation of the object parameters (systems/kawasaki/composite_adaptation.py,
docs/identification.md): the filtered Newton–Euler regressor against the
object's dynamics, the law's Lyapunov function along an ideal case, and the
law's estimate against a least-squares fit of logged spatial_kawasaki data."""

import numpy as np
import pytest

from coopmanip.diagrams.controllers.kawasaki.report import true_object_parameters
from coopmanip.diagrams.run.scenarios import load_scenario
from coopmanip.diagrams.run.simulate import run
from coopmanip.systems.common.desired_trajectory import SpatialCircleReference
from coopmanip.systems.common.rotations import hat
from coopmanip.systems.common.task_space import PLANAR, SPATIAL
from coopmanip.systems.kawasaki import composite_adaptation as ca
from coopmanip.systems.kawasaki.terms import object_adaptation_rate, object_reference_terms

G = 9.81
# spatial_kawasaki's box (2 kg, 0.2 x 0.3 x 0.2 m) and gains (its scenario file).
SIGMA_BOX = np.array([2.0, 0.3**2 + 0.2**2, 0.2**2 + 0.2**2, 0.2**2 + 0.3**2, 0.0, 0.0, 0.0])
SIGMA_BOX[1:4] *= 2.0 / 12.0
H = 1e-3
RHO, K_O = 100.0, np.array([100.0, 100.0, 100.0, 1.0, 1.0, 1.0])
GAMMA_O = np.array([0.5, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1])
# The experiment's filter and weights (docs/identification.md): lambda = 20 1/s;
# R = 0.5 on the force rows, 200 on the moment rows.
CUTOFF = 20.0
WEIGHT = np.array([0.5, 0.5, 0.5, 200.0, 200.0, 200.0])
UNEXCITED = [1, 2, 4]  # Ixx, Iyy, Ixy: a yaw about z leaves their columns zero


def rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def exp_so3(w):
    """exp(S(w)) by Rodrigues."""
    theta = np.linalg.norm(w)
    if theta < 1e-12:
        return np.eye(3) + hat(w)
    K = hat(w / theta)
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


# --- the regressors ---------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1])
def test_the_momentum_and_gravity_regressors_are_newton_euler(seed):
    """Y_p sigma = M_o r', Y_g sigma = g_o, and d/dt(Y_p sigma) + Y_g sigma is
    the task space's Y_o(R, w, r', r'') sigma (K 7 at r'_r = r') along a
    tumbling motion (central difference, h = 1e-5: error ~ h^2 |r'''|)."""
    rng = np.random.default_rng(seed)
    sigma = np.concatenate([[1.7], rng.uniform(0.01, 0.03, 3), rng.normal(0.0, 0.003, 3)])
    R0, w0, alpha = rotation(rng), rng.normal(size=3), rng.normal(size=3)
    v0, a = rng.normal(size=3), rng.normal(size=3)

    def motion(t):
        # omega(t) = w0 + alpha t in the world; R' = S(omega) R (integrated
        # to second order by the exponential of the mean rate).
        w = w0 + alpha * t
        R = exp_so3((w0 + 0.5 * alpha * t) * t) @ R0
        return R, np.concatenate([v0 + a * t, w])

    R, twist = motion(0.0)
    np.testing.assert_allclose(ca.momentum_regressor(SPATIAL, R, twist[3:], twist) @ sigma,
                               SPATIAL.object_mass_matrix(sigma, R) @ twist, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(ca.gravity_regressor(SPATIAL, R, twist[3:], G) @ sigma,
                               SPATIAL.object_gravity(sigma, G), rtol=1e-15)
    def momentum(t):
        R_t, twist_t = motion(t)
        return ca.momentum_regressor(SPATIAL, R_t, twist_t[3:], twist_t) @ sigma

    h = 1e-5
    newton_euler = (momentum(h) - momentum(-h)) / (2 * h) + ca.gravity_regressor(SPATIAL, R, twist[3:], G) @ sigma
    Y_o = SPATIAL.object_regressor(R, twist[3:], twist, np.concatenate([a, alpha]), G)
    # The exponential of the mean rate is R(t) to O(t^3), hence the 1e-8.
    np.testing.assert_allclose(newton_euler, Y_o @ sigma, rtol=0, atol=1e-8 * np.abs(Y_o @ sigma).max())
    # Planar: (m v_x, m v_z, I theta') and (0, m g, 0).
    np.testing.assert_allclose(ca.momentum_regressor(PLANAR, 0.3, 2.0, [1.0, -2.0, 2.0]) @ [0.05, 7.5e-6],
                               [0.05, -0.1, 1.5e-5], rtol=1e-15)
    np.testing.assert_allclose(ca.gravity_regressor(PLANAR, 0.3, 2.0, G) @ [0.05, 7.5e-6], [0.0, 0.05 * G, 0.0])


def test_the_measured_object_wrench_is_the_grasp_matrix_times_the_readings():
    rng = np.random.default_rng(3)
    R = rotation(rng)
    grasps = [np.array([0.0, -0.15, 0.0]), np.array([0.0, 0.15, 0.0]), np.array([0.0, 0.0, 0.1])]
    F = [rng.normal(size=6) for _ in grasps]
    W = SPATIAL.grasp_matrix([R @ p for p in grasps])
    np.testing.assert_allclose(ca.measured_object_wrench(SPATIAL, R, grasps, F), W @ np.concatenate(F), rtol=1e-14)


# --- the filter ---------------------------------------------------------------------


def test_the_regressor_and_the_wrench_pass_through_one_filter():
    """A momentum sequence and the wrench whose impulse over each step moved
    it (a discrete plant's reading): Y_f sigma = F_f on every tick from a
    start at rest, for any sigma (each filter is linear); from a mismatched
    start the difference eps decays by (1 - a) a tick, exp(-lambda t)."""
    rng = np.random.default_rng(5)
    a = ca.filter_coefficient(CUTOFF, H)
    assert a == pytest.approx(1.0 - np.exp(-CUTOFF * H), rel=1e-15)
    sigma = SIGMA_BOX + np.concatenate([[0.0], rng.normal(0.0, 0.003, 6)])
    state = ca.initial_filter_state(SPATIAL)
    R, twist = np.eye(3), np.zeros(6)
    p_prev = ca.momentum_regressor(SPATIAL, R, twist[3:], twist) @ sigma
    worst = 0.0
    for k in range(600):
        if k:
            twist = twist + H * rng.normal(0.0, 5.0, 6)
            R = exp_so3(H * twist[3:]) @ R
        Y_p = ca.momentum_regressor(SPATIAL, R, twist[3:], twist)
        Y_g = ca.gravity_regressor(SPATIAL, R, twist[3:], G)
        reading = (Y_p @ sigma - p_prev) / H + Y_g @ sigma
        p_prev = Y_p @ sigma
        data = ca.filter_step(state, Y_p, Y_g, reading, coefficient=a, period=H)
        worst = max(worst, np.abs(data.Y_f @ sigma - data.F_f).max() / np.abs(data.F_f).max())
        state = data.next_state
    assert worst < 1e-12
    # A start where the first reading is zero (a discrete plant's, before its
    # first step) with the object held against gravity.
    state = ca.initial_filter_state(SPATIAL)
    Y_g = ca.gravity_regressor(SPATIAL, np.eye(3), np.zeros(3), G)
    Y_p = np.zeros((6, 7))
    eps = []
    for k in range(50):
        data = ca.filter_step(state, Y_p, Y_g, Y_g @ sigma if k else np.zeros(6), coefficient=a, period=H)
        eps.append(data.F_f - data.Y_f @ sigma)
        state = data.next_state
    eps = np.array(eps)
    np.testing.assert_allclose(eps[1:], eps[:-1] * (1.0 - a), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(eps[0], -a * Y_g @ sigma, rtol=1e-12)
    # The state round-trips through its vector.
    again = ca.split_filter_state(SPATIAL, ca.filter_state_vector(state))
    for x, y in zip(again, state, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("cutoff, period", [(0.0, H), (-1.0, H), (20.0, 0.0), (np.inf, H), (np.nan, H)])
def test_a_filter_that_is_not_a_stable_low_pass_is_refused(cutoff, period):
    with pytest.raises(ValueError, match="cutoff > 0 and period > 0"):
        ca.filter_coefficient(cutoff, period)


def test_the_composite_rate_is_K15_plus_the_gradient_of_the_prediction_error():
    rng = np.random.default_rng(7)
    Y_o, s_o = rng.normal(size=(6, 7)), rng.normal(size=6)
    Y_f, F_f, sigma = rng.normal(size=(6, 7)), rng.normal(size=6), rng.normal(size=7)

    class Terms:
        pass

    terms = Terms()
    terms.Y_o, terms.s_o = Y_o, s_o
    np.testing.assert_allclose(ca.composite_rate(Y_o, s_o, Y_f, F_f, sigma, Gamma=GAMMA_O, weight=np.zeros(6)),
                               object_adaptation_rate(GAMMA_O, terms), rtol=1e-15)
    # The second term is -Gamma times the gradient of 1/2 |R^1/2 (Y_f sigma - F_f)|^2.
    def cost(x):
        return 0.5 * np.sum(WEIGHT * (Y_f @ x - F_f) ** 2)

    gradient = np.array([(cost(sigma + 1e-6 * e) - cost(sigma - 1e-6 * e)) / 2e-6 for e in np.eye(7)])
    only_prediction = ca.composite_rate(np.zeros((6, 7)), np.zeros(6), Y_f, F_f, sigma, Gamma=GAMMA_O,
                                        weight=WEIGHT)
    np.testing.assert_allclose(only_prediction, -GAMMA_O * gradient, rtol=1e-6)


# --- the Lyapunov function along an ideal case -------------------------------------


def ideal_object_run(*, weight, sign=1.0, duration=4.0, held=True, initial=None):
    """The 2 kg box moved along spatial_kawasaki's path by F_o^d itself (ideal
    arms: W F = F_o^d), its momentum integrated exactly (the reading of tick
    k + 1 is the wrench of step k), the composite law in its discrete form
    (``sign`` -1 flips its prediction term) from sigma^ = ``initial`` (None:
    zero). ``held``: the first reading holds the box against gravity (else
    zero, a discrete plant's). Returns {t, V (K 35's object part), eps,
    sigma_hat, D (the dissipation s_o^T K_o s_o + e_f^T R e_f), margin (the
    law's step margin)} per tick."""
    reference = SpatialCircleReference(start_position=(0.0, 0.0, 0.4), radius=0.05, period=4.0, revolutions=3)
    sigma, m = SIGMA_BOX, SIGMA_BOX[0]
    a = ca.filter_coefficient(CUTOFF, H)
    p, R, v = np.array([0.0, 0.0, 0.4]), np.eye(3), np.zeros(3)
    L = np.zeros(3)
    reading = SPATIAL.object_gravity(sigma, G) if held else np.zeros(6)
    sigma_hat = np.zeros(7) if initial is None else np.asarray(initial, dtype=float)
    filters = ca.initial_filter_state(SPATIAL)
    out = {"t": [], "V": [], "eps": [], "sigma_hat": [], "D": [], "margin": []}
    for k in range(round(duration / H)):
        omega = np.linalg.solve(R @ SPATIAL.inertia_tensor(sigma) @ R.T, L)
        twist = np.concatenate([v, omega])
        measured = SPATIAL.split_object_state(SPATIAL.object_state((p, R), twist))
        r_d, rd_d, rdd_d = reference(k * H)
        desired = SPATIAL.split_object_state(np.concatenate([r_d, rd_d]))
        terms = object_reference_terms(SPATIAL, measured, desired, rdd_d, sigma_hat, rho=RHO, K_o=K_O, gravity=G)
        data = ca.filter_step(filters, ca.momentum_regressor(SPATIAL, measured.R, omega, twist),
                              ca.gravity_regressor(SPATIAL, measured.R, omega, G), reading, coefficient=a, period=H)
        d_sigma = sigma_hat - sigma
        eps = data.F_f - data.Y_f @ sigma
        e_f = data.Y_f @ d_sigma
        out["t"].append(k * H)
        out["V"].append(0.5 * terms.s_o @ SPATIAL.object_mass_matrix(sigma, measured.R) @ terms.s_o
                        + 0.5 * np.sum(d_sigma**2 / GAMMA_O))
        out["eps"].append(eps)
        out["sigma_hat"].append(sigma_hat)
        out["D"].append(terms.s_o @ (K_O * terms.s_o) + e_f @ (weight * e_f))
        out["margin"].append(ca.prediction_step_margin(data.Y_f, Gamma=GAMMA_O, weight=weight, period=H))
        # K 15 plus (sign) the prediction term.
        tracking = ca.composite_rate(terms.Y_o, terms.s_o, data.Y_f, data.F_f, sigma_hat, Gamma=GAMMA_O,
                                     weight=np.zeros(6))
        prediction = ca.composite_rate(np.zeros((6, 7)), np.zeros(6), data.Y_f, data.F_f, sigma_hat,
                                       Gamma=GAMMA_O, weight=weight)
        sigma_hat = sigma_hat + H * (tracking + sign * prediction)
        filters = data.next_state
        # The box under F_o^d for one step: momentum exact, R by the exponential.
        F = terms.F_o_desired
        v = v + H * (F[:3] / m - np.array([0.0, 0.0, G]))
        p = p + H * v
        L = L + H * F[3:]
        R = exp_so3(H * omega) @ R
        reading = F
    return {key: np.array(value) for key, value in out.items()}


def sampled_growth(V, start):
    """(largest growth of V between ticks from ``start``, the growth sampling
    a non-increasing C^2 function explains, 1/2 max |h^2 V''|)."""
    V = V[start:]
    return np.max(np.diff(V)), 0.5 * np.max(np.abs(np.diff(V, 2)))


# The box falls for the first ticks (sigma^ = 0, F_o^d = -K_o s_o); V is
# judged from 50 ms on, as the closed-loop tests judge it.
START = 50


@pytest.fixture(scope="module")
def ideal_runs():
    return {
        "composite": ideal_object_run(weight=WEIGHT),
        "K 15": ideal_object_run(weight=np.zeros(6)),
        "flipped": ideal_object_run(weight=WEIGHT, sign=-1.0, duration=0.1),
        "zero first reading": ideal_object_run(weight=WEIGHT, held=False, initial=SIGMA_BOX, duration=1.0),
    }


def test_V_with_the_composite_term_does_not_grow_and_falls_by_its_dissipation(ideal_runs):
    """V of K 35 (the object's part: the arms are ideal) with the composite
    law: V' = -s_o^T K_o s_o - e_f^T R e_f (eps = 0 from a start at rest). V
    never grows by more than sampling explains, and it falls by h times the
    sum of that dissipation over the run to within 2 % (measured 0.9 %)."""
    run_ = ideal_runs["composite"]
    assert np.abs(run_["eps"]).max() < 1e-11
    growth, explained = sampled_growth(run_["V"], START)
    assert growth <= explained, (growth, explained)
    drop = run_["V"][START] - run_["V"][-1]
    assert drop == pytest.approx(H * run_["D"][START:-1].sum(), rel=0.02)
    # The composite term is what brings V down: K 15 alone ends 27 times higher.
    assert run_["V"][-1] < 0.1 * ideal_runs["K 15"]["V"][-1]


def test_the_flipped_prediction_term_makes_V_grow(ideal_runs):
    """+Gamma Y_f^T R (Y_f sigma^ - F_f): V grows 90 times faster than
    sampling explains within 0.1 s (and the run diverges soon after)."""
    growth, explained = sampled_growth(ideal_runs["flipped"]["V"], START)
    assert growth > 10 * explained


def test_the_filter_transient_is_what_the_filter_adds_to_V(ideal_runs):
    """The estimate starts at the truth and the box at rest, but the first
    reading is zero (a discrete plant's, before its first step): eps(0) =
    -a g_o decays as exp(-lambda t), and on the way it pulls sigma^ off the
    truth, so V of K 35 alone grows from zero (by up to 50 times what
    sampling explains a tick, measured); V + eps^T R eps / (4 lambda) does
    not grow."""
    run_ = ideal_runs["zero first reading"]
    eps_norm = np.linalg.norm(run_["eps"], axis=1)
    assert eps_norm[0] == pytest.approx(ca.filter_coefficient(CUTOFF, H) * SIGMA_BOX[0] * G, rel=1e-12)
    np.testing.assert_allclose(eps_norm[1:200], eps_norm[0] * np.exp(-CUTOFF * H * np.arange(1, 200)), rtol=1e-9)
    assert run_["V"][0] == 0.0
    growth, explained = sampled_growth(run_["V"], 1)
    assert growth > 10 * explained
    V_c = run_["V"] + ca.filter_transient_energy(run_["eps"], WEIGHT, CUTOFF)
    growth, explained = sampled_growth(V_c, 1)
    assert growth <= explained, (growth, explained)


def test_with_ideal_arms_the_composite_law_identifies_what_the_yaw_excites(ideal_runs):
    """One revolution: m and Izz within 0.1 % (the prediction term alone sees
    the box's dynamics), Ixz and Iyz within 1e-5 of zero, Ixx, Iyy, Ixy never
    moved; K 15 alone leaves Izz more than 20 % off (the paper's law is no
    identifier: the README's 47 % at 12 s)."""
    sigma_hat = ideal_runs["composite"]["sigma_hat"][-1]
    assert sigma_hat[0] == pytest.approx(SIGMA_BOX[0], rel=1e-3)
    assert sigma_hat[3] == pytest.approx(SIGMA_BOX[3], rel=1e-3)
    assert np.abs(sigma_hat[5:]).max() < 1e-5
    np.testing.assert_array_equal(ideal_runs["composite"]["sigma_hat"][:, UNEXCITED], 0.0)
    tracking_only = ideal_runs["K 15"]["sigma_hat"][-1]
    assert abs(tracking_only[3] / SIGMA_BOX[3] - 1.0) > 0.2


def test_the_explicit_euler_law_is_far_inside_its_step_limit(ideal_runs):
    """h lambda_max(Gamma^1/2 Y_f^T R Y_f Gamma^1/2) < 2 keeps the discrete law
    stable; along the revolution it stays below 0.1 (measured 0.040)."""
    margin = ideal_runs["composite"]["margin"]
    assert margin.max() < 0.1
    # Never far below the mass direction's h Gamma_m R_f g^2 (0.012).
    assert margin.max() > 0.5 * H * GAMMA_O[0] * WEIGHT[0] * G**2


# --- logged data of spatial_kawasaki ---------------------------------------------

LOGGED_S = 2.0  # half a revolution: the yaw rises to 0.2 rad and comes back
OBJECT_STATE = "object.state_estimated"


@pytest.fixture(scope="module")
def logged():
    """A 2 s spatial_kawasaki run (the shipped law), its filtered data
    recomputed from the logged states and readings (one log sample holds one
    tick's inputs)."""
    scenario = load_scenario(name="spatial_kawasaki",
                             text=[f"{{duration: {LOGGED_S}, visualization: {{record: false}}}}"])
    log, _, _ = run(scenario)
    grasps = [arm.grasp.position for arm in scenario.arms]
    a = ca.filter_coefficient(CUTOFF, H)
    state = ca.initial_filter_state(SPATIAL)
    Y_f, F_f, Y_o = [], [], []
    for k in range(len(log["time"])):
        motion = SPATIAL.split_object_state(log[OBJECT_STATE][k])
        data = ca.filter_step(
            state, ca.momentum_regressor(SPATIAL, motion.R, motion.omega, motion.twist),
            ca.gravity_regressor(SPATIAL, motion.R, motion.omega, G),
            ca.measured_object_wrench(SPATIAL, motion.R, grasps,
                                      [log[f"{arm.name}.wrench_measured"][k] for arm in scenario.arms]),
            coefficient=a, period=H)
        Y_f.append(data.Y_f)
        F_f.append(data.F_f)
        Y_o.append(SPATIAL.object_regressor(motion.R, motion.omega, log["object.reference_model.reference_velocity"][k],
                                            log["object.reference_model.reference_acceleration"][k], G))
        state = data.next_state
    return {"scenario": scenario, "log": log, "Y_f": np.array(Y_f), "F_f": np.array(F_f), "Y_o": np.array(Y_o),
            "sigma": true_object_parameters(scenario)}


# The filter's start (the first reading is zero) has decayed by exp(-2) here.
FIT_FROM = 100


@pytest.mark.slow
def test_the_logged_wrenches_are_the_filtered_newton_euler_model_of_the_box(logged):
    """eps = F_f - Y_f sigma_o on the run: below 1e-3 N (N m) once the
    start has decayed (measured 5.0e-4 N along y, the grasp axis, 2e-7 N
    along x and z), against wrenches of 10 N."""
    sigma = logged["sigma"]
    np.testing.assert_allclose(sigma, SIGMA_BOX, rtol=1e-12)
    eps = logged["F_f"] - logged["Y_f"] @ sigma
    assert np.abs(eps[500:]).max() < 1e-3


@pytest.mark.slow
def test_the_yaw_excites_m_Izz_Ixz_Iyz_and_leaves_Ixx_Iyy_Ixy(logged):
    """The singular values of the stacked filtered regressor (unit weights,
    per sample): the mass (9.7, g and the path), three of 0.72-0.73 whose
    directions span Izz, Ixz, Iyz, and three below 1e-4 (6e-5 measured)
    whose directions span Ixx, Iyy, Ixy (only the micro-radians of roll and
    pitch the arms leave turn them)."""
    excitation = ca.excitation(logged["Y_f"][FIT_FROM:], np.ones(6))
    s, V = excitation.singular_values, excitation.directions
    assert s[0] == pytest.approx(9.7, rel=0.02)
    assert np.all(s[1:4] > 0.7) and np.all(s[1:4] < 0.75)
    assert np.all(s[4:] < 1e-4)
    assert abs(V[0, 0]) > 1 - 1e-9
    # Each group's directions span its entries: the projector onto them.
    strong, weak = V[:, 1:4], V[:, 4:]
    np.testing.assert_allclose(strong @ strong.T, np.diag([0, 0, 0, 1, 0, 1, 1.0]), atol=1e-4)
    np.testing.assert_allclose(weak @ weak.T, np.diag([0, 1, 1, 0, 1, 0, 0.0]), atol=1e-4)


@pytest.mark.slow
def test_the_composite_estimate_on_logged_data_is_the_least_squares_fit(logged):
    """The least-squares fit of the filtered data (the excited directions;
    the rest at the prior 0) recovers the box: m and Izz within 0.01 %
    (measured 6.8e-5 and 2e-7). The composite law replayed over the same
    data: its prediction term alone ends within 0.1 % of that fit on m and
    Izz, the whole law (with K 15's term on the logged s_o, which carries
    the run's moment deficit) within 2 % on m (1.2 % measured: its tracking
    term pulls as it did in the run) and 0.1 % on Izz; Ixx, Iyy, Ixy stay at
    their prior."""
    Y_f, F_f, sigma = logged["Y_f"], logged["F_f"], logged["sigma"]
    fit = ca.least_squares_estimate(Y_f[FIT_FROM:], F_f[FIT_FROM:], WEIGHT, np.zeros(7), rcond=1e-3)
    assert fit[0] == pytest.approx(sigma[0], rel=1e-4)
    assert fit[3] == pytest.approx(sigma[3], rel=1e-4)
    assert np.abs(fit[5:]).max() < 1e-5
    # The weak directions (singular values below 1e-3 of the largest) are
    # left out, and they lie along Ixx, Iyy, Ixy to within 1e-4: the fit
    # leaves those entries at the prior to 1e-10 (2e-11 measured).
    assert np.abs(fit[UNEXCITED]).max() < 1e-10
    residual = logged["log"]["object.reference_model.residual"]
    estimates = {}
    for name, tracking in (("prediction", False), ("composite", True)):
        sigma_hat = np.zeros(7)
        for k in range(len(Y_f)):
            Y_o, s_o = (logged["Y_o"][k], residual[k]) if tracking else (np.zeros((6, 7)), np.zeros(6))
            sigma_hat = sigma_hat + H * ca.composite_rate(Y_o, s_o, Y_f[k], F_f[k], sigma_hat, Gamma=GAMMA_O,
                                                          weight=WEIGHT)
        estimates[name] = sigma_hat
    assert estimates["prediction"][[0, 3]] == pytest.approx(fit[[0, 3]], rel=1e-3)
    assert estimates["composite"][0] == pytest.approx(fit[0], rel=0.02)
    assert estimates["composite"][3] == pytest.approx(fit[3], rel=1e-3)
    for estimate in estimates.values():
        assert np.abs(estimate[UNEXCITED]).max() < 1e-6
