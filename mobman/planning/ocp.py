"""The platform's plan over a horizon: an optimal control problem on P0's motion, solved with CasADi.

Over the horizon T = N dt (nodes k = 0..N, P0's state z_k = (x, y, theta, v, omega), inputs u_k = (a, alpha)):

    minimize   sum_k [ w_p |Pr_k - h_k|^2 + w_h |e_k - d_k|^2 + w_r min(v_k, 0)^2 + W_c s_k + w_s (s'_k + s'_k^2) ]
               + sum_{k<N} w_a (a_k^2 + alpha_k^2)
    subject to z_0 = the platform's state now,   z_{k+1} = RK4(z_k, u_k, dt)                         (P1)
               v_min <= v_k <= v_max,   omega_min <= omega_k <= omega_max,   |v_k +- b omega_k| <= r w_max
               a_lo <= a_k <= a_hi,   alpha_lo <= alpha_k <= alpha_hi                               (profile, wheels)
               |F_k - c_j(F_k)|^2 >= (rho_j + R_fp + d)^2 - s_k,   every obstacle j                   (P3)
               |h_k - C_k|^2 <= rho_a^2 + s'_k,   (h_k - C_k) . e_k >= -s'_k                         (P4)
               s_k, s'_k >= 0

h_k: the hand's predicted (x, y) at node k and d_k its unit direction of travel (0 when still;
:mod:`mobman.planning.planner`); Pr_k of (P2), the point the law's Pr follows, so the first term pulls the platform to
where the arm holds its preferred posture, and the second turns its heading e_k = (cos theta_k, sin theta_k) along
the hand's travel, as the law's platform settles on a path (without it, on a curve, the plan turns the platform in
place about Pr's circle and runs into what lies inside the curve). The third makes reversing costly, not forbidden.
(P3): each obstacle's floor shape is held by a capsule, the segment a_j + t d_j (t in [0, 1]) grown by rho_j
(:func:`obstacle_rows`: a cylinder is its axis and radius; a rectangle the capsule that holds it), c_j(F) its
segment's point nearest F; F_k = P0_k + R(theta_k) c_fp is the centre of a disc of radius R_fp holding the platform's
footprint; d the plan's margin. The squared distance to a segment is continuously differentiable off the segment,
where the rectangles' own distance has a gradient that vanishes inside. (P4): the hand within the arm's workspace
about the platform (:mod:`mobman.planning.reach`): within rho_a of C_k, the workspace's centre at node k, and ahead
of it along the heading. The slacks keep the problem feasible when nothing is (a start inside the plan's margin, a
hand beyond reach): a clearance slack costs W_c per m^2 (an exact penalty: none is taken while a plan without one
exists), reach's w_s; a plan that takes one says so (:attr:`PlanResult.slack_m2`).

One nonlinear programme, built once in CasADi's scalar expressions (SX) and solved by IPOPT with exact Hessians,
warm-started from the last plan shifted by the whole nodes since it was made (and its multipliers). Chosen by
measurement (docs/planner.md): on the scenario worlds, the same problem in CasADi's matrix expressions (MX) took
about 6 times as long per solve; CasADi's SQP method on its qrqp solver was faster where it converged and failed
where the plan had to change (a corridor: "search direction becomes too small", seconds per solve); fatrop needs
the problem's stage structure declared, which this formulation does not.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.core.distances.shapes import ObstacleLike
from mobman.core.model import MobileManipulator
from mobman.core.platform_plan import (
    PlatformSample,
    platform_point,
    reference_point_motion,
    unicycle_step,
)
from mobman.description.base_profile import BaseProfile
from mobman.description.limits import top_acceleration_m_s2, top_speed_m_s
from mobman.errors import InputError

Solver = Literal["ipopt", "sqp"]
SOLVERS: tuple[str, ...] = ("ipopt", "sqp")
#: Where unused obstacle slots of the problem sit [m]: far from any floor a run uses.
FAR_M = 1e4


@dataclass(frozen=True)
class PlannerOptions:
    """The plan's horizon, rate, weights and solver (module docstring).

    Attributes:
        horizon_s: T [s] (> 0).
        nodes: N (>= 2).
        rate_hz: how often a plan is made [Hz] (> 0).
        margin_m: d of (P3) [m] (>= 0): the clearance the plan keeps, above the law's rows' margin so that they seldom
            bind.
        max_obstacles: how many obstacles (the nearest) enter each solve (>= 1).
        track_weight: w_p [1/m^2] (> 0).
        acceleration_weight: w_a [s^4/m^2] (>= 0); alpha's weight is the same per rad.
        slack_weight: w_s, reach's slack [1/m^2 and 1/m^4] (> 0).
        clearance_slack_weight: W_c [1/m^2] (> 0).
        reverse_weight: w_r [s^2/m^2] (>= 0).
        heading_weight: w_h (>= 0).
        solver: "ipopt" or "sqp" (CasADi's SQP method on its qrqp QP solver; for comparison, module docstring).
        max_iterations: the solver's iteration limit per plan (>= 1).
    """

    horizon_s: float = 6.0
    nodes: int = 30
    rate_hz: float = 20.0
    margin_m: float = 0.08
    max_obstacles: int = 8
    track_weight: float = 10.0
    acceleration_weight: float = 0.5
    slack_weight: float = 1e4
    clearance_slack_weight: float = 1e6
    reverse_weight: float = 10.0
    heading_weight: float = 1.0
    solver: Solver = "ipopt"
    max_iterations: int = 150

    def __post_init__(self) -> None:
        finite_float("planner horizon_s", self.horizon_s, positive=True)
        finite_float("planner rate_hz", self.rate_hz, positive=True)
        finite_float("planner margin_m", self.margin_m, nonnegative=True)
        finite_float("planner track_weight", self.track_weight, positive=True)
        finite_float("planner acceleration_weight", self.acceleration_weight, nonnegative=True)
        finite_float("planner slack_weight", self.slack_weight, positive=True)
        finite_float("planner clearance_slack_weight", self.clearance_slack_weight, positive=True)
        finite_float("planner reverse_weight", self.reverse_weight, nonnegative=True)
        finite_float("planner heading_weight", self.heading_weight, nonnegative=True)
        for name, low in (("nodes", 2), ("max_obstacles", 1), ("max_iterations", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InputError(f"planner {name} must be an integer >= {low}, got {value!r}")
        if self.solver not in SOLVERS:
            raise InputError(f"planner solver must be one of {SOLVERS}, got {self.solver!r}")

    @property
    def dt_s(self) -> float:
        """The nodes' spacing T / N [s]."""
        return self.horizon_s / self.nodes

    @property
    def period_s(self) -> float:
        """The time between plans, 1 / rate [s]."""
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class MotionLimits:
    """The bounds of the plan's motion (module docstring); each [lower, upper].

    Attributes:
        speed_m_s: v's range [m/s] (the base profile's, the reverse limit included).
        acceleration_m_s2: a's range [m/s^2].
        yaw_rate_rad_s: omega's range [rad/s].
        yaw_acceleration_rad_s2: alpha's range [rad/s^2].
        wheel_speed_m_s: r w_max, the fastest a wheel's rim may move [m/s]; inf without a limit.
        half_track_m: b, half the wheels' separation [m].
    """

    speed_m_s: tuple[float, float]
    acceleration_m_s2: tuple[float, float]
    yaw_rate_rad_s: tuple[float, float]
    yaw_acceleration_rad_s2: tuple[float, float]
    wheel_speed_m_s: float
    half_track_m: float

    def __post_init__(self) -> None:
        for name in ("speed_m_s", "acceleration_m_s2", "yaw_rate_rad_s", "yaw_acceleration_rad_s2"):
            low, high = getattr(self, name)
            if not (math.isfinite(low) and math.isfinite(high)) or not low <= 0.0 <= high or low == high:
                raise InputError(f"the plan's {name} range must be finite and hold 0, got [{low}, {high}]")
        if not self.wheel_speed_m_s > 0.0:
            raise InputError(f"the plan's wheel_speed_m_s must be > 0, got {self.wheel_speed_m_s}")
        finite_float("the plan's half_track_m", self.half_track_m, positive=True)


def motion_limits(robot: MobileManipulator, profile: BaseProfile | None) -> MotionLimits:
    """The plan's bounds for ``robot``: its base controller's ``profile`` where it gives them, else the URDF's.

    v's and omega's ranges from the profile's velocity limits; a's and alpha's from its acceleration limits, the
    range every sign case of the limiter allows (:class:`mobman.description.base_profile.AxisProfile`). Without a
    profile (or a group of it): v within the wheels' rim speed r w_max, omega within r w_max / b, a and alpha within
    the wheels' effort bound (:func:`mobman.description.limits.top_acceleration_m_s2`; alpha that over b).
    :class:`InputError` when the URDF gives neither.
    """
    drive = robot.drive
    rim, top = top_speed_m_s(robot), top_acceleration_m_s2(robot)
    b = drive.half_track_m

    def axis(
        profile_axis: Any, speed: float | None, acceleration: float | None, name: str
    ) -> tuple[tuple[float, float], tuple[float, float]]:
        v = profile_axis.velocity_bounds() if profile_axis is not None else (-math.inf, math.inf)
        if not all(map(math.isfinite, v)):
            if speed is None:
                raise InputError(
                    f"a plan needs {name}'s speed limits: give a base profile or the wheels' velocity limits"
                )
            v = (-speed, speed)
        if profile_axis is not None and profile_axis.max_acceleration is not None:
            a = profile_axis
            lo = max(a.max_deceleration, a.max_acceleration_reverse)
            hi = min(a.max_acceleration, a.max_deceleration_reverse)
            return v, (lo, hi)
        if acceleration is None:
            raise InputError(f"a plan needs {name}'s acceleration limits: give a base profile or the wheels' efforts")
        return v, (-acceleration, acceleration)

    linear, angular = (None, None) if profile is None else (profile.linear, profile.angular)
    v, a = axis(linear, rim, top, "v")
    w, alpha = axis(angular, None if rim is None else rim / b, None if top is None else top / b, "omega")
    return MotionLimits(v, a, w, alpha, math.inf if rim is None else rim, b)


class PlatformPlan(NamedTuple):
    """A plan: P0's states at the nodes from ``t0_s``, the inputs between them, and Pr in P.

    ``states`` (N+1, 5): (x [m], y [m], theta [rad], v [m/s], omega [rad/s]); ``controls`` (N, 2): (a [m/s^2],
    alpha [rad/s^2]), held over each interval of ``dt_s`` [s]; ``reference_point_m``: Pr (x, y) in P [m].
    """

    t0_s: float
    dt_s: float
    states: FloatArray
    controls: FloatArray
    reference_point_m: FloatArray

    @property
    def end_s(self) -> float:
        """The horizon's end [s]."""
        return self.t0_s + self.dt_s * len(self.controls)

    def sample(self, t_s: float) -> PlatformSample:
        """Pr's planned position, velocity and acceleration at ``t_s`` [s] (P2), from the node before it by (P1).

        Before ``t0_s``: the first node; after the horizon: the last node's state with the last inputs.
        """
        n = len(self.controls)
        tau = min(max(t_s - self.t0_s, 0.0), n * self.dt_s)
        k = min(int(tau / self.dt_s), n - 1)
        u = self.controls[k]
        z = unicycle_step(self.states[k], u, tau - k * self.dt_s)
        return reference_point_motion((z[0], z[1], z[2]), (z[3], z[4]), (u[0], u[1]), self.reference_point_m)

    def platform_positions(self) -> FloatArray:
        """P0's (x, y) at the nodes, (N+1, 2) [m]."""
        return self.states[:, :2]


class PlanResult(NamedTuple):
    """One solve: the plan (None when the solver failed), what it said, its wall time and how much slack it took.

    ``slack_m2``: the largest slacks (s, s') of the plan [m^2]: 0 when the plan keeps every clearance and the hand
    within reach (NaN for a failed solve); ``iterations``: the solver's.
    """

    plan: PlatformPlan | None
    status: str
    solve_s: float
    slack_m2: tuple[float, float]
    iterations: int


def obstacle_rows(obstacles: Sequence[ObstacleLike]) -> FloatArray:
    """The obstacles' floor shapes as capsules (a_x, a_y, d_x, d_y, rho) of (P3) [m]: segments a + t d grown by rho.

    A cylinder: its axis (d = 0) and radius. A rectangle of half sizes h_long >= h_short: the segment along its long
    axis between the centres of its two short sides' inner squares, grown by sqrt(2) h_short, which holds the whole
    rectangle (the corners exactly) and overshoots its long faces by (sqrt(2) - 1) h_short.
    """
    rows = np.zeros((len(obstacles), 5))
    for row, obstacle in zip(rows, obstacles):
        centre = np.asarray(obstacle.center_m, dtype=float)
        if hasattr(obstacle, "radius_m"):
            row[0:2], row[4] = centre, float(obstacle.radius_m)
            continue
        yaw = float(obstacle.yaw_rad)
        half = 0.5 * np.asarray(obstacle.size_m, dtype=float)
        axis = np.array((math.cos(yaw), math.sin(yaw)))
        if half[1] > half[0]:
            axis, half = np.array((-axis[1], axis[0])), half[::-1]
        reach = (half[0] - half[1]) * axis
        row[0:2], row[2:4], row[4] = centre - reach, 2.0 * reach, math.sqrt(2.0) * half[1]
    return rows


def capsule_gaps(rows: FloatArray, point_m: FloatArray) -> FloatArray:
    """The floor distance [m] from ``point_m`` to each capsule of :func:`obstacle_rows` (negative inside)."""
    p = np.asarray(point_m, dtype=float)[:2]
    a, d = rows[:, 0:2], rows[:, 2:4]
    length2 = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.maximum(length2, 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - a - t[:, None] * d, axis=1) - rows[:, 4]


def nearest_rows(rows: FloatArray, point_m: FloatArray, count: int) -> FloatArray:
    """The ``count`` rows of :func:`obstacle_rows` nearest ``point_m``, padded with capsules far away."""
    out = np.zeros((count, 5))
    out[:, 0] = FAR_M
    if len(rows) == 0:
        return out
    chosen = np.argsort(capsule_gaps(rows, point_m), kind="stable")[:count]
    out[: len(chosen)] = rows[chosen]
    return out


class PlatformOcp:
    """The problem of the module docstring, built once (CasADi), solved again at each plan.

    Args:
        reference_point_m: Pr (x, y) in P [m].
        footprint_radius_m: R_fp [m] (> 0), of a disc about ``footprint_centre_m`` ((x, y) in P [m]) that holds the
            footprint.
        limits: the motion's bounds.
        workspace_centre_m: C, the arm's workspace centre (x, y) in P [m]; ``workspace_radius_m``: rho_a [m].
        options: horizon, weights, solver.
    """

    def __init__(
        self,
        reference_point_m: FloatArray,
        footprint_radius_m: float,
        limits: MotionLimits,
        workspace_centre_m: FloatArray,
        workspace_radius_m: float,
        options: PlannerOptions | None = None,
        footprint_centre_m: FloatArray = (0.0, 0.0),  # type: ignore[assignment]
    ):
        try:
            import casadi as ca  # optional: mobman[planner]
        except ImportError:
            raise InputError("the planner needs CasADi: pip install 'mobman[planner]'") from None

        self.options = o = options or PlannerOptions()
        self.reference_point_m = finite_array("reference_point_m", reference_point_m, shape=(2,))
        self.limits = limits
        r_fp = finite_float("footprint_radius_m", footprint_radius_m, positive=True)
        centre = finite_array("workspace_centre_m", workspace_centre_m, shape=(2,))
        rho_a = finite_float("workspace_radius_m", workspace_radius_m, positive=True)
        fp = finite_array("footprint_centre_m", footprint_centre_m, shape=(2,))
        n, k_obs, dt = o.nodes, o.max_obstacles, o.dt_s
        z = ca.SX.sym("z", 5, n + 1)
        u = ca.SX.sym("u", 2, n)
        s = ca.SX.sym("s", 2, n + 1)
        p_z0, p_hand, p_obs = ca.SX.sym("z0", 5), ca.SX.sym("hand", 4, n + 1), ca.SX.sym("obstacles", 5, k_obs)

        def vector(t: tuple[Any, ...]) -> Any:
            return ca.vertcat(*t)

        cost, g, g_lo, g_hi = 0, [z[:, 0] - p_z0], [0.0] * 5, [0.0] * 5
        b, rim = limits.half_track_m, limits.wheel_speed_m_s
        for k in range(n + 1):
            zk = z[:, k]
            prx, pry = platform_point(zk, self.reference_point_m, ca)
            cost += o.track_weight * ((prx - p_hand[0, k]) ** 2 + (pry - p_hand[1, k]) ** 2)
            cost += o.clearance_slack_weight * s[0, k] + o.slack_weight * (s[1, k] + s[1, k] ** 2)
            cost += o.reverse_weight * ca.fmin(zk[3], 0.0) ** 2
            cost += o.heading_weight * ((ca.cos(zk[2]) - p_hand[2, k]) ** 2 + (ca.sin(zk[2]) - p_hand[3, k]) ** 2)
            if k < n:
                g.append(z[:, k + 1] - unicycle_step(zk, u[:, k], dt, ca, vector))
                g_lo += [0.0] * 5
                g_hi += [0.0] * 5
                cost += o.acceleration_weight * (u[0, k] ** 2 + u[1, k] ** 2)
            if math.isfinite(rim):  # the wheels' rims: v +- b omega
                g.append(ca.vertcat(zk[3] + b * zk[4], zk[3] - b * zk[4]))
                g_lo += [-rim] * 2
                g_hi += [rim] * 2
            for j in range(k_obs):  # (P3) on the capsule a + t d grown by rho
                ax, ay, dx, dy, rho = (p_obs[i, j] for i in range(5))
                rx, ry = platform_point(zk, fp, ca)
                rx, ry = rx - ax, ry - ay
                t = ca.fmin(ca.fmax((rx * dx + ry * dy) / (dx**2 + dy**2 + 1e-12), 0.0), 1.0)
                g.append((rx - t * dx) ** 2 + (ry - t * dy) ** 2 - (rho + r_fp + o.margin_m) ** 2 + s[0, k])
                g_lo.append(0.0)
                g_hi.append(ca.inf)
            cx, cy = platform_point(zk, centre, ca)
            hx, hy = p_hand[0, k] - cx, p_hand[1, k] - cy
            g.append(ca.vertcat(hx**2 + hy**2 - rho_a**2 - s[1, k], hx * ca.cos(zk[2]) + hy * ca.sin(zk[2]) + s[1, k]))
            g_lo += [-ca.inf, 0.0]
            g_hi += [0.0, ca.inf]
        x = ca.vertcat(ca.vec(z), ca.vec(u), ca.vec(s))
        self._n_z, self._n_u = 5 * (n + 1), 2 * n
        inf = np.inf
        z_lo = np.tile([-inf, -inf, -inf, limits.speed_m_s[0], limits.yaw_rate_rad_s[0]], n + 1)
        z_hi = np.tile([inf, inf, inf, limits.speed_m_s[1], limits.yaw_rate_rad_s[1]], n + 1)
        u_lo = np.tile([limits.acceleration_m_s2[0], limits.yaw_acceleration_rad_s2[0]], n)
        u_hi = np.tile([limits.acceleration_m_s2[1], limits.yaw_acceleration_rad_s2[1]], n)
        self._x_lo = np.concatenate((z_lo, u_lo, np.zeros(2 * (n + 1))))
        self._x_hi = np.concatenate((z_hi, u_hi, np.full(2 * (n + 1), inf)))
        self._g_lo, self._g_hi = np.array(g_lo, dtype=float), np.array(g_hi, dtype=float)
        problem = {"x": x, "p": ca.vertcat(p_z0, ca.vec(p_hand), ca.vec(p_obs)), "f": cost, "g": ca.vertcat(*g)}
        self._solver = _make_solver(ca, problem, o)
        self._warm: tuple[FloatArray, FloatArray, FloatArray, float] | None = None

    def reset(self) -> None:
        """Forget the last plan (the next solve starts cold)."""
        self._warm = None

    def solve(self, t0_s: float, state: FloatArray, hand_m: FloatArray, obstacles: FloatArray) -> PlanResult:
        """The plan from P0's ``state`` (x, y, theta, v, omega) at ``t0_s`` [s] (module docstring).

        ``hand_m`` (N+1, 2): the hand's predicted (x, y) at the nodes [m]; ``obstacles``: rows of
        :func:`obstacle_rows` (the nearest :attr:`PlannerOptions.max_obstacles` are used).
        """
        o, n = self.options, self.options.nodes
        z0 = finite_array("the plan's start state", state, shape=(5,))
        hand = finite_array("the plan's hand positions", hand_m, shape=(n + 1, 4))
        rows = nearest_rows(np.asarray(obstacles, dtype=float).reshape(-1, 5), z0[:2], o.max_obstacles)
        # v and omega start inside their bounds: a measured state a hair beyond them has no feasible plan
        z0[3] = min(max(z0[3], self.limits.speed_m_s[0]), self.limits.speed_m_s[1])
        z0[4] = min(max(z0[4], self.limits.yaw_rate_rad_s[0]), self.limits.yaw_rate_rad_s[1])
        args: dict[str, Any] = {
            "p": np.concatenate((z0, hand.ravel(), rows.T.ravel(order="F"))),
            "lbx": self._x_lo, "ubx": self._x_hi, "lbg": self._g_lo, "ubg": self._g_hi,
        }  # fmt: skip
        args["x0"], lam = self._initial_guess(t0_s, z0)
        if lam is not None:
            args["lam_x0"], args["lam_g0"] = lam
        start = time.perf_counter()
        try:
            out = self._solver(**args)
        except RuntimeError as exc:  # CasADi's own failures (a NaN in a function, a solver that threw)
            self._warm = None
            return PlanResult(None, f"solver error: {exc}", time.perf_counter() - start, (math.nan, math.nan), 0)
        elapsed = time.perf_counter() - start
        stats = self._solver.stats()
        status, ok = str(stats.get("return_status", "")), bool(stats.get("success", False))
        x = np.asarray(out["x"], dtype=float).ravel()
        iterations = int(stats.get("iter_count", 0))
        if not ok or not np.all(np.isfinite(x)):
            self._warm = None
            return PlanResult(None, status or "failed", elapsed, (math.nan, math.nan), iterations)
        lam_x = np.asarray(out["lam_x"], dtype=float).ravel()
        lam_g = np.asarray(out["lam_g"], dtype=float).ravel()
        self._warm = (x, lam_x, lam_g, t0_s)
        states = x[: self._n_z].reshape(n + 1, 5)
        controls = x[self._n_z : self._n_z + self._n_u].reshape(n, 2)
        slacks = x[self._n_z + self._n_u :].reshape(n + 1, 2)
        slack = (float(slacks[:, 0].max()), float(slacks[:, 1].max()))
        plan = PlatformPlan(t0_s, o.dt_s, states, controls, self.reference_point_m)
        return PlanResult(plan, status, elapsed, slack, iterations)

    def _initial_guess(self, t0_s: float, z0: FloatArray) -> tuple[FloatArray, tuple[FloatArray, FloatArray] | None]:
        """The last solution shifted by the whole nodes since it was made, or P0 held at ``z0`` with no inputs."""
        n = self.options.nodes
        if self._warm is None:
            z = np.tile(z0, n + 1)
            return np.concatenate((z, np.zeros(self._n_u + 2 * (n + 1)))), None
        x, lam_x, lam_g, t_last = self._warm
        shift = min(max(int(round((t0_s - t_last) / self.options.dt_s)), 0), n)
        states = x[: self._n_z].reshape(n + 1, 5)
        controls = x[self._n_z : self._n_z + self._n_u].reshape(n, 2)
        states = np.vstack((states[shift:], np.repeat(states[-1:], shift, axis=0)))
        controls = np.vstack((controls[shift:], np.zeros((shift, 2))))
        states[0] = z0
        guess = np.concatenate((states.ravel(), controls.ravel(), np.zeros(2 * (n + 1))))
        return guess, (lam_x, lam_g)


def _make_solver(ca: Any, problem: dict[str, Any], options: PlannerOptions) -> Any:
    """CasADi's solver of ``problem`` for ``options.solver``, quiet, with its iteration limit."""
    if options.solver == "ipopt":
        settings = {
            "print_time": False,
            "ipopt": {
                "print_level": 0, "max_iter": options.max_iterations, "tol": 1e-6, "acceptable_tol": 1e-4,
                "warm_start_init_point": "yes", "mu_init": 1e-3, "sb": "yes",
            },
        }  # fmt: skip
        return ca.nlpsol("platform_plan", "ipopt", problem, settings)
    settings = {"print_time": False, "print_header": False, "print_iteration": False, "print_status": False,
                "max_iter": options.max_iterations, "qpsol": "qrqp",
                "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False}}  # fmt: skip
    return ca.nlpsol("platform_plan", "sqpmethod", problem, settings)
