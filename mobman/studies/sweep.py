"""Parameter sweeps of the paper case, from one core to a Dask cluster.

A sweep varies the scenario of the seed's paper-mode runs: where the reference
point Pr sits on the platform, in which direction and how fast the end effector
moves, and the gains. Each point is one independent simulation, run by
:func:`run_point`, a pure top-level function of a plain ``dict`` that any
:class:`concurrent.futures.Executor` can ship to a worker: the default local
:class:`~concurrent.futures.ProcessPoolExecutor`, or the executor of a
``dask.distributed.Client``.

Scenario of a point (units in brackets):

* ``x_r``, ``y_r`` [m]: Pr in the frame of the chassis mass centre Pc (x ahead,
  y left). The default (0.8, -0.5) is where the end effector sits when the arm
  is at maximum manipulability;
* ``path_angle_deg`` [deg]: direction of the straight end-effector path from the
  world X axis (the platform starts at the origin heading +X);
* ``speed_m_s`` [m/s]: end-effector speed along the path;
* ``kp`` [1/s^2], ``kd`` [1/s]: gains of the linearizing controller.

The end effector starts at Pr, its arm configuration comes from two-link
inverse kinematics (elbow-down branch, theta_2 < 0), and the path is a line
through Pr. Runs that fail (Pr out of the arm's reach, on the wheel axle line, a
diverging run, ...) are recorded as failed rows; they do not stop the sweep.

Output directory:

* ``results.csv``: one row per point, appended as runs finish, rewritten sorted
  by point index at the end. Restarting a sweep on the same directory runs only
  the points missing from it (points are identified by a hash of their
  parameters, ``point_id``);
* ``config.json``: the sweep configuration;
* ``results.parquet``: a copy of the table, written only when pyarrow is installed;
* ``overview.png``: backward-motion duration of P0 over path angle and Pr location;
* ``results_unused.csv``: rows found in ``results.csv`` whose points are not in
  the current configuration (kept rather than deleted).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import csv
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from mobman.errors import InputError, MobmanError, ReachError

#: Scenario parameters a sweep can vary, in the order used for grid expansion and hashing.
PARAMETERS: tuple[str, ...] = ("x_r", "y_r", "path_angle_deg", "speed_m_s", "kp", "kd")

#: Values of parameters a configuration leaves out: the seed's case i.
DEFAULTS: Mapping[str, float] = MappingProxyType(
    {"x_r": 0.8, "y_r": -0.5, "path_angle_deg": 90.0, "speed_m_s": 0.5, "kp": 4.0, "kd": 4.0}
)

_POSITIVE = frozenset({"speed_m_s", "kp", "kd"})
_SAMPLINGS = ("grid", "random")
_CONFIG_KEYS = frozenset(
    {"name", "sampling", "parameters", "samples", "seed", "duration_s", "control_rate_hz", "settle_time_s"}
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
_FLOAT_COLUMNS = frozenset({*PARAMETERS, *RUN_COLUMNS, "failed_at_s", *METRIC_COLUMNS, "wall_time_s"})

#: Log one control sample in this many (the backward-motion duration is resolved to 10 control periods).
LOG_EVERY = 10


# ----------------------------------------------------------------------------------------------------------------
# configuration


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{where} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{where} must be finite, got {value!r}")
    return x + 0.0  # turns -0.0 into 0.0, so that equal points hash equally


def _check_parameter_value(name: str, value: float, where: str) -> None:
    if name in _POSITIVE and not value > 0.0:
        raise InputError(f"{where} must be > 0, got {value!r}")


def _inclusive_range(name: str, spec: Mapping[str, Any]) -> tuple[float, ...]:
    start = _number(f"parameters.{name}.start", spec["start"])
    stop = _number(f"parameters.{name}.stop", spec["stop"])
    step = _number(f"parameters.{name}.step", spec["step"])
    if step == 0.0 or (stop - start) * step < 0.0:
        raise InputError(f"parameters.{name}: step {step!r} does not lead from start {start!r} to stop {stop!r}")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 100_000:
        raise InputError(f"parameters.{name}: {n} values from start/stop/step; that is too many for one axis")
    return tuple(round(start + k * step, 12) + 0.0 for k in range(n))


def _normalize_grid_axis(name: str, spec: Any) -> tuple[float, ...]:
    if isinstance(spec, Mapping):
        keys = set(spec)
        if keys != {"start", "stop", "step"}:
            raise InputError(
                f"parameters.{name}: a grid range needs exactly the keys start, stop, step; got {sorted(keys)}"
            )
        values = _inclusive_range(name, spec)
    elif isinstance(spec, (list, tuple)):
        if not spec:
            raise InputError(f"parameters.{name}: the list of values is empty")
        values = tuple(_number(f"parameters.{name}[{i}]", v) for i, v in enumerate(spec))
    else:
        values = (_number(f"parameters.{name}", spec),)
    if len(set(values)) != len(values):
        raise InputError(f"parameters.{name}: values repeat: {list(values)}")
    for v in values:
        _check_parameter_value(name, v, f"parameters.{name} value")
    return values


def _normalize_random_axis(name: str, spec: Any) -> tuple[float, ...]:
    if isinstance(spec, Mapping):
        keys = set(spec)
        if keys != {"low", "high"}:
            raise InputError(f"parameters.{name}: a random range needs exactly the keys low, high; got {sorted(keys)}")
        low = _number(f"parameters.{name}.low", spec["low"])
        high = _number(f"parameters.{name}.high", spec["high"])
        if not low < high:
            raise InputError(f"parameters.{name}: low must be < high, got low={low!r}, high={high!r}")
        if name in _POSITIVE and low < 0.0:
            raise InputError(f"parameters.{name}: the range must lie in (0, inf), got low={low!r}")
        return (low, high)
    if isinstance(spec, (list, tuple)):
        raise InputError(
            f'parameters.{name}: random sampling takes a number (fixed) or {{"low": ..., "high": ...}}, not a list'
        )
    value = _number(f"parameters.{name}", spec)
    _check_parameter_value(name, value, f"parameters.{name}")
    return (value,)


@dataclass(frozen=True)
class SweepConfig:
    """What to sweep and how long each run is.

    Build it with :meth:`grid`, :meth:`random`, :meth:`from_dict` or :meth:`from_json`; the
    constructor accepts the normalized form.

    Attributes:
        parameters: ``(name, values)`` pairs, names from :data:`PARAMETERS`, sorted in that order.
            For ``sampling="grid"``: the values of the axis (one value = fixed). For
            ``sampling="random"``: ``(low, high)`` of a uniform range, or ``(value,)`` (fixed).
            Parameters not listed take :data:`DEFAULTS`.
        sampling: ``"grid"`` (cartesian product of the axes) or ``"random"``.
        samples: number of random points (random sampling only, >= 1).
        seed: seed of the random points (random sampling only).
        duration_s: simulated time of each run [s] (> 0).
        control_rate_hz: control rate of each run [Hz] (> 0).
        settle_time_s: the errors ``*_after_settle_m`` are taken after this time [s];
            ``None`` = min(5 s, duration_s / 2).
        name: label of the sweep (figure titles).
    """

    parameters: tuple[tuple[str, tuple[float, ...]], ...] = ()
    sampling: str = "grid"
    samples: int = 0
    seed: int = 0
    duration_s: float = 10.0
    control_rate_hz: float = 1000.0
    settle_time_s: float | None = None
    name: str = "sweep"

    def __post_init__(self) -> None:
        if self.sampling not in _SAMPLINGS:
            raise InputError(f"sampling must be one of {_SAMPLINGS}, got {self.sampling!r}")
        raw: Any = self.parameters
        pairs = list(raw.items()) if isinstance(raw, Mapping) else list(raw)
        normalized: dict[str, tuple[float, ...]] = {}
        for pair in pairs:
            if not isinstance(pair, (tuple, list)) or len(pair) != 2:
                raise InputError(f"parameters must be (name, values) pairs, got {pair!r}")
            name, spec = pair
            if name not in PARAMETERS:
                raise InputError(f"unknown sweep parameter {name!r}; the parameters are {', '.join(PARAMETERS)}")
            if name in normalized:
                raise InputError(f"sweep parameter {name!r} is given twice")
            if self.sampling == "grid":
                normalized[name] = _normalize_grid_axis(name, spec)
            else:
                normalized[name] = _normalize_random_axis(name, spec)
        ordered = tuple((n, normalized[n]) for n in PARAMETERS if n in normalized)
        object.__setattr__(self, "parameters", ordered)
        if isinstance(self.samples, bool) or not isinstance(self.samples, (int, np.integer)):
            raise InputError(f"samples must be an integer, got {self.samples!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise InputError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.sampling == "random" and self.samples < 1:
            raise InputError(f"random sampling needs samples >= 1, got {self.samples!r}")
        if self.sampling == "grid" and self.samples != 0:
            raise InputError("samples is for random sampling; a grid has as many points as the product of its axes")
        duration = _number("duration_s", self.duration_s)
        rate = _number("control_rate_hz", self.control_rate_hz)
        if not duration > 0.0:
            raise InputError(f"duration_s must be > 0, got {self.duration_s!r}")
        if not rate > 0.0:
            raise InputError(f"control_rate_hz must be > 0, got {self.control_rate_hz!r}")
        if duration * rate < 1.0:
            raise InputError(
                f"duration_s * control_rate_hz must be at least one control period, got {duration} s at {rate} Hz"
            )
        object.__setattr__(self, "duration_s", duration)
        object.__setattr__(self, "control_rate_hz", rate)
        if self.settle_time_s is not None:
            settle = _number("settle_time_s", self.settle_time_s)
            if not 0.0 <= settle <= duration:
                raise InputError(f"settle_time_s must lie in [0, duration_s = {duration}], got {settle!r}")
            object.__setattr__(self, "settle_time_s", settle)
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"name must be a non-empty string, got {self.name!r}")
        if self.n_points > 1_000_000:
            raise InputError(f"the sweep has {self.n_points} points; split it (at most 1,000,000)")

    # -- construction -------------------------------------------------------------------------------------------

    @classmethod
    def grid(cls, parameters: Mapping[str, Any], **settings: Any) -> SweepConfig:
        """A grid sweep: ``parameters`` maps a name to a number, a list of values or
        ``{"start", "stop", "step"}`` (stop included); ``settings`` are the other fields."""
        return cls(parameters=tuple(parameters.items()), sampling="grid", **settings)

    @classmethod
    def random(cls, parameters: Mapping[str, Any], samples: int, seed: int = 0, **settings: Any) -> SweepConfig:
        """A random sweep of ``samples`` points: ``parameters`` maps a name to a number (fixed) or
        ``{"low", "high"}`` (uniform); ``settings`` are the other fields."""
        return cls(parameters=tuple(parameters.items()), sampling="random", samples=samples, seed=seed, **settings)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SweepConfig:
        """The configuration described by a JSON-like mapping (see ``docs/sweeps.md``)."""
        if not isinstance(data, Mapping):
            raise InputError(f"a sweep configuration must be a JSON object, got {type(data).__name__}")
        unknown = set(data) - _CONFIG_KEYS
        if unknown:
            raise InputError(
                f"unknown key(s) {', '.join(sorted(map(repr, unknown)))} in the sweep configuration; "
                f"the keys are {', '.join(sorted(_CONFIG_KEYS))}"
            )
        params = data.get("parameters", {})
        if not isinstance(params, Mapping):
            raise InputError(f"parameters must be a JSON object of name -> values, got {params!r}")
        kwargs = {k: v for k, v in data.items() if k != "parameters"}
        return cls(parameters=tuple(params.items()), **kwargs)

    @classmethod
    def from_json(cls, path: str | Path) -> SweepConfig:
        """Read a configuration from a JSON file."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise InputError(f"cannot read sweep configuration {p}: {exc.strerror or exc}") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{p} is not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}") from None
        try:
            return cls.from_dict(data)
        except InputError as exc:
            raise InputError(f"{p}: {exc}") from None

    def to_dict(self) -> dict[str, Any]:
        """The normalized configuration as JSON-serializable data (:meth:`from_dict` reads it back)."""
        params: dict[str, Any] = {}
        for name, values in self.parameters:
            if self.sampling == "random" and len(values) == 2:
                params[name] = {"low": values[0], "high": values[1]}
            else:
                params[name] = values[0] if len(values) == 1 else list(values)
        out: dict[str, Any] = {"name": self.name, "sampling": self.sampling, "parameters": params}
        if self.sampling == "random":
            out.update(samples=int(self.samples), seed=int(self.seed))
        out.update(duration_s=self.duration_s, control_rate_hz=self.control_rate_hz)
        if self.settle_time_s is not None:
            out["settle_time_s"] = self.settle_time_s
        return out

    # -- points -------------------------------------------------------------------------------------------------

    @property
    def effective_settle_time_s(self) -> float:
        """The settle time the runs use [s]."""
        return self.settle_time_s if self.settle_time_s is not None else min(5.0, self.duration_s / 2.0)

    @property
    def n_points(self) -> int:
        """Number of points of the sweep."""
        if self.sampling == "random":
            return int(self.samples)
        return math.prod(len(v) for _, v in self.parameters)

    def varied(self) -> tuple[str, ...]:
        """Names of the parameters that take more than one value."""
        return tuple(n for n, v in self.parameters if len(v) > 1)

    def points(self) -> list[dict[str, Any]]:
        """Every point, as the ``dict`` :func:`run_point` takes, in index order.

        A grid expands to the cartesian product of its axes, the last parameter of
        :data:`PARAMETERS` varying fastest. Random points draw each ranged parameter from its
        own stream seeded by ``(seed, parameter position)``, so more samples extend the list
        and adding a parameter leaves the other parameters' draws unchanged.
        """
        given = dict(self.parameters)
        columns: dict[str, list[float]] = {}
        n = self.n_points
        if self.sampling == "grid":
            axes = [given.get(name, (DEFAULTS[name],)) for name in PARAMETERS]
            combos = list(itertools.product(*axes))
            for j, name in enumerate(PARAMETERS):
                columns[name] = [float(c[j]) for c in combos]
        else:
            for j, name in enumerate(PARAMETERS):
                spec = given.get(name, (DEFAULTS[name],))
                if len(spec) == 2:
                    rng = np.random.default_rng([int(self.seed), j])
                    columns[name] = [float(x) + 0.0 for x in rng.uniform(spec[0], spec[1], size=n)]
                else:
                    columns[name] = [spec[0]] * n
        run = {
            "duration_s": self.duration_s,
            "control_rate_hz": self.control_rate_hz,
            "settle_time_s": self.effective_settle_time_s,
        }
        out = []
        for i in range(n):
            point: dict[str, Any] = {name: columns[name][i] for name in PARAMETERS}
            point.update(run)
            out.append({"index": i, "point_id": point_id(point), **point})
        return out


def point_id(point: Mapping[str, Any]) -> str:
    """A stable identifier of a point: 16 hex digits of the SHA-256 of its parameters and run settings.

    Only the values of :data:`PARAMETERS` and :data:`RUN_COLUMNS` count (not ``index``), so the
    same scenario gets the same id in any sweep, on any machine and Python version.
    """
    try:
        canon = {k: float(point[k]) + 0.0 for k in (*PARAMETERS, *RUN_COLUMNS)}
    except KeyError as exc:
        raise InputError(
            f"a sweep point needs the keys {', '.join((*PARAMETERS, *RUN_COLUMNS))}; {exc} is missing"
        ) from None
    text = json.dumps(canon, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("ascii")).hexdigest()[:16]


# ----------------------------------------------------------------------------------------------------------------
# one run


def run_point(point: Mapping[str, Any]) -> dict[str, Any]:
    """Simulate one sweep point in paper mode and return its table row.

    ``point`` has the keys of :data:`PARAMETERS` and :data:`RUN_COLUMNS` (``index`` and
    ``point_id`` are copied into the row when present). The paper robot starts at rest at the
    origin heading +X, with the end effector at Pr = Pc + (x_r, y_r) (arm from two-link inverse
    kinematics, theta_2 < 0); the end effector then follows the line through Pr at
    ``path_angle_deg`` with ``speed_m_s``.

    The row has every column of :data:`COLUMNS`. A run that fails with a :class:`MobmanError`
    gives ``status="failed"``, the error's class and message, and ``failed_at_s`` (simulation
    time [s], when known); its metrics are ``None``. This function is pure, picklable and
    top-level, so any process-based executor can run it.
    """
    from mobman.control.linearizing import Gains
    from mobman.core.planar_arm import PlanarTwoLinkArm
    from mobman.description.robots import paper_robot
    from mobman.paths import LinePath
    from mobman.sim.metrics import summarize
    from mobman.sim.simulation import SimulationOptions, simulate_paper_mode

    started = time.perf_counter()
    missing = [k for k in (*PARAMETERS, *RUN_COLUMNS) if k not in point]
    if missing:
        raise InputError(f"a sweep point needs the keys {', '.join((*PARAMETERS, *RUN_COLUMNS))}; it lacks {missing}")
    values = {k: float(point[k]) for k in (*PARAMETERS, *RUN_COLUMNS)}
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(values)
    row["index"] = int(point["index"]) if point.get("index") is not None else None
    row["point_id"] = point.get("point_id") or point_id(values)
    try:
        robot = paper_robot()
        arm = PlanarTwoLinkArm.from_robot(robot)
        pc = np.asarray(robot.platform_com_m, dtype=float)
        pr = pc + np.array([values["x_r"], values["y_r"]])
        theta = arm.inverse(pr - np.asarray(arm.base_m), -1.0)
        if theta is None:
            dist = float(np.linalg.norm(pr - np.asarray(arm.base_m)))
            lo, hi = arm.reach_m
            raise ReachError(
                f"Pr = ({values['x_r']:g}, {values['y_r']:g}) m in the Pc frame is {dist:.4f} m from the arm's first "
                f"joint; the arm reaches [{lo:.4f}, {hi:.4f}] m, so the end effector cannot start there",
                time_s=0.0,
                distance_m=dist,
                reach_m=(lo, hi),
            )
        path = LinePath((float(pr[0]), float(pr[1])), math.radians(values["path_angle_deg"]), values["speed_m_s"])
        result = simulate_paper_mode(
            robot,
            path,
            pr,
            gains=Gains(values["kp"], values["kd"]),
            initial_coords=robot.neutral_coordinates(arm=theta),
            options=SimulationOptions(
                duration_s=values["duration_s"], control_rate_hz=values["control_rate_hz"], log_every=LOG_EVERY
            ),
        )
        summary = summarize(result, name=row["point_id"], settle_time_s=values["settle_time_s"])
        err = np.linalg.norm(result["y_des"] - result["y"], axis=1)
        row.update(
            status="ok",
            error_type="",
            error="",
            final_error_m=summary.final_error_m,
            rms_error_m=float(np.sqrt(np.mean(err**2))),
            rms_error_after_settle_m=summary.rms_error_after_settle_m,
            max_error_after_settle_m=summary.max_error_after_settle_m,
            backward_motion_s=summary.backward_motion_s,
            backward_motion_start_s=summary.backward_motion_start_s,
            min_manipulability_ratio=summary.min_manipulability_ratio,
            final_manipulability_ratio=summary.final_manipulability_ratio,
            peak_torque_nm=summary.peak_torque_nm,
        )
    except MobmanError as exc:
        row.update(status="failed", error_type=type(exc).__name__, error=" ".join(str(exc).split()))
        t_fail = getattr(exc, "time_s", None)
        row["failed_at_s"] = float(t_fail) if t_fail is not None else None
    row["wall_time_s"] = time.perf_counter() - started
    return row


# ----------------------------------------------------------------------------------------------------------------
# the table


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parse(column: str, text: str) -> Any:
    if text == "":
        return None if column not in ("error", "error_type") else ""
    if column == "index":
        return int(text)
    if column in _FLOAT_COLUMNS:
        return float(text)
    return text


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a sweep's ``results.csv`` with typed values (floats, ``None`` for empty cells).

    Incomplete lines (a sweep killed while writing) and rows without a valid status are
    skipped; when a point appears more than once the last row wins, in the position of its
    first appearance.

    Raises:
        InputError: the file is not a sweep table (its header differs from :data:`COLUMNS`).
    """
    p = Path(path)
    if not p.exists() or p.stat().st_size == 0:
        return []
    rows: dict[str, dict[str, Any]] = {}
    with p.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return []
        if tuple(header) != COLUMNS:
            raise InputError(
                f"{p} is not a mobman sweep table (its columns are {header[:4]}...); choose another output directory"
            )
        for cells in reader:
            if len(cells) != len(COLUMNS) or cells[COLUMNS.index("status")] not in ("ok", "failed"):
                continue
            try:
                row = {c: _parse(c, v) for c, v in zip(COLUMNS, cells)}
            except ValueError:
                continue
            if not row["point_id"]:
                continue
            rows[row["point_id"]] = row
    return list(rows.values())


def _write_table(path: Path, rows: Iterable[Mapping[str, Any]]) -> None:
    """Write a whole table atomically (temporary file, then rename)."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(COLUMNS)
        for row in rows:
            writer.writerow([_format(row.get(c)) for c in COLUMNS])
    os.replace(tmp, path)


class _Appender:
    """Appends rows to ``results.csv`` one at a time, flushed, so that an interrupted sweep keeps them."""

    def __init__(self, path: Path):
        fresh = not path.exists() or path.stat().st_size == 0
        if not fresh:
            with path.open("rb") as fh:
                fh.seek(-1, os.SEEK_END)
                needs_newline = fh.read(1) != b"\n"
        self.fh = path.open("a", newline="", encoding="utf-8")
        self.writer = csv.writer(self.fh, lineterminator="\n")
        if fresh:
            self.writer.writerow(COLUMNS)
        elif needs_newline:
            self.fh.write("\n")
        self.fh.flush()

    def add(self, row: Mapping[str, Any]) -> None:
        self.writer.writerow([_format(row.get(c)) for c in COLUMNS])
        self.fh.flush()

    def close(self) -> None:
        self.fh.close()


def comparable(rows: Iterable[Mapping[str, Any]], exclude: Sequence[str] = ("wall_time_s",)) -> list[tuple[str, ...]]:
    """Rows as tuples of their CSV text without the ``exclude`` columns: equal for equal results
    (NaN included), whichever executor produced them."""
    keep = [c for c in COLUMNS if c not in exclude]
    return [tuple(_format(r.get(c)) for c in keep) for r in rows]


def _write_parquet(path: Path, rows: Sequence[Mapping[str, Any]]) -> Path | None:
    try:
        import pyarrow as pa  # type: ignore[import-not-found,unused-ignore]
        import pyarrow.parquet as pq  # type: ignore[import-not-found,unused-ignore]
    except ImportError:
        return None
    table = pa.table({c: [r.get(c) for r in rows] for c in COLUMNS})
    pq.write_table(table, path)
    return path


# ----------------------------------------------------------------------------------------------------------------
# running


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes:
        config: the configuration.
        out_dir: the output directory.
        rows: every point's row, sorted by ``index`` (see :data:`COLUMNS`).
        ran: ``point_id`` of the points simulated by this call, in completion order.
        skipped: number of points found already done in ``results.csv``.
        elapsed_s: wall time of this call, executor start-up included [s].
        workers: number of local worker processes, or ``None`` (another executor, or nothing ran).
        executor: what ran the points, for messages (e.g. ``"2 local worker process(es)"``).
        figure: path of ``overview.png``, or ``None`` when not drawn.
        parquet: path of ``results.parquet``, or ``None`` without pyarrow.
    """

    config: SweepConfig
    out_dir: Path
    rows: tuple[dict[str, Any], ...]
    ran: tuple[str, ...]
    skipped: int
    elapsed_s: float
    workers: int | None = None
    executor: str = "nothing"
    figure: Path | None = None
    parquet: Path | None = None
    csv: Path = field(default=Path("results.csv"))

    @property
    def n_failed(self) -> int:
        """Number of failed points in the table."""
        return sum(1 for r in self.rows if r["status"] == "failed")

    @property
    def runs_per_second(self) -> float:
        """Points simulated by this call per second of :attr:`elapsed_s` [1/s]."""
        return len(self.ran) / self.elapsed_s if self.elapsed_s > 0 else float("nan")

    def comparable(self) -> list[tuple[str, ...]]:
        """The table without wall times, for comparing sweeps (see :func:`comparable`)."""
        return comparable(self.rows)

    def summary(self) -> str:
        """A few lines for a terminal."""
        now = f"{len(self.ran)} run now on {self.executor}" if self.ran else "none left to run"
        speed = (
            f"{len(self.ran)} runs in {self.elapsed_s:.1f} s: {self.runs_per_second:.2f} runs/s"
            if self.ran
            else f"done in {self.elapsed_s:.1f} s"
        )
        lines = [
            f"sweep '{self.config.name}': {len(self.rows)} points, {now}, "
            f"{self.skipped} already in the table; {self.n_failed} failed",
            speed,
            f"table: {self.csv}",
        ]
        if self.parquet is not None:
            lines.append(f"parquet: {self.parquet}")
        if self.figure is not None:
            lines.append(f"figure: {self.figure}")
        failures = [r for r in self.rows if r["status"] == "failed"]
        for r in failures[:5]:
            lines.append(f"  failed point {r['index']} ({r['point_id']}): {r['error_type']}: {r['error']}")
        if len(failures) > 5:
            lines.append(f"  ... and {len(failures) - 5} more failures (see the table)")
        return "\n".join(lines)


def _process_pool(workers: int | None) -> tuple[cf.ProcessPoolExecutor, int]:
    n = workers if workers is not None else (os.cpu_count() or 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    return cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx), n


def dask_executor(scheduler: str, timeout_s: float = 10.0) -> tuple[cf.Executor, Any]:
    """An executor on an existing Dask scheduler at ``scheduler`` (e.g. ``"tcp://host:8786"``) and its client.

    Close the client (``client.close()``) when done. The workers need mobman installed.

    Raises:
        MobmanError: dask.distributed is not installed, or the scheduler does not answer.
    """
    try:
        from distributed import Client
    except ImportError:
        raise MobmanError(
            "connecting to a Dask scheduler needs dask.distributed: pip install 'dask[distributed]'"
        ) from None
    try:
        client = Client(scheduler, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise MobmanError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from None
    return client.get_executor(), client


def run_sweep(
    config: SweepConfig,
    out_dir: str | Path,
    executor: cf.Executor | None = None,
    workers: int | None = None,
    progress: bool = True,
    *,
    scheduler: str | None = None,
    figure: bool = True,
) -> SweepResult:
    """Run every point of ``config`` not yet in ``out_dir/results.csv`` and return the whole table.

    Args:
        config: the sweep.
        out_dir: output directory (created if needed); see the module docstring for its files.
        executor: any :class:`concurrent.futures.Executor` whose workers can import mobman, e.g.
            ``dask.distributed.Client(...).get_executor()``; it is not shut down. Default: a local
            process pool (forkserver, or spawn where forkserver is missing; scripts that call this
            need the ``if __name__ == "__main__":`` guard).
        workers: size of the default process pool (default: the number of CPUs).
        progress: show a tqdm progress bar.
        scheduler: address of a running Dask scheduler (``"tcp://host:port"``) to use instead.
        figure: draw ``overview.png``.

    Raises:
        InputError: conflicting arguments, or ``out_dir`` holds a table that is not a sweep table.
        MobmanError: the output directory cannot be written, the Dask scheduler does not answer.

    Single runs that fail do not raise: they are rows with ``status="failed"``.
    """
    from tqdm.auto import tqdm

    if not isinstance(config, SweepConfig):
        raise InputError(f"config must be a SweepConfig, got {type(config).__name__}")
    if sum(x is not None for x in (executor, scheduler)) > 1 or (workers is not None and executor is not None):
        raise InputError("give at most one of executor, scheduler; workers only sizes the default process pool")
    if workers is not None and scheduler is not None:
        raise InputError("workers sizes the local process pool; with a Dask scheduler the cluster decides")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    started = time.perf_counter()
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.json").write_text(json.dumps(config.to_dict(), indent=2) + "\n", encoding="utf-8")
    except OSError as exc:
        raise MobmanError(f"cannot write to the output directory {out}: {exc.strerror or exc}") from None
    csv_path = out / "results.csv"
    points = config.points()
    wanted = {p["point_id"]: p for p in points}
    existing = read_table(csv_path)
    done = {r["point_id"]: r for r in existing if r["point_id"] in wanted}
    pending = [p for p in points if p["point_id"] not in done]

    own_pool: cf.ProcessPoolExecutor | None = None
    client: Any = None
    n_workers: int | None = None
    label = "nothing"
    ran: list[str] = []
    if pending:
        if executor is None and scheduler is not None:
            executor, client = dask_executor(scheduler)
            label = f"the Dask scheduler at {scheduler}"
        elif executor is None:
            own_pool, n_workers = _process_pool(workers)
            executor = own_pool
            label = f"{n_workers} local worker process(es)"
        else:
            label = type(executor).__name__
        appender = _Appender(csv_path)
        bar = tqdm(total=len(points), initial=len(done), desc="sweep", unit="run", disable=not progress)
        futures: list[cf.Future[dict[str, Any]]] = []
        try:
            futures = [executor.submit(run_point, p) for p in pending]
            for fut in cf.as_completed(futures):
                try:
                    row = fut.result()
                except cf.BrokenExecutor as exc:
                    raise MobmanError(
                        f"a worker process died ({exc}); the {len(ran)} runs finished before are in {csv_path}, "
                        "run the sweep again to resume"
                    ) from None
                row["index"] = wanted[row["point_id"]]["index"]
                appender.add(row)
                done[row["point_id"]] = row
                ran.append(row["point_id"])
                bar.update(1)
        finally:
            for fut in futures:
                fut.cancel()
            bar.close()
            appender.close()
            if own_pool is not None:
                own_pool.shutdown(wait=True, cancel_futures=True)
            if client is not None:
                client.close()

    rows = tuple(sorted(({**done[pid], "index": wanted[pid]["index"]} for pid in done), key=lambda r: r["index"]))
    unused = [r for r in existing if r["point_id"] not in wanted]
    if unused:
        unused_path = out / "results_unused.csv"
        kept = {r["point_id"]: r for r in [*read_table(unused_path), *unused]}
        _write_table(unused_path, kept.values())
    _write_table(csv_path, rows)
    parquet = _write_parquet(out / "results.parquet", rows)
    fig_path = plot_overview(rows, out / "overview.png", title=config.name) if figure else None
    return SweepResult(
        config=config,
        out_dir=out,
        rows=rows,
        ran=tuple(ran),
        skipped=len(points) - len(pending),
        elapsed_s=time.perf_counter() - started,
        workers=n_workers,
        executor=label,
        figure=fig_path,
        parquet=parquet,
        csv=csv_path,
    )


# ----------------------------------------------------------------------------------------------------------------
# figure


def _is_complete_grid(rows: Sequence[Mapping[str, Any]], xs: Sequence[float], ys: Sequence[float]) -> bool:
    cells = {(r["path_angle_deg"], r["x_r"]) for r in rows}
    return len(cells) == len(rows) == len(xs) * len(ys)


def plot_overview(rows: Sequence[Mapping[str, Any]], path: str | Path, *, title: str = "sweep") -> Path:
    """Draw the backward-motion duration of P0 [s] over path angle [deg] and x_r [m], one panel per y_r.

    A complete grid in (path_angle_deg, x_r) becomes a heat map with the seconds written in the
    cells; anything else (random sampling, several values of the other parameters) becomes a
    scatter plot. Failed points are grey crosses. With more than six distinct y_r values all
    points share one panel, coloured the same way.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    p = Path(path)
    y_values = sorted({r["y_r"] for r in rows})
    groups: list[tuple[str, list[Mapping[str, Any]]]]
    if 1 <= len(y_values) <= 6:
        groups = [(f"y_r = {y:g} m", [r for r in rows if r["y_r"] == y]) for y in y_values]
        groups.reverse()  # left of the platform on top
    else:
        groups = [("any y_r", list(rows))]
    ok_back = [r["backward_motion_s"] for r in rows if r["status"] == "ok"]
    vmax = max([*ok_back, 1e-3])
    norm = Normalize(vmin=0.0, vmax=vmax)
    cmap = "magma_r"
    n_cols = max(len({r["path_angle_deg"] for r in g}) for _, g in groups) if rows else 1
    n_rows = max(len({r["x_r"] for r in g}) for _, g in groups) if rows else 1
    panel_h = min(4.0, max(2.0, 0.42 * n_rows + 1.2))
    fig = Figure(figsize=(min(16.0, max(6.5, 0.45 * n_cols + 2.5)), panel_h * len(groups) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(groups), 1, squeeze=False)[:, 0]
    mappable = None
    for ax, (label, group) in zip(axes, groups):
        xs = sorted({r["path_angle_deg"] for r in group})
        ys = sorted({r["x_r"] for r in group})
        if group and _is_complete_grid(group, xs, ys):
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
                cmap=cmap,
                norm=norm,
                edgecolors="white",
                linewidth=0.3,
            )
            ax.set_facecolor("0.85")
            fi, fj = np.nonzero(failed)
            ax.plot(fj, fi, "x", color="0.35", markersize=6, linestyle="none")
            if len(xs) <= 36 and len(ys) <= 12:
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
            step = max(1, len(xs) // 36)
            ax.set_xticks(range(0, len(xs), step), [f"{xs[k]:g}" for k in range(0, len(xs), step)])
            ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        else:
            ok = [r for r in group if r["status"] == "ok"]
            bad = [r for r in group if r["status"] != "ok"]
            mappable = ax.scatter(
                [r["path_angle_deg"] for r in ok],
                [r["x_r"] for r in ok],
                c=[r["backward_motion_s"] for r in ok],
                cmap=cmap,
                norm=norm,
                s=30,
                edgecolors="0.3",
                linewidths=0.3,
            )
            ax.plot([r["path_angle_deg"] for r in bad], [r["x_r"] for r in bad], "x", color="0.35", linestyle="none")
        ax.set_xlabel("path angle [deg]")
        ax.set_ylabel("x_r [m]")
        ax.set_title(f"Pr at {label} in the Pc frame", fontsize=10)
    if mappable is not None:
        fig.colorbar(mappable, ax=list(axes), label="P0 backward-motion duration [s]", shrink=0.9)
    n_failed = sum(1 for r in rows if r["status"] != "ok")
    failed_note = f", {n_failed} failed (grey x)" if n_failed else ""
    fig.suptitle(f"{title}: time P0 moves backward [s] ({len(rows)} runs{failed_note})", fontsize=11)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=130)
    return p


# ----------------------------------------------------------------------------------------------------------------
# command line


def _cli_sweep(args: argparse.Namespace) -> int:
    config = SweepConfig.from_json(args.config)
    print(
        f"sweep '{config.name}': {config.n_points} points ({config.sampling}), "
        f"{config.duration_s:g} s at {config.control_rate_hz:g} Hz each",
        flush=True,
    )
    result = run_sweep(config, args.out, workers=args.workers, progress=args.progress, scheduler=args.scheduler)
    print(result.summary())
    return 0


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``mobman sweep CONFIG --out DIR [--workers N] [--scheduler tcp://...] [--no-progress]``.

    ``subparsers`` is what ``ArgumentParser.add_subparsers()`` returned; the command's handler is
    stored as ``func`` (returns the exit code) and raises :class:`MobmanError` on bad input.
    """
    sp = subparsers.add_parser(
        "sweep",
        help="a parameter sweep of the paper case on a local process pool or a Dask cluster",
        description="Run a parameter sweep of the paper case (see docs/sweeps.md). Restarting it on the same "
        "--out directory runs only the points missing from results.csv.",
    )
    sp.add_argument("config", help="sweep configuration (JSON)")
    sp.add_argument("--out", required=True, help="output directory (results.csv, config.json, overview.png)")
    sp.add_argument("--workers", type=int, default=None, help="local worker processes (default: number of CPUs)")
    sp.add_argument("--scheduler", default=None, help="address of a running Dask scheduler, e.g. tcp://host:8786")
    sp.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    sp.set_defaults(func=_cli_sweep)
    return sp


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m mobman.studies.sweep CONFIG --out DIR ...``: the sweep command on its own."""
    import sys

    parser = argparse.ArgumentParser(prog="python -m mobman.studies.sweep")
    add_cli(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["sweep", *(sys.argv[1:] if argv is None else argv)])
    try:
        return int(args.func(args))
    except MobmanError as exc:
        print(f"mobman sweep: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
