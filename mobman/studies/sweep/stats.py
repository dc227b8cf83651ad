"""Distribution numbers of a sweep's table.

Quantiles of a metric over the ``ok`` runs, and its sensitivity to each varied parameter (binned quantiles and a rank
correlation).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mobman._types import FloatArray
from mobman.errors import InputError

#: The metric the distribution figure and the summary describe first: end-effector RMS error after settling [m].
EE_METRIC = "ee_rms_after_settle_m"

_Rows = Sequence[Mapping[str, Any]]


@dataclass(frozen=True)
class Quantiles:
    """Median, 95th percentile and worst (largest) value of a metric over ``n`` runs [unit of the metric]."""

    n: int
    median: float
    p95: float
    worst: float

    def as_dict(self) -> dict[str, float | int]:
        """The count and the three quantiles by name (the quantiles in the metric's unit)."""
        return {"n": self.n, "median": self.median, "p95": self.p95, "worst": self.worst}


def quantiles(values: Sequence[float] | FloatArray) -> Quantiles:
    """:class:`Quantiles` of ``values`` (linear interpolation between order statistics; NaN when empty)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return Quantiles(0, math.nan, math.nan, math.nan)
    return Quantiles(int(x.size), float(np.median(x)), float(np.percentile(x, 95.0)), float(x.max()))


def metric_values(rows: _Rows, metric: str, parameter: str | None = None) -> tuple[FloatArray, FloatArray]:
    """``(parameter values, metric values)`` of the ``ok`` rows with a finite metric.

    The first array is empty when ``parameter`` is None.
    """
    ok = [r for r in rows if r.get("status") == "ok" and _finite(r.get(metric))]
    y = np.array([float(r[metric]) for r in ok], dtype=float)
    x = np.array([float(r[parameter]) for r in ok], dtype=float) if parameter is not None else np.zeros(0)
    return x, y


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def rank_correlation(x: FloatArray, y: FloatArray) -> float:
    """Spearman's rank correlation of ``x`` and ``y`` (ties get their mean rank).

    NaN with fewer than three pairs or a constant variable.
    """
    if x.shape != y.shape:
        raise InputError(f"x and y must have the same shape, got {x.shape} and {y.shape}")
    if x.size < 3:
        return math.nan
    rx, ry = _ranks(x), _ranks(y)
    if np.ptp(rx) == 0.0 or np.ptp(ry) == 0.0:
        return math.nan
    return float(np.corrcoef(rx, ry)[0, 1])


def _ranks(x: FloatArray) -> FloatArray:
    """Ranks 0..n-1 of ``x``, tied values sharing their mean rank."""
    order = np.argsort(x, kind="stable")
    ranks = np.empty(x.size)
    ranks[order] = np.arange(x.size, dtype=float)
    values, inverse = np.unique(x, return_inverse=True)
    if values.size < x.size:
        sums = np.bincount(inverse, weights=ranks)
        ranks = (sums / np.bincount(inverse))[inverse]
    return ranks


@dataclass(frozen=True)
class Bin:
    """The runs whose parameter lies in ``[low, high]`` [unit of the parameter] and their metric's quantiles."""

    low: float
    high: float
    stats: Quantiles


@dataclass(frozen=True)
class Sensitivity:
    """How a metric depends on one parameter.

    Attributes:
        parameter, metric: the names.
        bins: quantiles of the metric in bins of the parameter (each distinct value of a grid axis, else
            equal-count bins of a random axis), in increasing parameter order.
        rank_correlation: Spearman's rho of the metric against the parameter (+1: grows with it).
        slope: least-squares slope of the metric over the parameter alone [metric unit / parameter unit].
        joint_slope: its coefficient in one least-squares fit of the metric on all the varied parameters
            together (the others' effects taken out) [metric unit / parameter unit]; equal to ``slope``
            when it is computed for one parameter alone.
    """

    parameter: str
    metric: str
    bins: tuple[Bin, ...]
    rank_correlation: float
    slope: float
    joint_slope: float = math.nan

    @property
    def median_change(self) -> float:
        """The median of the last bin minus that of the first [metric unit]: the change across the range."""
        return self.bins[-1].stats.median - self.bins[0].stats.median if self.bins else math.nan


def sensitivity(rows: _Rows, parameter: str, metric: str = EE_METRIC, n_bins: int = 5) -> Sensitivity:
    """The :class:`Sensitivity` of ``metric`` to ``parameter`` over the ``ok`` rows.

    A parameter with at most ``n_bins`` distinct values gets one bin per value, else ``n_bins`` bins of (nearly) equal
    counts.
    """
    if n_bins < 1:
        raise InputError(f"n_bins must be >= 1, got {n_bins}")
    x, y = metric_values(rows, metric, parameter)
    bins: list[Bin] = []
    distinct = np.unique(x)
    if distinct.size <= n_bins:
        bins = [Bin(float(v), float(v), quantiles(y[x == v])) for v in distinct]
    else:
        order = np.argsort(x, kind="stable")
        for chunk in np.array_split(order, n_bins):
            bins.append(Bin(float(x[chunk].min()), float(x[chunk].max()), quantiles(y[chunk])))
    slope = float(np.polyfit(x, y, 1)[0]) if distinct.size >= 2 else math.nan
    return Sensitivity(parameter, metric, tuple(bins), rank_correlation(x, y), slope, slope)


def sensitivities(rows: _Rows, parameters: Sequence[str], metric: str = EE_METRIC) -> dict[str, Sensitivity]:
    """The :class:`Sensitivity` of ``metric`` to each of ``parameters``.

    Their ``joint_slope`` are the slopes of one joint least-squares fit on all of them.
    """
    joint = joint_slopes(rows, parameters, metric)
    return {name: dataclasses.replace(sensitivity(rows, name, metric), joint_slope=joint[name]) for name in parameters}


def joint_slopes(rows: _Rows, parameters: Sequence[str], metric: str = EE_METRIC) -> dict[str, float]:
    """The coefficients of the least-squares fit ``metric ~ c + sum_k b_k parameter_k`` over the ``ok`` rows.

    The slopes are in [metric unit / parameter unit]; all are NaN when the fit is underdetermined.
    """
    ok = [r for r in rows if r.get("status") == "ok" and _finite(r.get(metric))]
    if len(ok) <= len(parameters):
        return dict.fromkeys(parameters, math.nan)
    design = np.array([[1.0, *(float(r[p]) for p in parameters)] for r in ok])
    y = np.array([float(r[metric]) for r in ok])
    coef, _, rank, _ = np.linalg.lstsq(design, y, rcond=None)
    if rank < design.shape[1]:
        return dict.fromkeys(parameters, math.nan)
    return {p: float(c) for p, c in zip(parameters, coef[1:])}
