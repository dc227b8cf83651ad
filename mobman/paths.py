"""Desired end-effector paths, answered one instant at a time.

A path source answers only "where is the target at t": ``sample(t)`` returns the position [m], velocity [m/s] and
acceleration [m/s^2] at time t [s]. The law asks about now only, so any source (a teleoperator, a sensor) fits the
same interface; a planner reads ahead only a path :func:`known_in_advance`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.core.orientation import OrientationSample, checked_orientation
from mobman.core.platform_plan import PlatformSample
from mobman.errors import InputError
from mobman.se2 import rotate_xy


class PathSample(NamedTuple):
    """Target position [m], velocity [m/s] and acceleration [m/s^2] at one instant, each (dims,).

    A named tuple (cheap to build once per control period). ``orientation``: the hand's target orientation for a pose
    path (:mod:`mobman.pose_paths`), None when it is free. ``platform``: Pr's planned motion (:mod:`mobman.planning`),
    which the law then follows instead of the end effector; None without a plan.
    """

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    orientation: OrientationSample | None = None
    platform: PlatformSample | None = None


@runtime_checkable
class PathSource(Protocol):
    """Anything with ``sample(t) -> PathSample``."""

    def sample(self, t: float) -> PathSample:
        """The target's position [m], velocity [m/s] and acceleration [m/s^2] at time ``t`` [s]."""
        ...


Vec = tuple[float, ...]


class FloatPath:
    """Base of the paths whose maths is written in plain floats.

    :meth:`sample_tuple` defines the path and :meth:`sample` wraps it in arrays, so inner loops in floats skip the
    arrays (see :func:`float_sampler`).
    """

    def sample_tuple(self, t: float) -> tuple[Vec, Vec, Vec]:
        """(position, velocity, acceleration) at time t [s] as tuples of floats."""
        raise NotImplementedError

    def sample(self, t: float) -> PathSample:
        """:meth:`sample_tuple` at time ``t`` [s] as a :class:`PathSample` of arrays [m, m/s, m/s^2]."""
        p, v, a = self.sample_tuple(t)
        return PathSample(np.array(p), np.array(v), np.array(a))


@dataclass(frozen=True)
class LinePath(FloatPath):
    """Straight line at constant speed: p(t) = start + speed t (cos a, sin a).

    Attributes:
        start_m: start point (x, y) in the world [m].
        angle_rad: direction of motion from the world X axis [rad].
        speed_m_s: speed along the line [m/s] (> 0).
    """

    start_m: tuple[float, float]
    angle_rad: float
    speed_m_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_m", tuple(float(x) for x in finite_array("line start_m", self.start_m, (2,))))
        finite_float("line angle_rad", self.angle_rad)
        finite_float("line speed_m_s", self.speed_m_s, positive=True)

    def sample_tuple(self, t: float) -> tuple[Vec, Vec, Vec]:
        """The line's point [m] at ``t`` [s], its constant velocity [m/s] and zero acceleration, as float tuples."""
        cx, sy = math.cos(self.angle_rad), math.sin(self.angle_rad)
        d, v = self.speed_m_s * t, self.speed_m_s
        return (self.start_m[0] + d * cx, self.start_m[1] + d * sy), (v * cx, v * sy), (0.0, 0.0)


@dataclass(frozen=True)
class CallbackPath:
    """A path given by a function ``f(t) -> (position, velocity, acceleration)``.

    Each returned vector must have ``dims`` finite entries; anything else
    raises :class:`InputError` naming the time. ``known_in_advance``: the function is a fixed path, not one that
    unfolds as it is sampled (an online source), so a run may check it before it starts
    (:mod:`mobman.sim.feasibility`).
    """

    function: Callable[[float], tuple[FloatArray, FloatArray, FloatArray]]
    dims: int = 2
    known_in_advance: bool = False

    def sample(self, t: float) -> PathSample:
        """The function's (position [m], velocity [m/s], acceleration [m/s^2]) at ``t`` [s], each checked."""
        try:
            p, v, a = self.function(t)
        except (TypeError, ValueError) as exc:
            raise InputError(
                f"path callback must return (position, velocity, acceleration) at t = {t:.6g} s: {exc}"
            ) from None
        return PathSample(
            checked_vector("position", p, self.dims, t),
            checked_vector("velocity", v, self.dims, t),
            checked_vector("acceleration", a, self.dims, t),
        )


def checked_vector(name: str, value: object, dims: int, t: float) -> FloatArray:
    """``value`` as a finite (dims,) float array, or :class:`InputError` naming ``name`` and ``t``."""
    arr = np.asarray(value, dtype=float) if value is not None else np.array([])
    if arr.shape != (dims,):
        raise InputError(f"path {name} at t = {t:.6g} s must have shape ({dims},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"path {name} at t = {t:.6g} s is not finite: {arr}")
    return arr


def checked_sample(source: PathSource, t: float, dims: int) -> PathSample:
    """``source.sample(t)`` with every vector checked for shape and finiteness."""
    if isinstance(source, FloatPath):
        p, v, a = source.sample_tuple(t)
        if _valid_float_sample(p, v, a, dims):
            return PathSample(np.array(p), np.array(v), np.array(a))
    return _checked(type(source).__name__, source.sample(t), t, dims)


def _checked(source_name: str, s: object, t: float, dims: int) -> PathSample:
    if not isinstance(s, PathSample):
        raise InputError(f"path source {source_name}.sample({t:.6g}) must return a PathSample, got {type(s).__name__}")
    p, v, a = s.position, s.velocity, s.acceleration
    if (
        isinstance(p, np.ndarray)
        and isinstance(v, np.ndarray)
        and isinstance(a, np.ndarray)
        and p.shape == v.shape == a.shape == (dims,)
        and p.dtype == v.dtype == a.dtype == np.float64
        and math.isfinite(float(p.sum() + v.sum() + a.sum()))
    ):
        if s.orientation is None:
            return s  # the common case, checked in one go; anything else gets a precise message below
        return s._replace(orientation=checked_orientation(s.orientation, t))
    return PathSample(
        checked_vector("position", s.position, dims, t),
        checked_vector("velocity", s.velocity, dims, t),
        checked_vector("acceleration", s.acceleration, dims, t),
        None if s.orientation is None else checked_orientation(s.orientation, t),
    )


def float_sampler(source: PathSource, dims: int) -> Callable[[float], tuple[Vec, Vec, Vec]]:
    """``t -> (position, velocity, acceleration)`` as float sequences, for inner loops in plain floats.

    The samples get :func:`checked_sample`'s checks and messages (a :class:`FloatPath` skips the arrays).
    """
    name = type(source).__name__
    if isinstance(source, FloatPath):
        fast = source.sample_tuple

        def sample_float_path(t: float) -> tuple[Vec, Vec, Vec]:
            p, v, a = fast(t)
            if _valid_float_sample(p, v, a, dims):
                return p, v, a
            return _as_lists(_checked(name, source.sample(t), t, dims))

        return sample_float_path

    def sample_any(t: float) -> tuple[Vec, Vec, Vec]:
        return _as_lists(_checked(name, source.sample(t), t, dims))

    return sample_any


def _valid_float_sample(p: Vec, v: Vec, a: Vec, dims: int) -> bool:
    """Whether a float sample has the right length and every entry finite.

    One sum checks them all: NaN and inf propagate; a finite sample whose sum overflows takes the general check instead.
    """
    return len(p) == len(v) == len(a) == dims and math.isfinite(sum(p) + sum(v) + sum(a))


def _as_lists(s: PathSample) -> tuple[Vec, Vec, Vec]:
    return tuple(s.position.tolist()), tuple(s.velocity.tolist()), tuple(s.acceleration.tolist())


def _planar_or_spatial(name: str, value: object) -> FloatArray:
    arr = finite_array(name, value, (None,))
    if arr.shape not in ((2,), (3,)):
        raise InputError(f"{name} must have 2 or 3 entries (x, y[, z]) [m], got {arr.shape}")
    return arr


@dataclass(frozen=True)
class CirclePath(FloatPath):
    """Circle at constant speed, starting at ``start_m`` and turning counter-clockwise (or clockwise).

    p(t) = c + R (cos(a0 + s w t), sin(a0 + s w t)), w = speed / R, s = +1 (ccw) or -1 (cw),
    where the centre c lies ``radius_m`` from the start, to the left of ``start_heading_rad``
    for ccw. A third coordinate (height) of ``start_m`` is kept constant.

    Attributes:
        start_m: start point (x, y[, z]) [m].
        radius_m: radius [m] (> 0).
        speed_m_s: speed along the circle [m/s] (> 0).
        start_heading_rad: direction of motion at the start [rad].
        clockwise: turn clockwise instead.
    """

    start_m: tuple[float, ...]
    radius_m: float
    speed_m_s: float
    start_heading_rad: float = math.pi / 2.0
    clockwise: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_m", tuple(float(x) for x in _planar_or_spatial("circle start_m", self.start_m)))
        finite_float("circle radius_m", self.radius_m, positive=True)
        finite_float("circle speed_m_s", self.speed_m_s, positive=True)
        finite_float("circle start_heading_rad", self.start_heading_rad)

    def sample_tuple(self, t: float) -> tuple[Vec, Vec, Vec]:
        """The circle's point [m], velocity [m/s] and acceleration [m/s^2] at time ``t`` [s], as float tuples."""
        s = -1.0 if self.clockwise else 1.0
        r, w = self.radius_m, self.speed_m_s / self.radius_m
        h = self.start_heading_rad
        cx, cy = self.start_m[0] - r * s * math.sin(h), self.start_m[1] + r * s * math.cos(h)
        a = h - s * math.pi / 2.0 + s * w * t  # polar angle of the point seen from the centre
        ca, sa = math.cos(a), math.sin(a)
        return _tuple_with_height(
            self.start_m,
            (cx + r * ca, cy + r * sa),
            (-s * r * w * sa, s * r * w * ca),
            (-r * w * w * ca, -r * w * w * sa),
        )


#: Time a default shape takes to trace once [s]: the default duration of a run
#: (:attr:`mobman.sim.options.SimulationOptions.duration_s`), so that a default run shows the whole shape.
SHAPE_PERIOD_S = 10.0


@dataclass(frozen=True)
class FigureEightPath(FloatPath):
    """A figure eight (lemniscate of Gerono) through ``start_m``, traced in ``period_s``.

    p(t) = start + (A sin(w t), (A/2) sin(2 w t)) rotated by ``angle_rad``, w = 2 pi / period.
    Its speed is A w sqrt(cos^2(w t) + cos^2(2 w t)): sqrt(2) A w at the crossing (the fastest), down to
    0.66 A w, on average 0.97 A w (one eight is 6.097 A long).

    Attributes:
        start_m: the crossing point (x, y[, z]) [m], where the path starts.
        half_width_m: A, half the length of the eight [m] (> 0).
        period_s: time for one eight [s] (> 0).
        angle_rad: orientation of the eight's long axis [rad].
    """

    start_m: tuple[float, ...]
    half_width_m: float
    period_s: float
    angle_rad: float = math.pi / 2.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "start_m", tuple(float(x) for x in _planar_or_spatial("figure-eight start_m", self.start_m))
        )
        finite_float("figure-eight half_width_m", self.half_width_m, positive=True)
        finite_float("figure-eight period_s", self.period_s, positive=True)
        finite_float("figure-eight angle_rad", self.angle_rad)

    @classmethod
    def at_speed(
        cls,
        start_m: tuple[float, ...],
        speed_m_s: float,
        period_s: float = SHAPE_PERIOD_S,
        angle_rad: float = math.pi / 2.0,
    ) -> FigureEightPath:
        """The eight traced once in ``period_s`` [s] whose velocity amplitude A w is ``speed_m_s`` / 2 [m/s].

        Its speed then runs from 0.33 ``speed_m_s`` to 0.71 ``speed_m_s`` (at the crossing), 0.49 ``speed_m_s``
        on average, whatever the period: A = ``speed_m_s`` ``period_s`` / (4 pi) [m] (0.80 m at 1 m/s in
        10 s). A shorter period traces a smaller eight at the same speeds.
        """
        speed = finite_float("figure-eight speed_m_s", speed_m_s, positive=True)
        period = finite_float("figure-eight period_s", period_s, positive=True)
        return cls(start_m, speed * period / (4.0 * math.pi), period, angle_rad)

    def sample_tuple(self, t: float) -> tuple[Vec, Vec, Vec]:
        """The eight's point [m], velocity [m/s] and acceleration [m/s^2] at time ``t`` [s], as float tuples."""
        a, w = self.half_width_m, 2.0 * math.pi / self.period_s
        s1, c1, s2, c2 = math.sin(w * t), math.cos(w * t), math.sin(2.0 * w * t), math.cos(2.0 * w * t)
        lp = (a * s1, 0.5 * a * s2)
        lv = (a * w * c1, a * w * c2)
        la = (-a * w * w * s1, -2.0 * a * w * w * s2)
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        px, py = rotate_xy(c, s, *lp)
        return _tuple_with_height(
            self.start_m,
            (self.start_m[0] + px, self.start_m[1] + py),
            rotate_xy(c, s, *lv),
            rotate_xy(c, s, *la),
        )


def _tuple_with_height(start: Vec, p: Vec, v: Vec, a: Vec) -> tuple[Vec, Vec, Vec]:
    """The planar sample (p, v, a), with the start's constant height appended for a spatial path."""
    if len(start) == 2:
        return p, v, a
    return (*p, start[2]), (*v, 0.0), (*a, 0.0)


def _with_height(start: Vec, p: FloatArray, v: FloatArray, a: FloatArray) -> PathSample:
    """As :func:`_tuple_with_height`, for array samples."""
    if len(start) == 2:
        return PathSample(p, v, a)
    return PathSample(np.append(p, start[2]), np.append(v, 0.0), np.append(a, 0.0))


class SplinePath:
    """A smooth path through waypoints: a C2 cubic spline in time, at rest at the first and last waypoint.

    The waypoints are reached at the given times; before the first time the
    path holds the first point, after the last time the last point.

    Args:
        times_s: strictly increasing times (K,) [s], K >= 2.
        waypoints_m: (K, 2) or (K, 3) points [m].
    """

    def __init__(self, times_s: ArrayLike, waypoints_m: ArrayLike):
        t = finite_array("spline times_s", times_s, (None,))
        pts = finite_array("spline waypoints_m", waypoints_m, (None, None))
        if t.size < 2 or pts.shape[0] != t.size or pts.shape[1] not in (2, 3):
            raise InputError(f"spline needs K >= 2 times and (K, 2) or (K, 3) waypoints, got {t.shape} and {pts.shape}")
        if np.any(np.diff(t) <= 0):
            raise InputError(f"spline times_s must be strictly increasing, got {t}")
        from scipy.interpolate import CubicSpline

        self.times_s = t
        self.waypoints_m = pts
        self._spline = CubicSpline(t, pts, axis=0, bc_type="clamped")
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)

    def sample(self, t: float) -> PathSample:
        """The spline's position [m], velocity [m/s] and acceleration [m/s^2] at ``t`` [s]; at rest beyond its ends."""
        tc = min(max(t, float(self.times_s[0])), float(self.times_s[-1]))
        if tc != t:
            z = np.zeros(self.waypoints_m.shape[1])
            return PathSample(np.asarray(self._spline(tc)), z, z.copy())
        return PathSample(np.asarray(self._spline(t)), np.asarray(self._d1(t)), np.asarray(self._d2(t)))


class OnlinePath:
    """A simulated teleoperator: a smooth random path from a seed, known only up to now.

    The target's acceleration is a sum of ``n_modes`` random sinusoids per axis
    (frequencies up to ``max_frequency_hz``), scaled so that the target's speed
    stays near ``speed_m_s``; its velocity and position are their exact
    integrals. The simulator only calls ``sample(t)`` at the current time, so
    nothing of the future is used. The same seed gives the same path.

    Args:
        start_m: start point (x, y[, z]) [m]; a height is kept constant.
        speed_m_s: typical speed [m/s] (> 0).
        heading_rad: mean direction of travel [rad].
        seed: random seed.
        max_frequency_hz: highest frequency of the wandering [Hz] (> 0).
        wander_m_s: amplitude of the velocity wandering around the mean [m/s] (>= 0).
    """

    def __init__(
        self,
        start_m: ArrayLike,
        speed_m_s: float = 0.3,
        heading_rad: float = math.pi / 2.0,
        seed: int = 0,
        *,
        max_frequency_hz: float = 0.15,
        wander_m_s: float | None = None,
        n_modes: int = 4,
    ):
        self.start_m = _planar_or_spatial("online start_m", start_m)
        self.speed_m_s = finite_float("online speed_m_s", speed_m_s, positive=True)
        heading = finite_float("online heading_rad", heading_rad)
        fmax = finite_float("online max_frequency_hz", max_frequency_hz, positive=True)
        wander = (
            0.5 * self.speed_m_s
            if wander_m_s is None
            else finite_float("online wander_m_s", wander_m_s, nonnegative=True)
        )
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError("the online path's {seed} must be an integer >= 0, got " + repr(seed),
                             options={"seed": None})  # fmt: skip
        rng = np.random.default_rng(seed)
        self._mean_velocity = self.speed_m_s * np.array([math.cos(heading), math.sin(heading)])
        self._omega = 2.0 * math.pi * rng.uniform(0.2 * fmax, fmax, size=(2, n_modes))
        self._phase = rng.uniform(0.0, 2.0 * math.pi, size=(2, n_modes))
        amp = rng.uniform(0.5, 1.0, size=(2, n_modes))
        self._amp = wander * amp / amp.sum(axis=1, keepdims=True)  # velocity amplitude per mode [m/s]
        # velocity v(t) = mean + sum amp (sin(w t + ph) - sin(ph)): starts at the mean velocity
        self.seed = seed

    def sample(self, t: float) -> PathSample:
        """The target's position [m], velocity [m/s] and acceleration [m/s^2] at ``t`` [s], in closed form."""
        w, ph, amp = self._omega, self._phase, self._amp
        vel = self._mean_velocity + np.sum(amp * (np.sin(w * t + ph) - np.sin(ph)), axis=1)
        acc = np.sum(amp * w * np.cos(w * t + ph), axis=1)
        pos = (
            np.asarray(self.start_m[:2])
            + self._mean_velocity * t
            + np.sum(amp * ((np.cos(ph) - np.cos(w * t + ph)) / w - np.sin(ph) * t), axis=1)
        )
        return _with_height(tuple(self.start_m), pos, vel, acc)


class WigglePath:
    """A path with a fast sinusoidal component added, as a hand's tremor or a sensor's oscillation.

    The path is::

        p(t) = p_base(t) + A sin(2 pi f t) d,   d a unit direction (planar, in the world frame)

    Args:
        base: the slow path.
        amplitude_m: A [m] (>= 0).
        frequency_hz: f [Hz] (> 0).
        direction: d, (x, y) (normalized here; default +X).
    """

    def __init__(self, base: PathSource, amplitude_m: float, frequency_hz: float, direction: ArrayLike = (1.0, 0.0)):
        self.base = base
        self.amplitude_m = finite_float("wiggle amplitude_m", amplitude_m, nonnegative=True)
        self.frequency_hz = finite_float("wiggle frequency_hz", frequency_hz, positive=True)
        d = finite_array("wiggle direction", direction, (2,))
        norm = float(np.linalg.norm(d))
        if norm == 0.0:
            raise InputError("wiggle direction must not be zero")
        self.direction = d / norm

    def sample(self, t: float) -> PathSample:
        """The base's sample at ``t`` [s] plus the sinusoid and its two derivatives [m, m/s, m/s^2]."""
        s = self.base.sample(t)
        w = 2.0 * math.pi * self.frequency_hz
        a, d = self.amplitude_m, np.zeros(len(s.position))
        d[:2] = self.direction
        return s._replace(
            position=s.position + a * math.sin(w * t) * d,
            velocity=s.velocity + a * w * math.cos(w * t) * d,
            acceleration=s.acceleration - a * w * w * math.sin(w * t) * d,
        )  # a base pose path's orientation is kept


class StepPath:
    """A path whose target jumps by ``offset_m`` at ``time_s``.

    The velocity and acceleration are the base's: a step is what a sensor reports when the tracked object is re-detected
    elsewhere.

    Args:
        base: the path before and (shifted) after the step.
        offset_m: the jump (x, y[, z]) [m].
        time_s: when it happens [s] (>= 0).
    """

    def __init__(self, base: PathSource, offset_m: ArrayLike, time_s: float):
        self.base = base
        self.offset_m = _planar_or_spatial("step offset_m", offset_m)
        self.time_s = finite_float("step time_s", time_s, nonnegative=True)

    def sample(self, t: float) -> PathSample:
        """The base's sample at ``t`` [s], its position shifted by ``offset_m`` [m] from ``time_s`` on."""
        s = self.base.sample(t)
        if t < self.time_s:
            return s
        if len(self.offset_m) != len(s.position):
            raise InputError(f"step offset_m has {len(self.offset_m)} entries, the path {len(s.position)}")
        return s._replace(position=s.position + self.offset_m)  # a base pose path's orientation is kept


def known_in_advance(path: object) -> bool:
    """Whether ``path`` is fixed in advance (mobman's paths but the online one, or marked ``known_in_advance``)."""
    known = isinstance(path, (FloatPath, SplinePath, StepPath, WigglePath))
    return known or bool(getattr(path, "known_in_advance", False))
