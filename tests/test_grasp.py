"""Grasp matrix identities (K 3-5, 17-19), for k = 2 and 3, planar and spatial."""

import numpy as np
import pytest

from coopmanip.systems.common.grasp import distribute_wrench, grasp_pseudo_inverse, internal_force_projector
from coopmanip.systems.common.task_space import PLANAR, SPATIAL


def test_planar_block_by_hand():
    # A force (f_x, f_z) = (0, 1) at p = (0.1, 0) turns the object by +0.1 N m
    # about -y (counter-clockwise in the x-z view); (1, 0) at p = (0, 0.1), -0.1.
    np.testing.assert_allclose(PLANAR.grasp_block([0.1, 0.0]) @ [0, 1, 0], [0, 1, 0.1])
    np.testing.assert_allclose(PLANAR.grasp_block([0.0, 0.1]) @ [1, 0, 0], [1, 0, -0.1])


def test_spatial_block_is_cross_product():
    p, f = np.array([0.1, -0.2, 0.3]), np.array([1.0, 2.0, -0.5])
    F = SPATIAL.grasp_block(p) @ np.concatenate([f, [0, 0, 0]])
    np.testing.assert_allclose(F[3:], np.cross(p, f))


@pytest.mark.parametrize("space", [PLANAR, SPATIAL], ids=["planar", "spatial"])
@pytest.mark.parametrize("k", [2, 3])
def test_identities(k, space):
    dim = space.grasp_point_size
    rng = np.random.default_rng(k * 10 + dim)
    p = rng.uniform(-0.05, 0.05, (k, dim))
    W = space.grasp_matrix(p)
    n = space.m
    assert W.shape == (n, n * k)
    W_pinv = grasp_pseudo_inverse(W)
    np.testing.assert_allclose(W @ W_pinv, np.eye(n), atol=1e-12)
    projector = internal_force_projector(W, W_pinv)
    np.testing.assert_allclose(W @ projector, 0, atol=1e-12)
    F_o = rng.normal(size=n)
    f_int = rng.normal(size=n * k)
    F = distribute_wrench(W, F_o, f_int)
    assert F.shape == (k, n)
    rebuilt = sum(space.grasp_block(p[i]) @ F[i] for i in range(k))
    np.testing.assert_allclose(rebuilt, F_o, atol=1e-12)
    # The internal part alone makes no net wrench, and the projector is idempotent.
    np.testing.assert_allclose(W @ (projector @ f_int), 0, atol=1e-12)
    np.testing.assert_allclose(projector @ projector, projector, atol=1e-12)
