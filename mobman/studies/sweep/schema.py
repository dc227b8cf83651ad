"""What a sweep point is made of and what its table row holds: parameter names, defaults, columns, and
the point's identifier."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from mobman.errors import InputError

#: Scenario parameters a sweep can vary, in the order used for grid expansion and hashing.
PARAMETERS: tuple[str, ...] = ("x_r", "y_r", "path_angle_deg", "speed_m_s", "kp", "kd")

#: Values of parameters a configuration leaves out: the seed's case i.
DEFAULTS: Mapping[str, float] = MappingProxyType(
    {"x_r": 0.8, "y_r": -0.5, "path_angle_deg": 90.0, "speed_m_s": 0.5, "kp": 4.0, "kd": 4.0}
)

#: Run settings, the same for every point of a sweep: [s], [Hz], [s].
RUN_COLUMNS: tuple[str, ...] = ("duration_s", "control_rate_hz", "settle_time_s")
#: Summary numbers of an ``ok`` run ([m], [s], ratios, [N m]); ``None`` for a failed one.
METRIC_COLUMNS: tuple[str, ...] = (
    "final_error_m",
    "rms_error_m",
    "rms_error_after_settle_m",
    "max_error_after_settle_m",
    "backward_motion_s",
    "backward_motion_start_s",
    "min_manipulability_ratio",
    "final_manipulability_ratio",
    "peak_torque_nm",
)
#: Columns of ``results.csv``, in order. ``wall_time_s`` is the only column that depends on the machine.
COLUMNS: tuple[str, ...] = (
    "index",
    "point_id",
    *PARAMETERS,
    *RUN_COLUMNS,
    "status",
    "error_type",
    "error",
    "failed_at_s",
    *METRIC_COLUMNS,
    "wall_time_s",
)
#: Columns whose cells are floats [units of the column].
FLOAT_COLUMNS = frozenset({*PARAMETERS, *RUN_COLUMNS, "failed_at_s", *METRIC_COLUMNS, "wall_time_s"})

#: The keys a point needs: its scenario parameters and run settings.
POINT_KEYS: tuple[str, ...] = (*PARAMETERS, *RUN_COLUMNS)
#: Start of the message for a point that lacks some of :data:`POINT_KEYS`.
NEEDS_KEYS = f"a sweep point needs the keys {', '.join(POINT_KEYS)}"


def point_id(point: Mapping[str, Any]) -> str:
    """A stable identifier of a point: 16 hex digits of the SHA-256 of its parameters and run settings.

    Only the values of :data:`PARAMETERS` and :data:`RUN_COLUMNS` count (not ``index``), so the
    same scenario gets the same id in any sweep, on any machine and Python version.
    """
    try:
        canon = {k: float(point[k]) + 0.0 for k in POINT_KEYS}
    except KeyError as exc:
        raise InputError(f"{NEEDS_KEYS}; {exc} is missing") from None
    text = json.dumps(canon, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("ascii")).hexdigest()[:16]
