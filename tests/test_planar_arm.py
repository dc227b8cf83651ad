"""The planar two-link arm's batch kinematics against its scalar forms and least squares."""

import math

import numpy as np
import pytest

from mobman.core.planar_arm import PlanarTwoLinkArm

ARM = PlanarTwoLinkArm(0.5, 0.4, (0.3, 0.0))


@pytest.mark.parametrize("elbow", [1.0, -1.0])
def test_batch_inverse_and_forward_equal_the_scalar_forms(rng, elbow):
    angles = rng.uniform(-math.pi, math.pi, 200)
    radii = rng.uniform(0.11, 0.89, 200)
    targets = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    theta = ARM.inverse_batch(targets, elbow)
    for p, th in zip(targets, theta):
        ref = ARM.inverse(p, elbow)
        assert ref is not None
        assert np.abs(np.angle(np.exp(1j * (th - ref)))).max() < 1e-12
        np.testing.assert_allclose(ARM.forward(th), p, atol=1e-12)
    np.testing.assert_allclose(ARM.forward_batch(theta), targets, atol=1e-12)
    assert np.all(np.sign(theta[:, 1]) == elbow)


def test_batch_joint_rates_solve_the_jacobian_and_are_least_norm_when_singular(rng):
    theta = rng.uniform(-math.pi, math.pi, (100, 2))
    theta[:3, 1] = 0.0  # stretched: J is singular there
    rates = rng.normal(size=(100, 2))
    got = ARM.joint_rates_batch(theta, rates)
    for th, p, q in zip(theta, rates, got):
        ref = np.linalg.lstsq(ARM.jacobian(th), p, rcond=None)[0]
        np.testing.assert_allclose(q, ref, rtol=1e-9, atol=1e-12)
