"""Planar rigid motions (mobman.se2) against their closed forms and each other."""

import math

import numpy as np

from mobman import se2


def test_rotation_matrix_is_orthonormal_with_the_heading(rng):
    for phi in rng.uniform(-4.0, 4.0, 5):
        r = se2.rotation_matrix(phi)
        np.testing.assert_allclose(r @ r.T, np.eye(2), atol=1e-15)
        np.testing.assert_allclose(r @ [1.0, 0.0], [math.cos(phi), math.sin(phi)], atol=1e-15)


def test_float_and_array_forms_agree_and_unrotate_inverts_rotate(rng):
    phi, p = rng.uniform(-4.0, 4.0, 7), rng.normal(size=(7, 2))
    rotated = se2.rotate(phi, p)
    np.testing.assert_allclose(rotated, np.einsum("nij,nj->ni", [se2.rotation_matrix(a) for a in phi], p), atol=1e-14)
    for k in range(7):
        c, s = math.cos(phi[k]), math.sin(phi[k])
        np.testing.assert_allclose(se2.rotate_xy(c, s, *p[k]), rotated[k], atol=1e-15)
        np.testing.assert_allclose(se2.unrotate_xy(c, s, *rotated[k]), p[k], atol=1e-14)
    np.testing.assert_allclose(se2.unrotate(phi, rotated), p, atol=1e-14)


def test_platform_and_world_frames_round_trip_and_broadcast(rng):
    x, y, phi = rng.normal(size=5), rng.normal(size=5), rng.uniform(-4.0, 4.0, 5)
    point = np.array([0.3, -0.2])  # one platform point for every pose
    world = se2.platform_to_world(x, y, phi, point)
    assert world.shape == (5, 2)
    np.testing.assert_allclose(world - np.column_stack([x, y]), se2.rotate(phi, point), atol=1e-15)
    np.testing.assert_allclose(se2.world_to_platform(x, y, phi, world), np.tile(point, (5, 1)), atol=1e-14)
