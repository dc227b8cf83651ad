"""The cells of a failed row: what went wrong and when, on one line."""

from __future__ import annotations

from typing import Any

from mobman.errors import MobmanError


def failure_cells(exc: MobmanError) -> dict[str, Any]:
    """The cells of a ``failed`` row.

    They are the error's class, its message on one line, and the simulation time of the failure [s] (``None`` when
    unknown).
    """
    t_fail = getattr(exc, "time_s", None)
    return {
        "status": "failed",
        "error_type": type(exc).__name__,
        "error": " ".join(str(exc).split()),
        "failed_at_s": float(t_fail) if t_fail is not None else None,
    }
