"""The overview figure of a sweep: how long P0 moves backward [s] over path angle and Pr location."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.collections import Collection
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    from mobman._types import FloatArray

_CMAP = "magma_r"

_Rows = Sequence[Mapping[str, Any]]


def plot_overview(rows: Sequence[Mapping[str, Any]], path: str | Path, *, title: str = "sweep") -> Path:
    """Draw the backward-motion duration of P0 [s] over path angle [deg] and x_r [m], one panel per y_r.

    A complete grid in (path_angle_deg, x_r) becomes a heat map with the seconds written in the
    cells; anything else (random sampling, several values of the other parameters) becomes a
    scatter plot. Failed points are grey crosses. With more than six distinct y_r values all
    points share one panel, coloured the same way.
    """
    from matplotlib.colors import Normalize

    p = Path(path)
    groups = _panels(rows)
    ok_back = [r["backward_motion_s"] for r in rows if r["status"] == "ok"]
    vmax = max([*ok_back, 1e-3])
    # a duration as long as the run is a lower bound (P0 moved backward all the run): the colour bar's top says so
    runs = [r["duration_s"] for r in rows if r["status"] == "ok" and r.get("duration_s") is not None]
    whole = bool(runs) and vmax >= min(runs) - WHOLE_RUN_S
    norm = Normalize(vmin=0.0, vmax=vmax)
    fig, axes = _figure(rows, groups)
    mappable = None
    for ax, (label, group) in zip(axes, groups):
        xs = sorted({r["path_angle_deg"] for r in group})
        ys = sorted({r["x_r"] for r in group})
        if group and _is_complete_grid(group, xs, ys):
            mappable = _heat_map(ax, group, xs, ys, norm, vmax)
        else:
            mappable = _scatter(ax, group, norm)
        ax.set_xlabel("path angle [deg]")
        ax.set_ylabel("x_r [m]")
        ax.set_title(f"Pr at {label} in the Pc frame", fontsize=10)
    if mappable is not None:
        bar = fig.colorbar(mappable, ax=axes, label="P0 backward-motion duration [s]", shrink=0.9)
        ticks = [v for v in bar.get_ticks() if v < vmax * 0.95] + [vmax]
        bar.set_ticks(ticks, labels=[f"{v:g}" for v in ticks[:-1]] + [f"{vmax:.3g} (all the run)" if whole
                                                                        else f"{vmax:.2g}"])  # fmt: skip
    n_failed = sum(1 for r in rows if r["status"] != "ok")
    failed_note = f", {n_failed} failed (grey x)" if n_failed else ""
    fig.suptitle(f"{title}: time P0 moves backward [s] ({len(rows)} runs{failed_note})", fontsize=11)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=130)
    return p


def _panels(rows: _Rows) -> list[tuple[str, list[Mapping[str, Any]]]]:
    """``(label, rows)`` of each panel: one per y_r [m] (left of the platform on top).

    A single panel holds all rows when there are more than six values.
    """
    y_values = sorted({r["y_r"] for r in rows})
    if 1 <= len(y_values) <= 6:
        groups = [(f"y_r = {y:g} m", [r for r in rows if r["y_r"] == y]) for y in y_values]
        groups.reverse()  # left of the platform on top
        return groups
    return [("any y_r", list(rows))]


def _figure(rows: _Rows, groups: Sequence[tuple[str, _Rows]]) -> tuple[Figure, list[Axes]]:
    """An Agg figure with one axis per panel, sized to the number of angles and x_r values [in]."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n_cols = max(len({r["path_angle_deg"] for r in g}) for _, g in groups) if rows else 1
    n_rows = max(len({r["x_r"] for r in g}) for _, g in groups) if rows else 1
    panel_h = min(4.0, max(2.0, 0.42 * n_rows + 1.2))
    fig = Figure(figsize=(min(16.0, max(6.5, 0.45 * n_cols + 2.5)), panel_h * len(groups) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(groups), 1, squeeze=False)[:, 0]
    return fig, list(axes)


def _is_complete_grid(rows: _Rows, xs: Sequence[float], ys: Sequence[float]) -> bool:
    cells = {(r["path_angle_deg"], r["x_r"]) for r in rows}
    return len(cells) == len(rows) == len(xs) * len(ys)


def _heat_map(
    ax: Axes, group: _Rows, xs: Sequence[float], ys: Sequence[float], norm: Normalize, vmax: float
) -> Collection:
    """One cell per (x_r, path angle), coloured by the backward-motion duration [s], failed cells crossed."""
    grid = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros_like(grid, dtype=bool)
    for r in group:
        i, j = ys.index(r["x_r"]), xs.index(r["path_angle_deg"])
        if r["status"] == "ok":
            grid[i, j] = r["backward_motion_s"]
        else:
            failed[i, j] = True
    mappable = ax.pcolormesh(
        np.arange(len(xs) + 1) - 0.5,
        np.arange(len(ys) + 1) - 0.5,
        np.ma.masked_invalid(grid),
        cmap=_CMAP,
        norm=norm,
        edgecolors="white",
        linewidth=0.3,
    )
    ax.set_facecolor("0.85")
    fi, fj = np.nonzero(failed)
    ax.plot(fj, fi, "x", color="0.35", markersize=6, linestyle="none")
    if len(xs) <= 36 and len(ys) <= 12:
        _write_seconds(ax, grid, vmax)
    step = max(1, len(xs) // 36)
    ax.set_xticks(range(0, len(xs), step), [f"{xs[k]:g}" for k in range(0, len(xs), step)])
    ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
    return mappable


#: A backward motion within this of the run's duration [s] lasted all the run (it starts within the first samples).
WHOLE_RUN_S = 0.05


def _write_seconds(ax: Axes, grid: FloatArray, vmax: float) -> None:
    """Write each cell's duration [s] in it, white on cells darker than 0.6 ``vmax``."""
    for i, j in zip(*np.nonzero(~np.isnan(grid))):
        v = grid[i, j]
        ax.text(
            j,
            i,
            f"{v:.1f}" if v > 0 else "0",
            ha="center",
            va="center",
            fontsize=6.5,
            color="white" if v > 0.6 * vmax else "black",
        )


def _scatter(ax: Axes, group: _Rows, norm: Normalize) -> Collection:
    """One dot per ok point at (path angle, x_r), coloured by its backward-motion duration [s].

    Failed points are drawn as crosses.
    """
    ok = [r for r in group if r["status"] == "ok"]
    bad = [r for r in group if r["status"] != "ok"]
    mappable = ax.scatter(
        [r["path_angle_deg"] for r in ok],
        [r["x_r"] for r in ok],
        c=[r["backward_motion_s"] for r in ok],
        cmap=_CMAP,
        norm=norm,
        s=30,
        edgecolors="0.3",
        linewidths=0.3,
    )
    ax.plot([r["path_angle_deg"] for r in bad], [r["x_r"] for r in bad], "x", color="0.35", linestyle="none")
    return mappable
