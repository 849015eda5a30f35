"""The slip of a pad on the object's face (systems/common/pad_slip.py) against hand calculations."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from coopmanip.systems.common.pad_slip import pad_slip


def poses(X_WO, X_WP):
    return X_WO.translation(), X_WO.rotation().matrix(), X_WP.translation(), X_WP.rotation().matrix()


# The box and arm A's pad of the spatial reference scenario: the pad on the -y
# face, its z axis (+y) into the box, x along -x.
X_WO0 = RigidTransform(RollPitchYaw(0.0, 0.0, 0.0), [0.0, 0.0, 0.4])
X_OP0 = RigidTransform(RollPitchYaw(np.pi / 2, 0.0, np.pi), [0.0, -0.15, 0.0])
CLOSED = poses(X_WO0, X_WO0 @ X_OP0)


def test_pad_frame_of_the_hand_calculations():
    np.testing.assert_allclose(X_OP0.rotation().matrix()[:, 2], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(X_OP0.rotation().matrix()[:, 0], [-1, 0, 0], atol=1e-15)


def test_no_slip_when_pad_and_box_move_together():
    X = RigidTransform(RollPitchYaw(0.3, -0.2, 1.1), [0.1, -0.05, 0.2])
    slip = pad_slip(CLOSED, poses(X @ X_WO0, X @ X_WO0 @ X_OP0))
    np.testing.assert_allclose(slip.tangential, 0.0, atol=1e-15)
    assert slip.normal == pytest.approx(0.0, abs=1e-15)
    assert slip.twist == pytest.approx(0.0, abs=1e-15) and slip.tilt == pytest.approx(0.0, abs=1e-15)


def test_sliding_and_pressing_by_hand():
    # The box is turned and moved; on it the pad slid 3 mm along its own x
    # (world -x on the box), -4 mm along its y, and pressed 1 mm in.
    X_WO = RigidTransform(RollPitchYaw(0.0, 0.0, 0.4), [0.02, 0.0, 0.38])
    moved = X_OP0 @ RigidTransform([0.003, -0.004, 0.001])
    slip = pad_slip(CLOSED, poses(X_WO, X_WO @ moved))
    np.testing.assert_allclose(slip.tangential, [0.003, -0.004], atol=1e-15)
    assert slip.distance == pytest.approx(0.005)
    assert slip.normal == pytest.approx(0.001)
    assert slip.twist == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize(("swing", "twist"), [(0.0, 0.3), (0.2, 0.0), (0.2, -0.3), (0.1, 2.9)])
def test_twist_and_tilt_by_hand(swing, twist):
    # R = R_x(swing) R_z(twist) in the pad's initial frame: the twist about the
    # normal is the torsional slip, the swing tilts the normal by `swing`.
    R = RotationMatrix.MakeXRotation(swing) @ RotationMatrix.MakeZRotation(twist)
    turned = X_OP0 @ RigidTransform(R, [0, 0, 0])
    slip = pad_slip(CLOSED, poses(X_WO0, X_WO0 @ turned))
    assert slip.twist == pytest.approx(twist, abs=1e-14)
    assert slip.tilt == pytest.approx(swing, abs=1e-14)


def test_batched_samples():
    twists = np.linspace(-0.5, 0.5, 7)
    p_WP = np.array([(X_WO0 @ X_OP0 @ RigidTransform([0.001 * i, 0, 0])).translation() for i in range(7)])
    R_WP = np.array([(X_WO0 @ X_OP0).rotation().matrix() @ RotationMatrix.MakeZRotation(t).matrix()
                     for t in twists])
    p_WO = np.broadcast_to(X_WO0.translation(), (7, 3))
    R_WO = np.broadcast_to(X_WO0.rotation().matrix(), (7, 3, 3))
    slip = pad_slip(CLOSED, (p_WO, R_WO, p_WP, R_WP))
    np.testing.assert_allclose(slip.distance, 0.001 * np.arange(7), atol=1e-15)
    np.testing.assert_allclose(slip.twist, twists, atol=1e-14)
