"""The distribution figure of a full-mode sweep: the end-effector error [m] against each varied parameter.

It shows binned medians and 95th percentiles, and (random sampling) the error's empirical CDF.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mobman.studies.sweep.schema import SPECS
from mobman.studies.sweep.stats import EE_METRIC, metric_values, quantiles, sensitivity

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

_Rows = Sequence[Mapping[str, Any]]
#: Marker colours of the runs by outcome.
_OUTCOME_COLOURS = {"within limits": "tab:blue", "limits broken": "tab:orange"}
_UNITS = {p.name: p.label for p in SPECS["full"]}


def plot_distribution(
    rows: _Rows, path: str | Path, *, parameters: Sequence[str], random: bool, title: str = "sweep"
) -> Path:
    """Draw the end-effector RMS error after settling [m] against each of ``parameters``; return ``path``.

    One panel each: the runs as dots coloured by outcome, the binned median and 95th percentile as lines, failed runs as
    grey crosses along the top; and, when ``random``, the error's empirical CDF.
    """
    p = Path(path)
    fig, axes = _figure(len(parameters) + (1 if random or not parameters else 0))
    for ax, name in zip(axes, parameters):
        _sensitivity_panel(ax, rows, name)
    if random or not parameters:
        _cdf_panel(axes[len(parameters)], rows)
    for ax in axes[len(parameters) + (1 if random or not parameters else 0) :]:
        ax.set_visible(False)
    n_failed = sum(1 for r in rows if r.get("status") != "ok")
    failed = f", {n_failed} failed" if n_failed else ""
    fig.suptitle(f"{title}: end-effector RMS error after settling ({len(rows)} runs{failed})", fontsize=11)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=130)
    return p


def _figure(n_panels: int) -> tuple[Figure, list[Axes]]:
    """An Agg figure with ``n_panels`` axes, at most three per row [in]."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n_cols = min(3, max(1, n_panels))
    n_rows = -(-max(1, n_panels) // n_cols)
    fig = Figure(figsize=(4.3 * n_cols + 0.4, 3.5 * n_rows + 0.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, n_cols, squeeze=False).ravel()
    return fig, list(axes)


def _sensitivity_panel(ax: Axes, rows: _Rows, name: str) -> None:
    """The runs' error [m] over parameter ``name``, coloured by outcome, with binned median and p95."""
    for outcome, colour in _OUTCOME_COLOURS.items():
        group = [r for r in rows if r.get("outcome") == outcome]
        x, y = metric_values(group, EE_METRIC, name)
        if x.size:
            ax.scatter(x, y, s=12, color=colour, alpha=0.7, linewidths=0, label=f"{outcome} ({x.size})")
    sens = sensitivity(rows, name)
    if sens.bins:
        centres = [0.5 * (b.low + b.high) for b in sens.bins]
        ax.plot(centres, [b.stats.median for b in sens.bins], "-o", color="black", ms=3, lw=1.2, label="median")
        ax.plot(centres, [b.stats.p95 for b in sens.bins], "--", color="black", lw=1.0, label="95th percentile")
    _failed_marks(ax, rows, name)
    _log_if_spread(ax, metric_values(rows, EE_METRIC)[1], "y")
    ax.set_xlabel(_UNITS.get(name, name))
    ax.set_ylabel("EE RMS error after settling [m]")
    rho = sens.rank_correlation
    ax.set_title(f"Spearman rho {rho:+.2f}" if np.isfinite(rho) else "Spearman rho n/a (too few points)", fontsize=9)
    ax.legend(fontsize=7, loc="best")


def _failed_marks(ax: Axes, rows: _Rows, name: str) -> None:
    """Failed runs as grey crosses at the top of the panel, at their value of parameter ``name``."""
    bad = [float(r[name]) for r in rows if r.get("status") != "ok" and r.get(name) is not None]
    if bad:
        ax.plot(bad, [1.0] * len(bad), "x", color="0.4", transform=ax.get_xaxis_transform(), label="failed")


def _cdf_panel(ax: Axes, rows: _Rows) -> None:
    """The empirical CDF of the error [m] over the ``ok`` runs, with its median and 95th percentile marked."""
    _, y = metric_values(rows, EE_METRIC)
    if y.size:
        ys = np.sort(y)
        ax.step(ys, np.arange(1, ys.size + 1) / ys.size, where="post", color="tab:blue")
        q = quantiles(ys)
        for value, label, style in ((q.median, "median", "-"), (q.p95, "95th percentile", "--")):
            ax.axvline(value, color="black", ls=style, lw=1.0, label=f"{label} {value:.3g} m")
        ax.legend(fontsize=7, loc="lower right")
    _log_if_spread(ax, y, "x")
    ax.set_xlabel("EE RMS error after settling [m]")
    ax.set_ylabel("share of runs")
    ax.set_ylim(0.0, 1.02)
    ax.set_title("empirical CDF", fontsize=9)


def _log_if_spread(ax: Axes, values: np.ndarray, axis: str) -> None:
    """A log scale on ``axis`` ("x" or "y") when the positive ``values`` span more than a factor of 20."""
    pos = values[values > 0]
    if pos.size and pos.max() > 20.0 * pos.min():
        (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
