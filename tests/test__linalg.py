import numpy as np
import pytest

from mobman import _linalg

EPS = np.finfo(float).eps


def test_closed_form_solve_matches_lu(rng):
    for _ in range(100):
        a, b = rng.normal(size=(2, 2)), rng.normal(size=2)
        x = np.linalg.solve(a, b)
        # Cramer's rule (forward stable for 2x2) and LU are each within ~ n eps kappa |x| of the solution, kappa the
        # condition number of a: 200,000 draws (kappa up to 9e5) stay below 0.44 of 2 n eps kappa |x|.
        bound = 4 * EPS * np.linalg.cond(a) * np.abs(x).max()
        np.testing.assert_allclose(_linalg.solve(a, b), x, rtol=0, atol=bound)
    a, b = rng.normal(size=(5, 5)), rng.normal(size=5)
    np.testing.assert_allclose(_linalg.solve(a, b), np.linalg.solve(a, b), rtol=1e-12)


def test_closed_form_solve_refuses_a_singular_matrix():
    with pytest.raises(np.linalg.LinAlgError):
        _linalg.solve(np.array([[1.0, 2.0], [2.0, 4.0]]), np.ones(2))


def test_smallest_singular_value_matches_svd(rng):
    for _ in range(100):
        a = rng.normal(size=(2, 2))
        s = np.linalg.svd(a, compute_uv=False)
        # LAPACK's sigma_min is within ~ eps kappa relative; the closed form's within ~ eps (kappa + spread), its
        # discriminant (s1^2 - s2^2)^2 losing digits as the two singular values meet: 300,000 draws stay below 0.44
        # of 4 eps (kappa + spread)
        spread = (s[0] ** 2 + s[1] ** 2) / (s[0] ** 2 - s[1] ** 2)
        assert _linalg.smallest_singular_value(a) == pytest.approx(s[1], rel=4 * EPS * (s[0] / s[1] + spread), abs=0)
    assert _linalg.smallest_singular_value(np.diag([1.0, 1e-9])) == pytest.approx(1e-9, rel=1e-9)
    assert _linalg.smallest_singular_value(np.zeros((2, 2))) == 0.0
    a = rng.normal(size=(2, 4))
    assert _linalg.smallest_singular_value(a) == pytest.approx(np.linalg.svd(a)[1][-1])


def test_smallest_singular_value_of_a_non_finite_matrix_is_nan():
    assert np.isnan(_linalg.smallest_singular_value(np.array([[np.nan, 0.0], [0.0, 1.0]])))
    assert np.isnan(_linalg.smallest_singular_value(np.full((2, 3), np.inf)))
