"""The gains of eq. (23) and its closed-form error response (mobman.control.gains)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mobman.control.gains import error_response
from mobman.errors import InputError


@pytest.mark.parametrize(("kp", "kd"), [(4.0, 4.0), (4.0, 5.0), (100.0, 20.0), (25.0, 2.0)])
def test_the_error_response_solves_eq_23_in_every_regime(kp, kd):
    """Critically damped, over- and underdamped: the closed form against an independent ODE integration (1e-9)."""
    t = np.linspace(0.0, 4.0, 401)
    e0, de0 = 0.03, -0.5
    ode = solve_ivp(lambda _, x: [x[1], -kd * x[1] - kp * x[0]], (0.0, 4.0), [e0, de0], t_eval=t,
                    rtol=1e-12, atol=1e-14)  # fmt: skip
    np.testing.assert_allclose(error_response(kp, kd, e0, de0, t), ode.y[0], atol=1e-9)


def test_the_seeds_gains_give_v_t_exp_minus_2t():
    t = np.array([0.0, 1.0, 5.0])
    np.testing.assert_allclose(error_response(4.0, 4.0, 0.0, 0.5, t), 0.5 * t * np.exp(-2.0 * t), rtol=1e-15)
    assert error_response(4.0, 4.0, 0.0, 0.5, 5.0) == pytest.approx(1.135e-4, rel=1e-3)  # e(5 s) of the results
    with pytest.raises(InputError, match="kp must be"):
        error_response(0.0, 4.0, 0.0, 0.5, t)
