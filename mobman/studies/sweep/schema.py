"""What a sweep point is made of and what its table row holds, for both modes.

Parameter names, defaults, columns, and the point's identifier.

A *paper-mode* point is one run of the seed's paper case (the paper robot, its planar arm, a straight
path); a *full-mode* point is one whole-body run of a named robot on a named path, with its gains and
faults (:mod:`mobman.studies.sweep.full_point`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from mobman.errors import InputError

MODES: tuple[str, ...] = ("paper", "full")

#: Kinds of parameter values: any real, > 0, >= 0, a relative error in (-0.5, 0.5), an integer >= 0.
KINDS: tuple[str, ...] = ("real", "positive", "nonnegative", "relative", "integer")


@dataclass(frozen=True)
class Parameter:
    """One sweepable parameter.

    Attributes:
        name: its key in a configuration and its column in the table.
        default: its value when a configuration leaves it out [unit].
        unit: its unit, for documents and figure labels ("1" for a ratio, "" for a seed).
        kind: which values it takes (one of :data:`KINDS`).
    """

    name: str
    default: float
    unit: str
    kind: str = "real"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InputError(f"parameter kind must be one of {KINDS}, got {self.kind!r}")

    @property
    def label(self) -> str:
        """``name [unit]`` for figure axes."""
        return f"{self.name} [{self.unit}]" if self.unit else self.name


#: Paper mode: Pr in the Pc frame [m], path direction [deg], speed [m/s], gains [1/s^2], [1/s].
PAPER_SPECS: tuple[Parameter, ...] = (
    Parameter("x_r", 0.8, "m"),
    Parameter("y_r", -0.5, "m"),
    Parameter("path_angle_deg", 90.0, "deg"),
    Parameter("speed_m_s", 0.5, "m/s", "positive"),
    Parameter("kp", 4.0, "1/s^2", "positive"),
    Parameter("kd", 4.0, "1/s", "positive"),
)
#: Full mode: path speed, the gains of :class:`mobman.control.whole_body.CoordinationGains`, the faults of
#: :class:`mobman.sim.faults.Faults` and the seed of the online paths. The order is that of grid expansion,
#: hashing and the random streams: new parameters go at the end.
FULL_SPECS: tuple[Parameter, ...] = (
    Parameter("speed_m_s", 0.3, "m/s", "positive"),
    Parameter("ee_kp", 100.0, "1/s^2", "positive"),
    Parameter("ee_kd", 20.0, "1/s", "positive"),
    Parameter("pr_kp", 4.0, "1/s^2", "positive"),
    Parameter("pr_kd", 4.0, "1/s", "positive"),
    Parameter("posture_kp", 4.0, "1/s^2", "nonnegative"),
    Parameter("posture_kd", 4.0, "1/s", "nonnegative"),
    Parameter("payload_kg", 0.0, "kg", "nonnegative"),
    Parameter("wheel_radius_error", 0.0, "1", "relative"),
    Parameter("coordinate_noise", 0.0, "m, rad", "nonnegative"),
    Parameter("rate_noise", 0.0, "rad/s", "nonnegative"),
    Parameter("noise_seed", 0, "", "integer"),
    Parameter("path_seed", 0, "", "integer"),
)
SPECS: Mapping[str, tuple[Parameter, ...]] = MappingProxyType({"paper": PAPER_SPECS, "full": FULL_SPECS})

#: Paper-mode parameters a sweep can vary, in the order used for grid expansion and hashing.
PARAMETERS: tuple[str, ...] = tuple(p.name for p in PAPER_SPECS)
#: Values of paper-mode parameters a configuration leaves out: the seed's case i.
DEFAULTS: Mapping[str, float] = MappingProxyType({p.name: p.default for p in PAPER_SPECS})
#: Full-mode parameters, in the order used for grid expansion and hashing.
FULL_PARAMETERS: tuple[str, ...] = tuple(p.name for p in FULL_SPECS)
#: Values of full-mode parameters a configuration leaves out.
FULL_DEFAULTS: Mapping[str, float] = MappingProxyType({p.name: p.default for p in FULL_SPECS})
#: Full-mode parameters whose values are integers.
INTEGER_PARAMETERS = frozenset(p.name for p in FULL_SPECS if p.kind == "integer")

#: Run-level choices of a full-mode sweep, fixed for the whole sweep (:class:`~.choices.FullChoices`).
CHOICE_COLUMNS: tuple[str, ...] = (
    "mode",
    "robot",
    "path",
    "coordination",
    "limits",
    "limit_handling",
    "plant",
    "actuation",
    "odometry",
)

#: Run settings, the same for every point of a sweep: [s], [Hz], [s].
RUN_COLUMNS: tuple[str, ...] = ("duration_s", "control_rate_hz", "settle_time_s")
#: Summary numbers of an ``ok`` paper-mode run ([m], [s], ratios, [N m]); ``None`` for a failed one.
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
_STATUS = ("status", "error_type", "error", "failed_at_s")
#: Columns of a paper-mode ``results.csv``, in order. ``wall_time_s`` is the only one that depends on the machine.
COLUMNS: tuple[str, ...] = ("index", "point_id", *PARAMETERS, *RUN_COLUMNS, *_STATUS, *METRIC_COLUMNS, "wall_time_s")

#: Summary numbers of an ``ok`` full-mode run; ``None`` for a failed one (see docs/sweeps.md for units).
FULL_METRIC_COLUMNS: tuple[str, ...] = (
    "ee_rms_after_settle_m",
    "ee_max_after_settle_m",
    "ee_final_m",
    "pr_rms_after_settle_m",
    "min_manipulability_ratio",
    "wheel_peak_torque_nm",
    "arm_peak_torque_nm",
    "arm_peak_force_n",
    "limit_violations",
    "torque_violations",
    "rate_violations",
    "position_violations",
    "worst_effort_ratio",
    "worst_rate_ratio",
    "worst_position_excess",
    "qp_active_share",
    "near_singular_share",
)
#: Columns that depend on the machine (how long a run took on its worker [s]).
MACHINE_COLUMNS: tuple[str, ...] = ("simulation_wall_s", "wall_time_s")
#: Columns of a full-mode ``results.csv``, in order.
FULL_COLUMNS: tuple[str, ...] = (
    "index",
    "point_id",
    *CHOICE_COLUMNS,
    *FULL_PARAMETERS,
    *RUN_COLUMNS,
    *_STATUS,
    "outcome",
    *FULL_METRIC_COLUMNS,
    "backend",
    *MACHINE_COLUMNS,
)
TABLE_COLUMNS: Mapping[str, tuple[str, ...]] = MappingProxyType({"paper": COLUMNS, "full": FULL_COLUMNS})

#: Columns whose cells are integers.
INT_COLUMNS = frozenset(
    {"index", *INTEGER_PARAMETERS, "limit_violations", "torque_violations", "rate_violations", "position_violations"}
)
#: Columns whose cells are True or False.
BOOL_COLUMNS = frozenset({"odometry"})
#: Columns whose cells are text.
TEXT_COLUMNS = frozenset({"point_id", *CHOICE_COLUMNS, "status", "error_type", "error", "outcome", "backend"}) - {
    "odometry"
}
#: Columns whose cells are floats [units of the column].
FLOAT_COLUMNS = frozenset(set(COLUMNS) | set(FULL_COLUMNS)) - INT_COLUMNS - BOOL_COLUMNS - TEXT_COLUMNS

#: The keys a paper-mode point needs: its scenario parameters and run settings.
POINT_KEYS: tuple[str, ...] = (*PARAMETERS, *RUN_COLUMNS)
#: The keys a full-mode point needs: its choices, parameters and run settings.
FULL_POINT_KEYS: tuple[str, ...] = (*CHOICE_COLUMNS, *FULL_PARAMETERS, *RUN_COLUMNS)
#: Start of the message for a paper-mode point that lacks some of :data:`POINT_KEYS`.
NEEDS_KEYS = f"a sweep point needs the keys {', '.join(POINT_KEYS)}"
#: Start of the message for a full-mode point that lacks some of :data:`FULL_POINT_KEYS`.
FULL_NEEDS_KEYS = f"a full-mode sweep point needs the keys {', '.join(FULL_POINT_KEYS)}"


def point_mode(point: Mapping[str, Any]) -> str:
    """The mode of a point: its ``mode`` entry, ``"paper"`` when it has none."""
    mode = point.get("mode", "paper")
    if mode not in MODES:
        raise InputError(f"a sweep point's mode must be one of {MODES}, got {mode!r}")
    return str(mode)


def canonical_point(point: Mapping[str, Any]) -> dict[str, Any]:
    """The values that identify a point, typed: floats (``-0.0`` as ``0.0``), integers, strings, booleans.

    Raises:
        InputError: a key of :data:`POINT_KEYS` (paper mode) or :data:`FULL_POINT_KEYS` (full mode) is missing.
    """
    mode = point_mode(point)
    keys, needs = (POINT_KEYS, NEEDS_KEYS) if mode == "paper" else (FULL_POINT_KEYS, FULL_NEEDS_KEYS)
    missing = [k for k in keys if k not in point]
    if missing:
        raise InputError(f"{needs}; it lacks {missing}")
    canon: dict[str, Any] = {}
    for k in keys:
        v = point[k]
        if k in INT_COLUMNS:
            canon[k] = int(v)
        elif k in BOOL_COLUMNS:
            canon[k] = bool(v)
        elif k in TEXT_COLUMNS:
            canon[k] = str(v)
        else:
            canon[k] = float(v) + 0.0
    return canon


def point_id(point: Mapping[str, Any]) -> str:
    """A stable identifier of a point: 16 hex digits of the SHA-256 of its parameters and run settings.

    Only the values of the mode's point keys count (not ``index``), so the same scenario gets the same
    id in any sweep, on any machine and Python version. Paper-mode ids hash the six parameters and the
    run settings as floats (the format of the first sweeps, so their tables stay resumable); full-mode
    ids hash the run-level choices, the parameters and the run settings.
    """
    text = json.dumps(canonical_point(point), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("ascii")).hexdigest()[:16]
