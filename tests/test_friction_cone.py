"""The friction-cone measures of a pad (systems/common/friction_cone.py) against hand calculations."""

import math

import numpy as np
import pytest
from pydrake.math import RotationMatrix

from coopmanip.systems.common.friction_cone import (
    DiskPad,
    RectanglePad,
    mean_distance_rectangle,
    shift_moment,
    utilization,
)

# A pad whose normal (its z axis) is world +y, x along world +x, y along world -z.
R_WP = RotationMatrix.MakeXRotation(-math.pi / 2).matrix()


def test_pad_frame_of_the_hand_calculations():
    np.testing.assert_allclose(R_WP[:, 2], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(R_WP[:, 1], [0, 0, -1], atol=1e-15)


def test_torsional_coefficients_by_hand():
    # Disk: 2 a / 3. Square of side s: s (sqrt 2 + ln(1 + sqrt 2)) / 6 = 0.38260 s.
    assert DiskPad(0.03).torsional_coefficient(0.5) == pytest.approx(0.5 * 2 * 0.03 / 3, rel=1e-15)
    square = RectanglePad(0.04, 0.04)
    by_hand = 0.08 * (math.sqrt(2) + math.log(1 + math.sqrt(2))) / 6
    assert square.mean_distance == pytest.approx(by_hand, rel=1e-14)
    assert square.mean_distance / 0.08 == pytest.approx(0.382598, abs=1e-6)
    # The corners add 14.8 % to the inscribed disk's 2 (s / 2) / 3.
    assert square.mean_distance / DiskPad(0.04).mean_distance == pytest.approx(1.1478, abs=1e-4)


def test_rectangle_mean_distance_against_a_midpoint_sum():
    # A 2000 x 1200 midpoint grid on a 30 x 50 mm rectangle: error well under 1e-6 relative.
    a, b = 0.015, 0.025
    x = (np.arange(2000) + 0.5) / 2000 * 2 * a - a
    y = (np.arange(1200) + 0.5) / 1200 * 2 * b - b
    grid = np.hypot(*np.meshgrid(x, y)).mean()
    assert mean_distance_rectangle(a, b) == pytest.approx(grid, rel=1e-6)
    assert mean_distance_rectangle(b, a) == pytest.approx(grid, rel=1e-6)


def test_bad_pads_refused():
    with pytest.raises(ValueError, match="radius"):
        DiskPad(0.0)
    with pytest.raises(ValueError, match="half-sides"):
        RectanglePad(0.02, -0.01)


def test_utilization_by_hand():
    # N = 10; tangential (3, 0, 4), norm 5: u_t = 5 / (0.5 * 10) = 1.
    # tau . n = 0.06: u_tau = 0.06 / (0.01 * 10) = 0.6.
    # r = n x tau / N = (-0.1, 0, -0.2) / 10 in the world, so (-0.01, 0.02) in the
    # pad frame; its normal force at r makes the moment's in-plane part:
    # r x (N n) = (0.2, 0, -0.1).
    f = np.array([3.0, 10.0, 4.0])
    tau = np.array([0.2, 0.06, -0.1])
    u = utilization(f, tau, R_WP, mu=0.5, mu_t=0.01, pad=RectanglePad(0.02, 0.03))
    assert u.normal == pytest.approx(10.0)
    assert u.tangential == pytest.approx(1.0)
    assert u.torsional == pytest.approx(0.6)
    assert u.combined == pytest.approx(math.hypot(1.0, 0.6))
    np.testing.assert_allclose(u.cop, [-0.01, 0.02], atol=1e-15)
    r_W = R_WP[:, :2] @ u.cop
    np.testing.assert_allclose(np.cross(r_W, 10.0 * R_WP[:, 2]), [0.2, 0.0, -0.1], atol=1e-15)
    assert u.cop_ratio == pytest.approx(max(0.01 / 0.02, 0.02 / 0.03))
    assert utilization(f, tau, R_WP, mu=0.5, mu_t=0.01, pad=DiskPad(0.05)).cop_ratio == pytest.approx(
        math.hypot(0.01, 0.02) / 0.05)


def test_utilization_batched_and_out_of_contact():
    f = np.array([[3.0, 10.0, 4.0], [0.0, 20.0, 1.0], [1.0, -2.0, 0.0], [1.0, 0.0, 0.0]])
    tau = np.array([[0.2, 0.06, -0.1], [0.0, -0.02, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    u = utilization(f, tau, np.broadcast_to(R_WP, (4, 3, 3)), mu=0.5, mu_t=0.01)
    np.testing.assert_allclose(u.tangential[:2], [1.0, 0.1])
    np.testing.assert_allclose(u.torsional[:2], [0.6, 0.1])
    # A pad that pulls, or touches with N = 0, has no friction to use.
    assert np.all(np.isinf(u.tangential[2:])) and np.all(np.isinf(u.torsional[2:]))
    assert np.all(np.isnan(u.cop[2:])) and np.all(np.isnan(u.cop_ratio))


def test_utilization_refuses_nonpositive_coefficients():
    with pytest.raises(ValueError, match="positive"):
        utilization([0, 1, 0], [0, 0, 0], R_WP, mu=0.0, mu_t=0.01)


def test_shift_moment_by_hand():
    # A unit force along z at (1, 0, 0) has the moment (1, 0, 0) x (0, 0, 1) = (0, -1, 0) about the origin.
    np.testing.assert_allclose(shift_moment([0, 0, 0], [0, 0, 1], [1, 0, 0], [0, 0, 0]), [0, -1, 0])
    # Shifting there and back is the identity.
    rng = np.random.default_rng(3)
    tau, f, a, b = rng.normal(size=(4, 3))
    np.testing.assert_allclose(shift_moment(shift_moment(tau, f, a, b), f, b, a), tau, atol=1e-15)
