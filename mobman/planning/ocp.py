"""The platform's plan over a horizon: an optimal control problem on P0's motion, solved with CasADi.

Over the horizon T = N dt (nodes k = 0..N, P0's state z_k = (x, y, theta, v, omega), inputs u_k = (a, alpha)):

    minimize   sum_k [ w_p |Pr_k - h_k|^2 + w_h |e_k - d_k|^2 + w_r min(v_k, 0)^2 + W_c s_k + w_s (s'_k + s'_k^2) ]
               + sum_{k<N} w_a (a_k^2 + alpha_k^2)
    subject to z_0 = the platform's state now,   z_{k+1} = RK4(z_k, u_k, dt)                         (P1)
               v_min <= v_k <= v_max,   omega_min <= omega_k <= omega_max,   |v_k +- b omega_k| <= r w_max
               a_lo <= a_k <= a_hi,   alpha_lo <= alpha_k <= alpha_hi                               (profile, wheels)
               D_j(z_k) >= (1 - gamma) D_j(z_{k-1}) - s_k,   k >= 1, every obstacle j                  (P3)
               rho_in^2 - s'_k <= |h_k - C_k|^2 <= rho_a^2 + s'_k,   (h_k - C_k) . e_k >= -s'_k      (P4)
               s_k, s'_k >= 0

h_k: the hand's predicted (x, y) at node k and d_k its unit direction of travel (0 when still;
:mod:`mobman.planning.planner`); Pr_k of (P2), the point the law's Pr follows, so the first term pulls the platform to
where the arm holds its preferred posture, and the second turns its heading e_k = (cos theta_k, sin theta_k) along
the hand's travel, as the law's platform settles on a path (without it, on a curve, the plan turns the platform in
place about Pr's circle and runs into what lies inside the curve). The third makes reversing costly, not forbidden.

(P3): D_j(z) = |F - c_j(F)|^2 - (rho_j + R_fp + d)^2. Each obstacle's floor shape is held by a capsule, the segment
a_j + t d_j (t in [0, 1]) grown by rho_j (:func:`mobman.planning.capsules.obstacle_rows`: a cylinder is its axis
and radius; a rectangle the capsule that holds it), c_j(F) its segment's point nearest F; F = P0 + R(theta) c_fp is
the centre of a disc of radius R_fp holding the platform's footprint; d the plan's margin. The squared distance to
a segment is continuously differentiable off the segment, where the rectangles' own distance has a gradient that
vanishes inside.

(P3) is a discrete barrier: from a start outside the margin (D >= 0) every node stays outside, since D_k >=
(1 - gamma)^k D_0, and the approach slows as the margin nears, D falling by at most the share gamma per node.
gamma = min(1, k_fp dt / 2), k_fp the law's footprint barrier rate (k of C1, :mod:`mobman.control.clearance`):
(C1) lets a pair approach unbraked at h' >= -k_fp h / 2, and a plan that approached faster would be braked by the
law and left behind (TIAGo's platform stopped at a wall's end 3 cm off its plan and lost the hand; with gamma it
passes). Without a law's rate gamma = 1 (D_k >= 0 only).

(P4): the hand within the arm's workspace about the platform (:mod:`mobman.planning.reach`): between rho_in and rho_a
from C_k, the workspace's centre at node k, and ahead of it along the heading. The slacks keep the problem feasible
when nothing is (a hand beyond reach, an approach the start makes too fast): a clearance slack costs W_c per m^2 (an
exact penalty: none is taken while a plan without one exists), reach's w_s; a plan that takes one says so
(:attr:`PlanResult.slack_m2`).

**Which way round.** The solver is local: warm-started from its last plan, it keeps to the side of each obstacle that
plan took, and a plan that went into a pocket stays in it until the hand is out of reach. So the same problem is also
solved on tracks beside the hand's path (:attr:`PlannerOptions.detours_m`): each starts from the hand's path at its
offset (:func:`mobman.planning.starts.lateral_start`) and then from its own last plan, and is solved whenever the
warm plan fails or takes a slack above :data:`SLACK_SAID_M2` (a plan into a pocket takes the hand's reach slack
seconds before the hand is lost). The cheapest plan is kept (the slacks' penalties are in its cost), and the next plan
is warm-started from it; the record says which track each plan came from. :attr:`PlannerOptions.explore_every` also
solves the tracks while the warm plan is clean, in turn; by default they are not: a track cheaper by the cost alone
switched the platform to a way round that the plan's cost cannot judge (the arm's body near a box it reaches past),
and every plan that solves a track costs two solves.

One nonlinear programme, built once in CasADi's scalar expressions (SX) and solved by IPOPT with exact Hessians,
warm-started from the last plan shifted by the whole nodes since it was made (and its multipliers). Chosen by
measurement (docs/planner.md): on the scenario worlds, the same problem in CasADi's matrix expressions (MX) took
about 6 times as long per solve; CasADi's SQP method on its qrqp solver was faster where it converged and failed
where the plan had to change (a corridor: "search direction becomes too small", seconds per solve); fatrop needs
the problem's stage structure declared, which this formulation does not. IPOPT's adaptive barrier update halves the
iterations of a warm plan (19 to 9 on the pocket's, re-solved one after another) for a third less time per plan.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.core.platform_plan import (
    PlatformSample,
    platform_point,
    reference_point_motion,
    unicycle_step,
)
from mobman.errors import InputError
from mobman.planning.bounds import MotionLimits
from mobman.planning.capsules import nearest_rows
from mobman.planning.starts import held_start, lateral_start, shifted_start

Solver = Literal["ipopt", "sqp"]
SOLVERS: tuple[str, ...] = ("ipopt", "sqp")
#: A plan's slack above this [m^2] is one it took (IPOPT's slacks at their bound are ~1e-8): other starts are tried,
#: and the run says so (:meth:`mobman.planning.planner.PlatformPlanner.line`).
SLACK_SAID_M2 = 1e-4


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
        detours_m: the lateral offsets [m] of Pr from the hand's path of the starts also solved when the warm plan
            fails or takes a slack (module docstring, "Which way round"); () for none.
        explore_every: how often each of those starts is also solved while the warm plan takes no slack [plans]
            (>= 1; they take turns, one every ``explore_every // len(detours_m)`` plans); None: never.
    """

    horizon_s: float = 8.0
    nodes: int = 32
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
    detours_m: tuple[float, ...] = (-0.45, 0.45)
    explore_every: int | None = None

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
        for name, low in (("nodes", 2), ("max_obstacles", 1), ("max_iterations", 1), ("explore_every", 1)):
            value = getattr(self, name)
            if name == "explore_every" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InputError(f"planner {name} must be an integer >= {low}, got {value!r}")
        if not isinstance(self.detours_m, tuple):
            raise InputError(f"planner detours_m must be a tuple of offsets [m], got {self.detours_m!r}")
        for offset in self.detours_m:
            finite_float("planner detours_m entry", offset)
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
    within reach (NaN for a failed solve); ``iterations``: the solver's, over every start tried; ``solve_s``: the
    wall time of them all; ``start``: where the plan taken was started from, "warm" (the last plan shifted), "cold"
    (P0 held), or a lateral offset of Pr from the hand's path [m] ("Which way round" of the module docstring);
    ``starts``: how many starts were solved.
    """

    plan: PlatformPlan | None
    status: str
    solve_s: float
    slack_m2: tuple[float, float]
    iterations: int
    start: str = "warm"
    starts: int = 1


class PlatformOcp:
    """The problem of the module docstring, built once (CasADi), solved again at each plan.

    Args:
        reference_point_m: Pr (x, y) in P [m].
        footprint_radius_m: R_fp [m] (> 0), of a disc about ``footprint_centre_m`` ((x, y) in P [m]) that holds the
            footprint.
        limits: the motion's bounds.
        workspace_centre_m: C, the arm's workspace centre (x, y) in P [m]; ``workspace_radius_m``: rho_a [m];
            ``workspace_inner_radius_m``: rho_in [m] (0: no inner bound).
        options: horizon, weights, solver.
        barrier: k [1/s] of the law's footprint rows (C1), for gamma of (P3); None: gamma = 1.
        obstacle_count: how many obstacles the world has, when fewer than :attr:`PlannerOptions.max_obstacles`: the
            problem then has a slot for each (an empty slot costs a solve as much as a used one).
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
        barrier: float | None = None,
        obstacle_count: int | None = None,
        workspace_inner_radius_m: float = 0.0,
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
        rho_in = finite_float("workspace_inner_radius_m", workspace_inner_radius_m, nonnegative=True)
        if rho_in >= rho_a:
            raise InputError(f"the workspace's inner radius ({rho_in} m) must be below its radius ({rho_a} m)")
        fp = finite_array("footprint_centre_m", footprint_centre_m, shape=(2,))
        n, dt = o.nodes, o.dt_s
        k_obs = o.max_obstacles if obstacle_count is None else max(1, min(o.max_obstacles, int(obstacle_count)))
        self._slots = k_obs
        decay = 1.0  # gamma of (P3)
        if barrier is not None:
            decay = min(1.0, 0.5 * dt * finite_float("the law's footprint barrier rate", barrier, positive=True))
        z = ca.SX.sym("z", 5, n + 1)
        u = ca.SX.sym("u", 2, n)
        s = ca.SX.sym("s", 2, n + 1)
        p_z0, p_hand, p_obs = ca.SX.sym("z0", 5), ca.SX.sym("hand", 4, n + 1), ca.SX.sym("obstacles", 5, k_obs)

        def vector(t: tuple[Any, ...]) -> Any:
            return ca.vertcat(*t)

        cost, g, g_lo, g_hi = 0, [z[:, 0] - p_z0], [0.0] * 5, [0.0] * 5
        b, rim = limits.half_track_m, limits.wheel_speed_m_s
        previous: list[Any] = []  # the last node's D_j of (P3)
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
            gaps = []
            for j in range(k_obs):  # (P3) on the capsule a + t d grown by rho
                ax, ay, dx, dy, rho = (p_obs[i, j] for i in range(5))
                rx, ry = platform_point(zk, fp, ca)
                rx, ry = rx - ax, ry - ay
                t = ca.fmin(ca.fmax((rx * dx + ry * dy) / (dx**2 + dy**2 + 1e-12), 0.0), 1.0)
                gaps.append((rx - t * dx) ** 2 + (ry - t * dy) ** 2 - (rho + r_fp + o.margin_m) ** 2)
                if previous:
                    g.append(gaps[j] - (1.0 - decay) * previous[j] + s[0, k])
                    g_lo.append(0.0)
                    g_hi.append(ca.inf)
            previous = gaps
            cx, cy = platform_point(zk, centre, ca)
            hx, hy = p_hand[0, k] - cx, p_hand[1, k] - cy
            g.append(ca.vertcat(hx**2 + hy**2 - rho_a**2 - s[1, k], hx * ca.cos(zk[2]) + hy * ca.sin(zk[2]) + s[1, k]))
            g_lo += [-ca.inf, 0.0]
            g_hi += [0.0, ca.inf]
            if rho_in > 0.0:
                g.append(hx**2 + hy**2 - rho_in**2 + s[1, k])
                g_lo.append(0.0)
                g_hi.append(ca.inf)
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
        self._warm: dict[str, tuple[FloatArray, FloatArray, FloatArray, float] | None] = {}
        self._plans = 0

    def reset(self) -> None:
        """Forget the last plans, of every track (the next solve starts cold, the exploring count anew)."""
        self._warm.clear()
        self._plans = 0

    def solve(self, t0_s: float, state: FloatArray, hand_m: FloatArray, obstacles: FloatArray) -> PlanResult:
        """The plan from P0's ``state`` (x, y, theta, v, omega) at ``t0_s`` [s] (module docstring).

        ``hand_m`` (N+1, 4): the hand's predicted (x, y) [m] and unit direction of travel at the nodes;
        ``obstacles``: rows of :func:`mobman.planning.capsules.obstacle_rows` (the nearest
        :attr:`PlannerOptions.max_obstacles` are used, or as many as the problem was built for).
        """
        n = self.options.nodes
        z0 = finite_array("the plan's start state", state, shape=(5,))
        hand = finite_array("the plan's hand positions", hand_m, shape=(n + 1, 4))
        rows = nearest_rows(np.asarray(obstacles, dtype=float).reshape(-1, 5), z0[:2], self._slots)
        # v and omega start inside their bounds: a measured state a hair beyond them has no feasible plan
        z0[3] = min(max(z0[3], self.limits.speed_m_s[0]), self.limits.speed_m_s[1])
        z0[4] = min(max(z0[4], self.limits.yaw_rate_rad_s[0]), self.limits.yaw_rate_rad_s[1])
        args: dict[str, Any] = {
            "p": np.concatenate((z0, hand.ravel(), rows.T.ravel(order="F"))),
            "lbx": self._x_lo, "ubx": self._x_hi, "lbg": self._g_lo, "ubg": self._g_hi,
        }  # fmt: skip
        results = [self._solve_track(args, t0_s, z0, "warm", None)]
        self._plans += 1
        for offset in self._tracks_now(_clean(results[0][0])):
            results.append(self._solve_track(args, t0_s, z0, f"{offset:+.2f} m", (hand, offset)))
        best, cost, kept = min(results, key=lambda r: r[1])
        self._warm["warm"] = kept
        total_s = sum(r[0].solve_s for r in results)
        total_iterations = sum(r[0].iterations for r in results)
        return best._replace(solve_s=total_s, iterations=total_iterations, starts=len(results))

    def _tracks_now(self, warm_clean: bool) -> tuple[float, ...]:
        """The offsets of the tracks to solve at this plan ("Which way round").

        All of them when the warm plan failed or took a slack; else none, or with ``explore_every`` one in turn every
        ``explore_every // len(detours_m)`` plans, so that each is solved every ``explore_every`` plans and such a plan
        costs two solves, not one per track.
        """
        offsets, every = self.options.detours_m, self.options.explore_every
        if not offsets or not warm_clean:
            return offsets
        if every is None:
            return ()
        step = max(1, every // len(offsets))
        if self._plans % step:
            return ()
        return (offsets[(self._plans // step) % len(offsets)],)

    def _solve_track(
        self,
        args: dict[str, Any],
        t0_s: float,
        z0: FloatArray,
        name: str,
        beside: tuple[FloatArray, float] | None,
    ) -> tuple[PlanResult, float, tuple[FloatArray, FloatArray, FloatArray, float] | None]:
        """One start's solve: from its own last plan shifted where it has one ("Which way round").

        Without one: the main track ``"warm"`` starts cold (P0 held), a track ``beside`` = (hand, offset) the hand's
        path at ``offset`` [m] (:func:`mobman.planning.starts.lateral_start`). The track keeps what it found.
        """
        o, n = self.options, self.options.nodes
        warm = self._warm.get(name)
        if warm is not None:
            x, lam_x, lam_g, t_last = warm
            guess = shifted_start(x, t0_s - t_last, z0, n, o.dt_s)
            result = self._solve_from(args, guess, (lam_x, lam_g), t0_s, name)
        elif beside is None:
            result = self._solve_from(args, held_start(z0, n, self._n_u), None, t0_s, "cold")
        else:
            guess = lateral_start(z0, beside[0], beside[1], self.reference_point_m, n, o.dt_s)
            result = self._solve_from(args, guess, None, t0_s, name)
        self._warm[name] = result[2]
        return result

    def _solve_from(
        self,
        args: dict[str, Any],
        guess: FloatArray,
        lam: tuple[FloatArray, FloatArray] | None,
        t0_s: float,
        start: str,
    ) -> tuple[PlanResult, float, tuple[FloatArray, FloatArray, FloatArray, float] | None]:
        """One solve from ``guess`` (and multipliers ``lam``), named ``start``.

        Its result, its cost (inf when it failed), and what warm-starts the next plan from it (None when it failed).
        """
        n = self.options.nodes
        args = dict(args, x0=guess)
        if lam is not None:
            args["lam_x0"], args["lam_g0"] = lam
        begin = time.perf_counter()
        try:
            out = self._solver(**args)
        except RuntimeError as exc:  # CasADi's own failures (a NaN in a function, a solver that threw)
            failed = PlanResult(None, f"solver error: {exc}", time.perf_counter() - begin, (math.nan, math.nan), 0)
            return failed._replace(start=start), math.inf, None
        elapsed = time.perf_counter() - begin
        stats = self._solver.stats()
        status, ok = str(stats.get("return_status", "")), bool(stats.get("success", False))
        x = np.asarray(out["x"], dtype=float).ravel()
        iterations = int(stats.get("iter_count", 0))
        cost = float(out["f"])
        if not ok or not np.all(np.isfinite(x)) or not math.isfinite(cost):
            failed = PlanResult(None, status or "failed", elapsed, (math.nan, math.nan), iterations, start)
            return failed, math.inf, None
        lam_x = np.asarray(out["lam_x"], dtype=float).ravel()
        lam_g = np.asarray(out["lam_g"], dtype=float).ravel()
        states = x[: self._n_z].reshape(n + 1, 5)
        controls = x[self._n_z : self._n_z + self._n_u].reshape(n, 2)
        slacks = x[self._n_z + self._n_u :].reshape(n + 1, 2)
        slack = (float(slacks[:, 0].max()), float(slacks[:, 1].max()))
        plan = PlatformPlan(t0_s, self.options.dt_s, states, controls, self.reference_point_m)
        return PlanResult(plan, status, elapsed, slack, iterations, start), cost, (x, lam_x, lam_g, t0_s)


def _clean(result: PlanResult) -> bool:
    """Whether ``result`` is a plan that took no slack above :data:`SLACK_SAID_M2`."""
    return result.plan is not None and max(result.slack_m2) <= SLACK_SAID_M2


def _make_solver(ca: Any, problem: dict[str, Any], options: PlannerOptions) -> Any:
    """CasADi's solver of ``problem`` for ``options.solver``, quiet, with its iteration limit."""
    if options.solver == "ipopt":
        settings = {
            "print_time": False,
            "ipopt": {
                "print_level": 0, "max_iter": options.max_iterations, "tol": 1e-6, "acceptable_tol": 1e-4,
                "warm_start_init_point": "yes", "mu_init": 1e-3, "mu_strategy": "adaptive", "sb": "yes",
            },
        }  # fmt: skip
        return ca.nlpsol("platform_plan", "ipopt", problem, settings)
    settings = {"print_time": False, "print_header": False, "print_iteration": False, "print_status": False,
                "max_iter": options.max_iterations, "qpsol": "qrqp",
                "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False}}  # fmt: skip
    return ca.nlpsol("platform_plan", "sqpmethod", problem, settings)
