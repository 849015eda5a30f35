"""The squeeze rule of a friction grasp (systems/kawasaki/squeeze.py) against hand calculations."""

import math

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix

from coopmanip.systems.common.friction_cone import RectanglePad, utilization
from coopmanip.systems.common.grasp import distribute_wrench
from coopmanip.systems.common.task_space import PLANAR, SPATIAL
from coopmanip.systems.kawasaki.squeeze import SqueezeRule, smallest_squeeze

G = 9.81
MASS = 2.0
MU = 0.5
MARGIN = 0.8
# The spatial reference scenario's grasp: pads on the -y and +y faces of the
# 0.2 x 0.3 x 0.2 m box, their z axes (inward normals) along +y and -y.
POINTS = [np.array([0.0, -0.15, 0.0]), np.array([0.0, 0.15, 0.0])]
R_OP = [RollPitchYaw(np.pi / 2, 0.0, np.pi).ToRotationMatrix().matrix(),
        RollPitchYaw(np.pi / 2, 0.0, 0.0).ToRotationMatrix().matrix()]
PAD = RectanglePad(0.04, 0.04)
MU_T = PAD.torsional_coefficient(MU)


def rule(**overrides):
    options = {"mu": MU, "mu_t": MU_T, "margin": MARGIN, "floor": 0.0, "pad": PAD, "task_space": SPATIAL}
    options.update(overrides)
    return SqueezeRule(POINTS, R_OP, **options)


def test_pad_normals_face_each_other():
    np.testing.assert_allclose(R_OP[0][:, 2], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(R_OP[1][:, 2], [0, -1, 0], atol=1e-15)


def test_static_hold_by_hand():
    # W+ gives each pad half the weight, tangential to its face, and no
    # normal force: lambda = (m g / 2) / (c mu) = 9.81 / 0.4 = 24.525 N.
    F_o = np.array([0, 0, MASS * G, 0, 0, 0])
    bound, f_int, shares = rule()(np.eye(3), F_o)
    assert bound.squeeze == pytest.approx(MASS * G / 2 / (MARGIN * MU), rel=1e-12)
    assert bound.tangential == pytest.approx(bound.squeeze, rel=1e-12)
    assert bound.torsional == pytest.approx(0.0, abs=1e-9) and bound.tilt == pytest.approx(0.0, abs=1e-9)
    assert bound.limiting_pad in (0, 1)
    np.testing.assert_allclose(shares, [[0, 0, MASS * G / 2, 0, 0, 0]] * 2, atol=1e-12)
    lam = bound.squeeze
    np.testing.assert_allclose(f_int, [0, lam, 0, 0, 0, 0, 0, -lam, 0, 0, 0, 0], atol=1e-12)
    # With K 17's F^d the pads sit exactly at the margin.
    F_d = distribute_wrench(SPATIAL.grasp_matrix(POINTS), F_o, f_int)
    for i in range(2):
        u = utilization(F_d[i, :3], F_d[i, 3:], R_OP[i], mu=MU, mu_t=MU_T, pad=PAD)
        assert u.tangential == pytest.approx(MARGIN, rel=1e-12)


def test_floor_and_margin():
    F_o = np.array([0, 0, MASS * G, 0, 0, 0])
    bound = rule(floor=30.0)(np.eye(3), F_o)[0]
    assert bound.squeeze == 30.0 and bound.limiting_pad == -1
    # c = 1 is the cone itself: m g / (2 mu) = 19.62 N.
    assert rule(margin=1.0)(np.eye(3), F_o)[0].squeeze == pytest.approx(MASS * G / (2 * MU), rel=1e-12)
    with pytest.raises(ValueError, match="margin"):
        rule(margin=1.2)
    with pytest.raises(ValueError, match="floor"):
        rule(floor=-1.0)


def test_push_along_the_grasp_axis_by_hand():
    # F_y = 6 N along +y: pad A (normal +y) gets +3 N of normal force, pad B
    # (normal -y) -3 N, which the squeeze must cover: lambda = 24.525 + 3.
    F_o = np.array([0, 6.0, MASS * G, 0, 0, 0])
    bound = rule()(np.eye(3), F_o)[0]
    assert bound.squeeze == pytest.approx(MASS * G / 2 / (MARGIN * MU) + 3.0, rel=1e-12)
    assert bound.limiting_pad == 1


def test_torsion_about_the_grasp_axis_by_hand():
    # A moment M_y about the grasp axis: W+ gives each pad M_y / 2 about its
    # normal (forces at +-y have no lever about y), so the torsional bound is
    # (M_y / 2) / (c mu_t), mu_t = 0.5 * 0.3826 * 0.08 m: 61.259 N.
    M_y = 1.5
    F_o = np.array([0, 0, MASS * G, 0, M_y, 0])
    separate = rule(limit="separate")(np.eye(3), F_o)[0]
    assert MU_T == pytest.approx(0.5 * 0.382598 * 0.08, rel=1e-5)
    assert separate.torsional == pytest.approx(M_y / 2 / (MARGIN * MU_T), rel=1e-12)
    assert separate.squeeze == pytest.approx(max(separate.torsional, MASS * G / 2 / (MARGIN * MU)), rel=1e-12)
    assert separate.squeeze == pytest.approx(61.259, abs=0.001)
    assert separate.combined == -math.inf
    # The ellipse: c N = hypot((m g / 2) / mu, (M_y / 2) / mu_t) = hypot(19.62, 49.007) = 52.789.
    ellipse = rule()(np.eye(3), F_o)[0]
    by_hand = math.hypot(MASS * G / 2 / MU, M_y / 2 / MU_T) / MARGIN
    assert ellipse.combined == pytest.approx(by_hand, rel=1e-12)
    assert ellipse.squeeze == pytest.approx(65.986, abs=0.001)


def test_equal_loads_ask_root_two_of_the_ellipse():
    # Tangential and torsional shares that ask for the same squeeze one at a
    # time ask for sqrt(2) times it together.
    M_y = 2 * MASS * G / 2 * MU_T / MU
    bound = rule()(np.eye(3), np.array([0, 0, MASS * G, 0, M_y, 0]))[0]
    assert bound.tangential == pytest.approx(bound.torsional, rel=1e-12)
    assert bound.squeeze == pytest.approx(math.sqrt(2) * bound.tangential, rel=1e-12)


def test_tilt_bound_by_hand():
    # Shares given directly: pad A's moment (0, 0, 0.8) N m, across its
    # normal +y; the centre of pressure (n x tau) / N = (0.8, 0, 0) / N must
    # stay within c * 0.04 m: N >= 0.8 / (0.8 * 0.04) = 25 N.
    shares = np.array([[0, 0, 0, 0, 0, 0.8], [0, 0, 0, 0, 0, 0]], dtype=float)
    bound = smallest_squeeze(shares, R_OP, mu=MU, mu_t=MU_T, margin=MARGIN, floor=1.0, pad=PAD)
    assert bound.tilt == pytest.approx(25.0, rel=1e-12)
    assert bound.squeeze == pytest.approx(25.0, rel=1e-12) and bound.limiting_pad == 0
    # Without a pad shape the tilt is not checked.
    no_pad = smallest_squeeze(shares, R_OP, mu=MU, mu_t=MU_T, margin=MARGIN, floor=1.0)
    assert no_pad.tilt == -math.inf and no_pad.squeeze == 1.0
    with pytest.raises(ValueError, match="limit"):
        smallest_squeeze(shares, R_OP, mu=MU, mu_t=MU_T, margin=MARGIN, floor=1.0, limit="box")


@pytest.mark.parametrize("tau_n", [0.0, 0.3, 2.0])
def test_torsional_search_against_closed_forms(tau_n):
    shares = np.array([[0, 0, 0, 0, tau_n, 0], [0, 0, 0, 0, -tau_n, 0]], dtype=float)
    common = {"mu": MU, "margin": MARGIN, "floor": 0.0}
    # A constant mu_t passed as a function: the search finds the closed forms.
    closed = smallest_squeeze(shares, R_OP, mu_t=MU_T, **common)
    searched = smallest_squeeze(shares, R_OP, mu_t=lambda N: MU_T, **common)
    assert searched.torsional == pytest.approx(closed.torsional, rel=1e-9, abs=1e-11)
    assert searched.combined == pytest.approx(closed.combined, rel=1e-9, abs=1e-11)
    # A patch growing as Hertz's, mu_t = kappa N^(1/3): c kappa N^(4/3) = |tau|
    # (no tangential share, so the ellipse is the torsional condition).
    kappa = 0.004
    hertz = smallest_squeeze(shares, R_OP, mu_t=lambda N: kappa * N ** (1 / 3), **common)
    assert hertz.torsional == pytest.approx((tau_n / (MARGIN * kappa)) ** 0.75, rel=1e-9, abs=1e-11)
    assert hertz.combined == pytest.approx(hertz.torsional, rel=1e-9, abs=1e-11)


def test_combined_search_with_a_tangential_share():
    # Weight share 9.81 N tangential and tau_n = 0.5 N m, mu_t = kappa N^(1/3):
    # the search's N meets c N = hypot(9.81 / mu, 0.5 / (kappa N^(1/3))) to its tolerance.
    kappa = 0.004
    shares = np.array([[0, 0, 9.81, 0, 0.5, 0], [0, 0, 9.81, 0, -0.5, 0]])
    bound = smallest_squeeze(shares, R_OP, mu=MU, mu_t=lambda N: kappa * N ** (1 / 3), margin=MARGIN,
                             floor=0.0)
    N = bound.combined
    assert MARGIN * N == pytest.approx(math.hypot(9.81 / MU, 0.5 / (kappa * N ** (1 / 3))), rel=1e-9)
    assert N > max(bound.tangential, bound.torsional)


def test_rotated_object():
    # The rule turns with the object: the same hold, box yawed and pitched,
    # F_o^d the weight: each pad's share has a normal part now.
    R = RollPitchYaw(0.0, 0.3, 0.7).ToRotationMatrix().matrix()
    F_o = np.array([0, 0, MASS * G, 0, 0, 0])
    bound, f_int, shares = rule(pad=None)(R, F_o)
    n = [R @ R_OP[i][:, 2] for i in range(2)]
    by_hand = max((np.linalg.norm(shares[i, :3] - (shares[i, :3] @ n[i]) * n[i]) / (MARGIN * MU)
                   - shares[i, :3] @ n[i]) for i in range(2))
    assert bound.squeeze == pytest.approx(by_hand, rel=1e-12)
    np.testing.assert_allclose(f_int[:3], bound.squeeze * n[0], atol=1e-12)
    np.testing.assert_allclose(f_int[6:9], bound.squeeze * n[1], atol=1e-12)


def test_planar_weight_by_hand():
    # The planar block held on its -x and +x faces, turned by theta: pad 1's
    # normal is (cos, sin) in (x, z); W+ gives each pad (0, m g / 2, 0), so
    # N_1 = (m g / 2) sin theta, N_2 = -(m g / 2) sin theta, tangential
    # (m g / 2) cos theta: lambda = (m g / 2)(cos theta / (c mu) + |sin theta|).
    theta, m = 0.25, 0.05
    R_pads = [RotationMatrix.MakeYRotation(s * np.pi / 2).matrix() for s in (1, -1)]
    planar = SqueezeRule([[-0.022, 0.0], [0.022, 0.0]], R_pads, mu=MU, mu_t=1e-3, margin=MARGIN, floor=0.0,
                         task_space=PLANAR)
    bound, f_int, _ = planar(theta, np.array([0.0, m * G, 0.0]))
    half = m * G / 2
    c, s = math.cos(theta), math.sin(theta)
    assert bound.squeeze == pytest.approx(half * (c / (MARGIN * MU) + abs(s)), rel=1e-12)
    np.testing.assert_allclose(f_int, bound.squeeze * np.array([c, s, 0, -c, -s, 0]), atol=1e-12)
    # No torsion in the plane: the torsional bound is N_2 >= 0 alone.
    assert bound.torsional == pytest.approx(half * abs(math.sin(theta)), rel=1e-12)


def test_grasps_without_an_internal_squeeze_refused():
    # A third pad on the top face: no push along the three normals balances.
    top = RollPitchYaw(np.pi, 0.0, 0.0).ToRotationMatrix().matrix()
    with pytest.raises(ValueError, match="not internal"):
        SqueezeRule(POINTS + [np.array([0.0, 0.0, 0.1])], R_OP + [top], mu=MU, mu_t=MU_T, margin=MARGIN,
                    floor=0.0, task_space=SPATIAL)
    # Pads off the line of their normals.
    with pytest.raises(ValueError, match="not internal"):
        SqueezeRule([POINTS[0], POINTS[1] + [0.05, 0, 0]], R_OP, mu=MU, mu_t=MU_T, margin=MARGIN, floor=0.0,
                    task_space=SPATIAL)
    # A planar pad whose normal leaves the plane.
    with pytest.raises(ValueError, match="not internal"):
        SqueezeRule([[-0.022, 0.0], [0.022, 0.0]], [np.eye(3), np.eye(3)], mu=MU, mu_t=1e-3, margin=MARGIN,
                    floor=0.0, task_space=PLANAR)
    with pytest.raises(ValueError, match="positive alpha"):
        smallest_squeeze(np.zeros((2, 6)), R_OP, mu=MU, mu_t=MU_T, margin=MARGIN, floor=0.0,
                         alphas=[1.0, 0.0])


def _source_outputs(source, F_o, state):
    context = source.CreateDefaultContext()
    source.GetInputPort("wrench_desired").FixValue(context, F_o)
    source.GetInputPort("object.estimated_state").FixValue(context, state)
    return (source.GetOutputPort("internal_force").Eval(context), source.GetOutputPort("squeeze").Eval(context))


def test_squeeze_source_gives_the_rules_lambda_e_or_the_fixed_one_turned_with_the_object():
    from coopmanip.systems.kawasaki.squeeze import SQUEEZE_ENTRIES, SqueezeSource

    F_o = np.array([0, 0, MASS * G, 0, 0, 0])
    at_rest = np.zeros(12)
    column = {name: i for i, name in enumerate(SQUEEZE_ENTRIES)}
    f_int, report = _source_outputs(SqueezeSource(rule(), task_space=SPATIAL), F_o, at_rest)
    lam = MASS * G / 2 / (MARGIN * MU)  # 24.525 N by hand (test_static_hold_by_hand)
    np.testing.assert_allclose(f_int, [0, lam, 0, 0, 0, 0, 0, -lam, 0, 0, 0, 0], atol=1e-12)
    assert report[column["applied"]] == pytest.approx(lam, rel=1e-12)
    assert report[column["rule"]] == pytest.approx(lam, rel=1e-12)
    assert report[column["limiting_pad"]] in (0, 1)
    # A fixed squeeze, the box yawed by 0.7 rad: lambda e turns with it
    # (e_1 = R n_1), and the rule's lambda is still reported beside it.
    yawed = np.zeros(12)
    yawed[5] = 0.7
    f_int, report = _source_outputs(SqueezeSource(rule(), value=30.0, task_space=SPATIAL), F_o, yawed)
    R = RollPitchYaw(0.0, 0.0, 0.7).ToRotationMatrix().matrix()
    np.testing.assert_allclose(f_int[:3], 30.0 * R @ R_OP[0][:, 2], atol=1e-12)
    np.testing.assert_allclose(f_int[6:9], 30.0 * R @ R_OP[1][:, 2], atol=1e-12)
    np.testing.assert_allclose(f_int[3:6], 0.0, atol=1e-12)
    assert report[column["applied"]] == 30.0
    assert report[column["rule"]] == pytest.approx(lam, rel=1e-9)  # a yaw leaves the weight tangential
    # The floor sets it: limiting pad -1.
    _, report = _source_outputs(SqueezeSource(rule(floor=40.0), task_space=SPATIAL), F_o, at_rest)
    assert report[column["applied"]] == 40.0 and report[column["limiting_pad"]] == -1
