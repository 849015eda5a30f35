"""V of Theorem 1 (K 35): a hand computation, and the properties the proof
uses (positive definite, zero only at the equilibrium, frame independent)."""

import math

import numpy as np
import pytest

from coopmanip.systems.common.task_space import PLANAR
from coopmanip.systems.kawasaki.lyapunov import kawasaki_lyapunov, quadratic

M_O = PLANAR.object_mass_matrix([0.05, 7.5e-6])
GAMMA_O = np.array([0.01, 0.001])


def one_arm(s, M, dsigma, Gamma, eta, Psi):
    return {
        "s": np.asarray(s, dtype=float), "M": np.asarray(M, dtype=float),
        "dsigma": None if dsigma is None else np.asarray(dsigma, dtype=float), "Gamma": Gamma,
        "eta": None if eta is None else np.asarray(eta, dtype=float), "Psi": np.asarray(Psi, dtype=float),
    }


def test_by_hand():
    s_o = np.array([[0.1, -0.2, 0.3], [0.0, 0.0, 0.0]])
    dsigma_o = np.array([[0.01, -1e-5], [0.0, 0.0]])
    M = np.array([[[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 0.1]]] * 2)
    arm = one_arm(s=[[1.0, 0.0, -1.0], [0, 0, 0]], M=M, dsigma=[[0.1, 0.2], [0, 0]], Gamma=0.5,
                  eta=[[0.1, 0.2, 0.3], [0, 0, 0]], Psi=[1.0, 2.0, 3.0])
    V = kawasaki_lyapunov(s_o=s_o, M_o=M_O, dsigma_o=dsigma_o, Gamma_o=GAMMA_O, arms=[arm])
    # s_o^T M_o s_o = 0.05 (0.01 + 0.04) + 7.5e-6 * 0.09 = 0.002500675
    # ds_o^T Gamma_o^-1 ds_o = 1e-4 / 0.01 + 1e-10 / 1e-3 = 0.0100001
    # s^T M s = 2 + 0.1 = 2.1 (the 0.5 couples x and z; s_z = 0)
    # ds^T Gamma^-1 ds = (0.01 + 0.04) / 0.5 = 0.1
    # eta^T Psi eta = 0.01 + 0.08 + 0.27 = 0.36
    expected = 0.5 * (0.002500675 + 0.0100001 + 2.1 + 0.1 + 0.36)
    np.testing.assert_allclose(V, [expected, 0.0], rtol=1e-14, atol=0)
    # The cross term enters twice (M symmetric): with s_z = 1 too,
    # s^T M s = 2 + 2 * 0.5 + 1 + 0.1 = 4.1.
    arm["s"] = np.array([[1.0, 1.0, -1.0], [0, 0, 0]])
    V = kawasaki_lyapunov(s_o=s_o, M_o=M_O, dsigma_o=dsigma_o, Gamma_o=GAMMA_O, arms=[arm])
    assert V[0] == pytest.approx(expected + 0.5 * 2.0, rel=1e-14)


def random_terms(rng, N=20, arms=2, p=17):
    def spd():
        A = rng.normal(size=(N, 3, 3))
        return A @ A.transpose(0, 2, 1) + 0.1 * np.eye(3)

    return {
        "s_o": rng.normal(size=(N, 3)), "M_o": M_O, "dsigma_o": rng.normal(size=(N, 2)), "Gamma_o": GAMMA_O,
        "arms": [one_arm(rng.normal(size=(N, 3)), spd(), rng.normal(size=(N, p)), 1e-3,
                         rng.normal(size=(N, 3)), [1.0, 1.0, 10.0]) for _ in range(arms)],
    }


def scaled(terms, factor):
    out = dict(terms, s_o=factor * terms["s_o"], dsigma_o=factor * terms["dsigma_o"])
    out["arms"] = [dict(a, s=factor * a["s"], dsigma=factor * a["dsigma"], eta=factor * a["eta"])
                   for a in terms["arms"]]
    return out


def test_positive_definite_and_quadratic():
    rng = np.random.default_rng(0)
    terms = random_terms(rng)
    V = kawasaki_lyapunov(**terms)
    assert V.shape == (20,) and np.all(V > 0)
    np.testing.assert_allclose(kawasaki_lyapunov(**scaled(terms, 0.0)), 0.0, atol=0)
    np.testing.assert_allclose(kawasaki_lyapunov(**scaled(terms, -3.0)), 9.0 * V, rtol=1e-13)
    # Any single term away from zero makes V positive: no error hides.
    zero = scaled(terms, 0.0)
    for path in ["s_o", "dsigma_o"]:
        one = dict(zero, **{path: terms[path]})
        assert np.all(kawasaki_lyapunov(**one) > 0), path
    for key in ["s", "dsigma", "eta"]:
        one = dict(zero, arms=[dict(zero["arms"][0], **{key: terms["arms"][0][key]}), zero["arms"][1]])
        assert np.all(kawasaki_lyapunov(**one) > 0), key


def test_sums_over_arms_in_any_order_and_drops_what_is_not_adapted():
    rng = np.random.default_rng(1)
    terms = random_terms(rng)
    V = kawasaki_lyapunov(**terms)
    swapped = kawasaki_lyapunov(**dict(terms, arms=terms["arms"][::-1]))
    np.testing.assert_allclose(swapped, V, rtol=1e-14)
    object_only = kawasaki_lyapunov(**dict(terms, arms=[]))
    each = [kawasaki_lyapunov(**dict(terms, arms=[a])) - object_only for a in terms["arms"]]
    np.testing.assert_allclose(object_only + sum(each), V, rtol=1e-12)
    # K 39, K 41: a term that is not adapted is absent, as if zero.
    known = dict(terms, dsigma_o=None, arms=[dict(a, dsigma=None, eta=None) for a in terms["arms"]])
    zeroed = dict(terms, dsigma_o=0 * terms["dsigma_o"],
                  arms=[dict(a, dsigma=0 * a["dsigma"], eta=0 * a["eta"]) for a in terms["arms"]])
    np.testing.assert_allclose(kawasaki_lyapunov(**known), kawasaki_lyapunov(**zeroed), rtol=1e-14)
    assert np.all(kawasaki_lyapunov(**known) < V)


def test_independent_of_the_task_frame_orientation():
    """A rotation of the task frame about -y turns every residual, s -> R s,
    and every inertia, M -> R M R^T (M_o = diag(m, m, I) is unchanged): the
    kinetic-energy-like terms, and so V, are the same."""
    rng = np.random.default_rng(2)
    terms = random_terms(rng)
    theta = 0.7
    c, s = math.cos(theta), math.sin(theta)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(R @ M_O @ R.T, M_O, atol=1e-16)  # rounding of 0.05 cos sin
    turned = dict(terms, s_o=terms["s_o"] @ R.T,
                  arms=[dict(a, s=a["s"] @ R.T, M=R @ a["M"] @ R.T) for a in terms["arms"]])
    np.testing.assert_allclose(kawasaki_lyapunov(**turned), kawasaki_lyapunov(**terms), rtol=1e-12)


def test_quadratic_per_sample():
    x = np.array([[1.0, 2.0], [3.0, -1.0]])
    M = np.array([[2.0, 1.0], [1.0, 3.0]])
    # 2 + 2 * 1 * 2 + 3 * 4 = 18 and 18 - 6 + 3 = 15.
    np.testing.assert_allclose(quadratic(x, M), [18.0, 15.0])
    np.testing.assert_allclose(quadratic(x, np.stack([M, 2 * M])), [18.0, 30.0])
