"""Summary numbers of a run: tracking error, backward motion of P0, manipulability, efforts, limits, clearances."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.backends.native.distances import distance_model
from mobman.core.distances.options import DistanceOptions
from mobman.core.model import FORCE_UNIT, TORQUE_UNIT
from mobman.description.limits import RobotLimits
from mobman.description.obstacles import World
from mobman.errors import InputError, MobmanError
from mobman.sim.options import TRACKING_TOLERANCE_M
from mobman.sim.results import SimulationResult

#: Forward speeds of P0 below -BACKWARD_SPEED_TOL count as backward motion [m/s]; 1 mm/s ignores round-off.
BACKWARD_SPEED_TOL = 1e-3


def format_value(x: float) -> str:
    """A metric with 3 significant digits, or "n/a" where nothing was measured (e.g. a run lost early)."""
    return "n/a" if not np.isfinite(x) else f"{x:.3g}"


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A Markdown table: the ``header`` cells, the separator, then one line per row of cells (already formatted)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cells) + " |" for cells in rows]
    return "\n".join(lines)


def backward_motion(
    t: FloatArray, v_forward: FloatArray, tol: float = BACKWARD_SPEED_TOL
) -> tuple[float, float | None]:
    """(total time [s] with v < -tol, time of the first backward sample or None)."""
    back = v_forward < -tol
    if not np.any(back):
        return 0.0, None
    dt = np.diff(t, append=t[-1])
    return float(np.sum(dt[back])), float(t[np.argmax(back)])


def effort_units(result: SimulationResult) -> tuple[str, ...]:
    """The unit of each column of the log's ``tau``: "N m" (revolute or continuous joint) or "N" (prismatic).

    From the result's robot (:meth:`mobman.core.model.MobileManipulator.actuated_units`; a paper-mode log
    holds the two wheel columns only), else, for a log of the two wheels, "N m" twice. Raises
    :class:`MobmanError` when the units cannot be known (a full-mode result loaded from a log saved without its
    robot: pass the robot's ``actuated_units()`` to :func:`summarize`).
    """
    n = int(result["tau"].shape[1])
    if result.has_robot:
        units = result.rebuilt_robot().actuated_units()
    elif n == 2:  # the wheels: revolute or continuous joints (mobman.description.loader requires it)
        units = (TORQUE_UNIT, TORQUE_UNIT)
    else:
        raise MobmanError(
            f"the units of the log's {n} effort columns are unknown (the log was saved without its robot): "
            "pass units=robot.actuated_units()"
        )
    if len(units) < n:
        raise MobmanError(f"the log has {n} effort columns, the robot {len(units)} actuated joints")
    return tuple(units[:n])


def peak_efforts(tau: FloatArray, units: Sequence[str]) -> dict[str, float | None]:
    """The largest |tau| [N m] over the columns of unit "N m" and [N] over those of unit "N", keyed by unit.

    None for a unit no column has, NaN for an empty log; ``tau`` is (N, n), ``units`` (n,).
    """
    if tau.ndim != 2 or tau.shape[1] != len(units):
        raise InputError(f"tau of shape {tau.shape} does not match {len(units)} units")
    unknown = sorted(set(units) - {TORQUE_UNIT, FORCE_UNIT})
    if unknown:
        raise InputError(f"unknown effort unit(s) {unknown}; expected {TORQUE_UNIT!r} or {FORCE_UNIT!r}")
    out: dict[str, float | None] = {}
    for unit in (TORQUE_UNIT, FORCE_UNIT):
        cols = [i for i, u in enumerate(units) if u == unit]
        if not cols:
            out[unit] = None
        else:
            out[unit] = float(np.abs(tau[:, cols]).max()) if len(tau) else float("nan")
    return out


def peaks_text(peaks: dict[str, float | None]) -> str:
    """The peaks as text, e.g. ``peak torque 5.8 N m, peak force 187.7 N`` (only the units that occur)."""
    names = {TORQUE_UNIT: "peak torque", FORCE_UNIT: "peak force"}
    return ", ".join(f"{names[u]} {p:.1f} {u}" for u, p in peaks.items() if p is not None)


@dataclass(frozen=True)
class RunSummary:
    """Numbers that tell how a coordinated run went.

    Attributes:
        final_error_m: |y_des - y| of Pr at the end [m].
        max_error_after_settle_m: largest Pr error after ``settle_time_s`` [m].
        rms_error_after_settle_m: RMS Pr error after ``settle_time_s`` [m].
        backward_motion_s: time P0 moved backward faster than 1 mm/s [s].
        backward_motion_start_s: when that started [s], or None.
        min_manipulability_ratio: smallest w / w_max over the run.
        final_manipulability_ratio: w / w_max at the end.
        peak_torque_nm: largest |tau| of the revolute and continuous joints (wheels, most arm joints) [N m].
        peak_force_n: largest |tau| of the prismatic joints (e.g. TIAGo's torso lift) [N]; None without one.
        ee_rms_error_after_settle_m: full mode: the end effector's RMS error after ``settle_time_s`` [m] (None in
            paper mode, whose arm is kinematic and tracks exactly).
        ee_max_error_after_settle_m: full mode: its largest error after ``settle_time_s`` [m].
        settle_shortened: whether the run was too short for the asked settling time, which became half the run.
        tracking: full mode: whether the end effector lost its path after ``settle_time_s`` (beyond
            :data:`TRACKING_TOLERANCE_M`, :func:`tracking_loss`).
        verdict: full mode: whether the run delivered its task, from its log (:func:`mobman.sim.verdict.run_verdict`,
            the line its record holds and ``mobman run`` prints); the summary's line ends with it.
    """

    name: str
    settle_time_s: float
    final_error_m: float
    max_error_after_settle_m: float
    rms_error_after_settle_m: float
    backward_motion_s: float
    backward_motion_start_s: float | None
    min_manipulability_ratio: float
    final_manipulability_ratio: float
    peak_torque_nm: float
    peak_force_n: float | None = None
    ee_rms_error_after_settle_m: float | None = None
    ee_max_error_after_settle_m: float | None = None
    settle_shortened: bool = False
    tracking: TrackingLoss | None = None
    verdict: str | None = None

    def as_dict(self) -> dict[str, Any]:
        """The fields by name, as a dict (units as the attributes)."""
        return asdict(self)

    def line(self) -> str:
        """The summary on one line: Pr errors [m], P0's backward motion [s], manipulability [%], peak efforts.

        A full-mode run's line starts with the end effector's errors, as ``mobman run`` prints them.
        """
        start = "" if self.backward_motion_start_s is None else f" from t = {self.backward_motion_start_s:.3f} s"
        after = f"after {self.settle_time_s:g} s" + (" (half the run)" if self.settle_shortened else "")
        if self.ee_rms_error_after_settle_m is not None:
            if self.verdict is not None:
                lost = f"; {self.verdict}"
            else:
                lost = "" if self.tracking is None or not self.tracking.lost else f"; {self.tracking.line()}"
            return (
                f"{self.name}: end effector RMS error {after} {self.ee_rms_error_after_settle_m:.3e} m (max "
                f"{self.ee_max_error_after_settle_m:.3e} m); Pr RMS error {self.rms_error_after_settle_m:.3e} m; "
                f"manipulability min {100 * self.min_manipulability_ratio:.2f} % of max; "
                + peaks_text({TORQUE_UNIT: self.peak_torque_nm, FORCE_UNIT: self.peak_force_n})
                + lost
            )
        return (
            f"{self.name}: Pr error final {self.final_error_m:.2e} m, max {after} "
            f"{self.max_error_after_settle_m:.2e} m; P0 backward for {self.backward_motion_s:.3f} s{start}; "
            f"manipulability min {100 * self.min_manipulability_ratio:.2f} % of max, "
            f"final {100 * self.final_manipulability_ratio:.3f} %; "
            + peaks_text({TORQUE_UNIT: self.peak_torque_nm, FORCE_UNIT: self.peak_force_n})
        )


def manipulability_ratio(result: SimulationResult) -> FloatArray:
    """The log's manipulability w over the run's reference w, per sample [1].

    The reference: :attr:`mobman.sim.record.RunInfo.max_manipulability`; for a log without a record, its largest w.
    """
    w = result["manipulability"]
    w_max = float(result.info.max_manipulability if result.info is not None else np.max(w))
    return np.asarray(w / w_max)


def summarize(
    result: SimulationResult,
    name: str | None = None,
    settle_time_s: float = 5.0,
    *,
    units: Sequence[str] | None = None,
) -> RunSummary:
    """The :class:`RunSummary` of a coordinated run; errors after ``settle_time_s`` [s].

    A run that ends before ``settle_time_s`` is judged on its second half (the summary says so). Full mode adds the end
    effector's errors (its line leads with them). ``units``: the unit of each ``tau`` column (default
    :func:`effort_units`), which splits the peak effort into a torque [N m] and a force [N].
    """
    peaks = peak_efforts(result["tau"], tuple(units) if units is not None else effort_units(result))
    peak_torque = peaks[TORQUE_UNIT]
    t = result.t
    shortened = bool(len(t)) and float(t[-1]) <= settle_time_s
    if shortened:
        settle_time_s = 0.5 * float(t[-1])
    err = np.linalg.norm(result["y_des"] - result["y"], axis=1)
    late = t >= settle_time_s
    ee_rms = ee_max = tracking = None
    if result.info is not None and result.info.mode == "full" and np.any(late):
        ee_err = np.linalg.norm(result["ee_des"] - result["ee"], axis=1)[late]
        ee_rms, ee_max = float(np.sqrt(np.mean(ee_err**2))), float(ee_err.max())
        tracking = tracking_loss(result, TRACKING_TOLERANCE_M, settle_time_s)
    back_s, back_start = backward_motion(t, result["v_p0"])
    info = result.info
    w = manipulability_ratio(result)
    return RunSummary(
        name=name or str(info.label.case if info is not None and info.label.case is not None else "run"),
        settle_time_s=settle_time_s,
        final_error_m=float(err[-1]),
        max_error_after_settle_m=float(err[late].max()) if np.any(late) else float("nan"),
        rms_error_after_settle_m=float(np.sqrt(np.mean(err[late] ** 2))) if np.any(late) else float("nan"),
        backward_motion_s=back_s,
        backward_motion_start_s=back_start,
        min_manipulability_ratio=float(w.min()),
        final_manipulability_ratio=float(w[-1]),
        peak_torque_nm=float("nan") if peak_torque is None else peak_torque,
        peak_force_n=peaks[FORCE_UNIT],
        ee_rms_error_after_settle_m=ee_rms,
        ee_max_error_after_settle_m=ee_max,
        settle_shortened=shortened,
        tracking=tracking,
        verdict=_verdict_line(result),
    )


def _verdict_line(result: SimulationResult) -> str | None:
    """A full-mode run's verdict from its log, with its record's tolerance; None without a robot to check."""
    info = result.info
    if info is None or info.mode != "full" or not result.has_robot:
        return None
    from mobman.sim.verdict import run_verdict  # the verdict reads this module's checks

    return run_verdict(result, info.options.tracking_tolerance_m).line()


#: A logged value counts as beyond its limit when it exceeds it by more than this, relative [1].
LIMIT_TOLERANCE = 1e-6


class LimitCheck(NamedTuple):
    """The logged run against a robot's limits (the check a user can redo from the log).

    Attributes:
        torque_violations, rate_violations, position_violations: logged samples with a joint of nu
            beyond its effort, velocity or position limit by more than :data:`LIMIT_TOLERANCE`.
        worst_torque_ratio, worst_rate_ratio: the largest |tau| / effort and |nu| / velocity limit over
            the run and the joints (1 = at the limit).
        worst_position_excess: the largest excursion beyond a position limit, as a fraction of the
            joint's range (0 when none, negative: the closest approach, inside).
        total: logged samples with any violation (a sample counts once, whatever it breaks).
    """

    torque_violations: int
    worst_torque_ratio: float
    rate_violations: int
    worst_rate_ratio: float
    position_violations: int
    worst_position_excess: float
    total: int


class LimitRatios(NamedTuple):
    """A full-mode log against a robot's limits, per logged sample and joint of nu, (N, n_nu) each.

    Attributes:
        torque: |tau| / effort limit [1] (0 where there is no limit).
        rate: |nu| / velocity limit [1] (0 where there is no limit).
        q: the joints' positions [rad or m].
        position_excess: the excursion beyond the nearer position limit as a share of the joint's range (negative:
            inside; -inf for a joint without position limits).
    """

    torque: FloatArray
    rate: FloatArray
    q: FloatArray
    position_excess: FloatArray


def limit_ratios(result: SimulationResult, limits: RobotLimits) -> LimitRatios:
    """The :class:`LimitRatios` of a full-mode log's ``tau``, ``nu`` and ``coords`` against ``limits``.

    A loaded result's robot is rebuilt from what was saved with it (:meth:`SimulationResult.rebuilt_robot`).
    """
    effort, velocity, lower, upper = limits.joints.arrays()
    robot = result.rebuilt_robot()
    q = result["coords"][:, robot.nu_v_indices]
    span = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    return LimitRatios(
        np.abs(result["tau"]) / effort, np.abs(result["nu"]) / velocity, q, np.maximum(q - upper, lower - q) / span
    )


def check_limits(result: SimulationResult, limits: RobotLimits, ratios: LimitRatios | None = None) -> LimitCheck:
    """Compare a full-mode log's ``tau``, ``nu`` and ``coords`` with ``limits``.

    ``ratios``: the log's :func:`limit_ratios` against ``limits``, when the caller has them already.
    """
    _, _, lower, upper = limits.joints.arrays()
    torque_ratio, rate_ratio, q, excess = limit_ratios(result, limits) if ratios is None else ratios
    tol = LIMIT_TOLERANCE
    torque = np.any(torque_ratio > 1.0 + tol, axis=1)
    rate = np.any(rate_ratio > 1.0 + tol, axis=1)
    position = np.any(q > upper + tol * np.abs(upper), axis=1) | np.any(q < lower - tol * np.abs(lower), axis=1)
    return LimitCheck(
        int(torque.sum()),
        float(torque_ratio.max(initial=0.0)),
        int(rate.sum()),
        float(rate_ratio.max(initial=0.0)),
        int(position.sum()),
        float(np.max(np.where(np.isfinite(excess), excess, -np.inf), initial=-np.inf)),
        int((torque | rate | position).sum()),
    )


class TrackingLoss(NamedTuple):
    """Whether, when and by how much the end effector left its path after the settling time.

    Attributes:
        tolerance_m: the distance from the path beyond which the path counts as lost [m].
        settle_s: the transient left out [s].
        first_time_s: the first logged time after ``settle_s`` with the error beyond the tolerance [s]; None: never.
        largest_m: the largest error after ``settle_s`` [m] (NaN without samples there).
    """

    tolerance_m: float
    settle_s: float
    first_time_s: float | None
    largest_m: float

    @property
    def lost(self) -> bool:
        """Whether the end effector left its path by more than the tolerance."""
        return self.first_time_s is not None

    def line(self) -> str:
        """One sentence: lost (when, by how much) or kept."""
        if self.lost:
            return (
                f"the end effector lost its path: first farther than {self.tolerance_m:g} m from it at "
                f"t = {self.first_time_s:.3f} s (after {self.settle_s:g} s), {self.largest_m:.3g} m at most"
            )
        return f"the end effector kept to its path within {self.tolerance_m:g} m after {self.settle_s:g} s"


def tracking_loss(
    result: SimulationResult, tolerance_m: float = TRACKING_TOLERANCE_M, settle_s: float = 2.0
) -> TrackingLoss:
    """:class:`TrackingLoss` of a run from its log (``ee`` against ``ee_des``; the samples after ``settle_s`` [s]).

    Raises:
        InputError: ``tolerance_m`` is not a finite number > 0.
    """
    tolerance = finite_float("tolerance_m", tolerance_m, positive=True)
    late = result.t >= settle_s
    error = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)[late]
    if not len(error):
        return TrackingLoss(tolerance, settle_s, None, float("nan"))
    beyond = np.flatnonzero(~(error <= tolerance))  # NaN counts as lost
    first = None if not len(beyond) else float(result.t[late][beyond[0]])
    return TrackingLoss(tolerance, settle_s, first, float(np.nanmax(error)) if np.isfinite(error).any() else math.inf)


class PathShortfall(NamedTuple):
    """How much of its path's command the limits took from the end effector (the limited laws' relaxation).

    Attributes:
        share: the share of the logged samples after the settling time whose end-effector command the law's QP
            relaxed by more than :data:`SHORTFALL_TOLERANCE` [1].
        largest: the largest relaxation over those samples, |Phi_e (u - u*)| [m/s^2] (torque interface) or
            [m/s] (velocity interface).
        unit: "m/s^2" or "m/s".
    """

    share: float
    largest: float
    unit: str

    def line(self) -> str:
        """One sentence: how often and by how much the limits held the end effector short of its path's command."""
        if self.share == 0.0:
            return f"the limits left the end effector's command whole (to {SHORTFALL_TOLERANCE:g} {self.unit})"
        return (
            f"the limits held the end effector short of its command in {100 * self.share:.1f} % of the samples, by "
            f"up to {self.largest:.3g} {self.unit}"
        )


#: A relaxation of the end effector's command counts above this [m/s^2 or m/s]: 1 mm/s (or mm/s^2), what a
#: localization fix's jump of a few millimetres asks of the end effector for a moment.
SHORTFALL_TOLERANCE = 1e-3


def path_shortfall(result: SimulationResult, settle_s: float) -> PathShortfall | None:
    """:class:`PathShortfall` of a limited full-mode run after ``settle_s`` [s]; None for a law without limits."""
    if "ee_relaxation_m_s2" not in result.log:
        return None
    late = result.t >= settle_s
    relax = np.asarray(result["ee_relaxation_m_s2"], dtype=float)[late]
    velocity = (
        result.info is not None and result.info.actuation is not None and result.info.actuation.mode == "velocity"
    )
    unit = "m/s" if velocity else "m/s^2"
    if not len(relax):
        return PathShortfall(0.0, 0.0, unit)
    over = relax > SHORTFALL_TOLERANCE
    return PathShortfall(float(over.mean()), float(relax.max()), unit)


class ClearanceCheck(NamedTuple):
    """The closest approaches of a logged run to its obstacles and to itself.

    Each minimum is over the pairs of one kind (:meth:`mobman.core.distances.DistanceModel.evaluate`) and
    the samples checked; a pair farther apart than ``influence_m`` is not measured, so it counts as at least
    ``influence_m``: a minimum equal to ``influence_m`` with its time None means no pair came within it.

    Attributes:
        platform_m, platform_t_s: the smallest signed distance of the platform footprint to an obstacle [m]
            (negative: they overlap) and when [s] (None: never within ``influence_m``).
        arm_m, arm_t_s: the same for the arm (and torso) parts against the obstacles [m], [s].
        self_m, self_t_s: the same for the self-collision pairs [m], [s].
        influence_m: the influence distance of the check [m].
        samples: how many logged samples were checked.
    """

    platform_m: float
    platform_t_s: float | None
    arm_m: float
    arm_t_s: float | None
    self_m: float
    self_t_s: float | None
    influence_m: float
    samples: int

    def line(self) -> str:
        """One line, e.g. ``clearance: platform -0.052 m (t = 3.41 s), arm 0.210 m (t = ...), self >= 0.3 m``."""
        parts = []
        for name, d, t in (("platform", self.platform_m, self.platform_t_s), ("arm", self.arm_m, self.arm_t_s),
                           ("self", self.self_m, self.self_t_s)):  # fmt: skip
            parts.append(f"{name} >= {d:g} m" if t is None else f"{name} {d:.3f} m (t = {t:.2f} s)")
        return "clearance: " + ", ".join(parts)


#: The kinds of :class:`mobman.core.distances.PairClearance` measured by :func:`clearance_check`, in its order.
_CLEARANCE_KINDS = ("footprint", "obstacle", "self")


def clearance_check(
    result: SimulationResult, world: World, *, every: int = 10, influence_m: float = 0.3
) -> ClearanceCheck:
    """The minimum clearances [m] of a full-mode run to the obstacles of ``world`` and to itself, and when [s].

    Every ``every``-th logged sample (and the last) is evaluated with
    :class:`mobman.core.distances.DistanceModel` (influence ``influence_m`` [m]; compiled when the distances' module
    is built, :func:`mobman.backends.native.distances.distance_model`), so a minimum between two checked samples is
    missed by at most the distance moved in between.
    """
    robot = result.rebuilt_robot()
    if not isinstance(every, int) or isinstance(every, bool) or every < 1:
        raise InputError(f"every must be a positive integer, got {every!r}")
    model = distance_model(robot, world.obstacles, DistanceOptions(influence_m=influence_m))  # compiled when built
    t, q, v = result.t, result["q"], result["v"]
    rows = sorted(set(range(0, len(t), every)) | {len(t) - 1})
    best: dict[str, tuple[float, float | None]] = {kind: (influence_m, None) for kind in _CLEARANCE_KINDS}
    for k in rows:
        for pair in model.evaluate(q[k], v[k]).pairs:  # every pair within influence_m
            if best[pair.kind][1] is None or pair.distance_m < best[pair.kind][0]:
                best[pair.kind] = (pair.distance_m, float(t[k]))
    (p, pt), (a, at), (s, st) = (best[kind] for kind in _CLEARANCE_KINDS)
    return ClearanceCheck(p, pt, a, at, s, st, influence_m, len(rows))
