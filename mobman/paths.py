"""Desired end-effector paths, answered one instant at a time.

A path source answers only "where is the target now": ``sample(t)`` returns
the position [m], velocity [m/s] and acceleration [m/s^2] at time t [s]. The
simulator never asks about the future, so any source (a teleoperator, a
sensor) fits the same interface.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from mobman._validation import finite_array, finite_float
from mobman.errors import InputError
from mobman.model import FloatArray


@dataclass(frozen=True)
class PathSample:
    """Target position [m], velocity [m/s] and acceleration [m/s^2] at one instant, each (dims,)."""

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray


@runtime_checkable
class PathSource(Protocol):
    """Anything with ``sample(t) -> PathSample``."""

    def sample(self, t: float) -> PathSample: ...


@dataclass(frozen=True)
class LinePath:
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

    def sample(self, t: float) -> PathSample:
        u = np.array([math.cos(self.angle_rad), math.sin(self.angle_rad)])
        return PathSample(
            position=np.asarray(self.start_m) + self.speed_m_s * t * u,
            velocity=self.speed_m_s * u,
            acceleration=np.zeros(2),
        )


@dataclass(frozen=True)
class CallbackPath:
    """A path given by a function ``f(t) -> (position, velocity, acceleration)``.

    Each returned vector must have ``dims`` finite entries; anything else
    raises :class:`InputError` naming the time.
    """

    function: Callable[[float], tuple[FloatArray, FloatArray, FloatArray]]
    dims: int = 2

    def sample(self, t: float) -> PathSample:
        try:
            p, v, a = self.function(t)
        except (TypeError, ValueError) as exc:
            raise InputError(
                f"path callback must return (position, velocity, acceleration) at t = {t:.6g} s: {exc}"
            ) from None
        return PathSample(
            *(
                checked_vector(name, x, self.dims, t)
                for name, x in (("position", p), ("velocity", v), ("acceleration", a))
            )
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
    s = source.sample(t)
    if not isinstance(s, PathSample):
        raise InputError(
            f"path source {type(source).__name__}.sample({t:.6g}) must return a PathSample, got {type(s).__name__}"
        )
    return PathSample(
        checked_vector("position", s.position, dims, t),
        checked_vector("velocity", s.velocity, dims, t),
        checked_vector("acceleration", s.acceleration, dims, t),
    )
