"""Small dense solves in closed form where that is exact, numpy otherwise; and the classical RK4 step.

For the 1x1 and 2x2 systems of the paper-mode platform (H and Phi), a call
to ``numpy.linalg.solve`` costs ~10 us of overhead for a handful of flops.
Cramer's rule is exact in exact arithmetic and, for the well-conditioned H
and Phi met here (condition numbers < 1e4), accurate to a few ulps times the
condition number, as LU with partial pivoting is.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from mobman._types import FloatArray


def solve(a: FloatArray, b: FloatArray) -> FloatArray:
    """x with a x = b for a square ``a``; raises ``numpy.linalg.LinAlgError`` if ``a`` is singular."""
    n = a.shape[0]
    if n == 2 and b.ndim == 1:
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        if det == 0.0 or not math.isfinite(det):
            raise np.linalg.LinAlgError("singular matrix")
        return np.array([(a[1, 1] * b[0] - a[0, 1] * b[1]) / det, (a[0, 0] * b[1] - a[1, 0] * b[0]) / det])
    x: FloatArray = np.linalg.solve(a, b)
    return x


def smallest_singular_value(a: FloatArray) -> float:
    """Smallest singular value of ``a`` (closed form for 2x2); NaN when ``a`` is not finite."""
    if a.shape == (2, 2):
        return smallest_singular_value_2x2(float(a[0, 0]), float(a[0, 1]), float(a[1, 0]), float(a[1, 1]))
    if not np.all(np.isfinite(a)):
        return float("nan")
    return float(np.linalg.svd(a, compute_uv=False)[-1])


def smallest_singular_value_2x2(a00: float, a01: float, a10: float, a11: float) -> float:
    """Smallest singular value of [[a00, a01], [a10, a11]] in closed form; NaN when an entry is not finite."""
    fro2 = a00 * a00 + a01 * a01 + a10 * a10 + a11 * a11
    det = a00 * a11 - a01 * a10
    if not math.isfinite(fro2 + det):
        return float("nan")
    disc = max(fro2 * fro2 - 4.0 * det * det, 0.0)
    # sigma_min^2 = (fro2 - sqrt(disc)) / 2 = 2 det^2 / (fro2 + sqrt(disc)), the latter without cancellation
    denom = fro2 + math.sqrt(disc)
    return math.sqrt(2.0 * det * det / denom) if denom > 0 else 0.0


def rk4(rate: Callable[[Any], Any], x: Any, dt: float) -> Any:
    """One classical RK4 step of length ``dt`` for x' = rate(x).

    This is the one Python home of the scheme (the plant's, :mod:`mobman.sim.integrators`, and the planner's,
    :func:`mobman.core.platform_plan.unicycle_step`, whose x may be CasADi symbols); the paper-mode closed form and the
    compiled kernels restate it, pinned by parity tests.
    """
    h2 = 0.5 * dt
    k1 = rate(x)
    k2 = rate(x + h2 * k1)
    k3 = rate(x + h2 * k2)
    k4 = rate(x + dt * k3)
    k2 += k3
    k2 *= 2.0
    k2 += k1
    k2 += k4
    k2 *= dt / 6.0
    return x + k2
