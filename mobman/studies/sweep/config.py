"""The sweep configuration: what to vary, how to sample it and how long each run is."""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mobman.errors import InputError
from mobman.studies.sweep.axes import grid_axis, number, random_axis
from mobman.studies.sweep.schema import DEFAULTS, PARAMETERS, point_id

_SAMPLINGS = ("grid", "random")
_CONFIG_KEYS = frozenset(
    {"name", "sampling", "parameters", "samples", "seed", "duration_s", "control_rate_hz", "settle_time_s"}
)


def _normalize_parameters(raw: Any, sampling: str) -> tuple[tuple[str, tuple[float, ...]], ...]:
    """``(name, values)`` pairs (or a mapping) as checked axes, sorted in the order of :data:`PARAMETERS`."""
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
        normalized[name] = grid_axis(name, spec) if sampling == "grid" else random_axis(name, spec)
    return tuple((n, normalized[n]) for n in PARAMETERS if n in normalized)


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
        object.__setattr__(self, "parameters", _normalize_parameters(self.parameters, self.sampling))
        self._check_samples_and_seed()
        self._normalize_run_settings()
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"name must be a non-empty string, got {self.name!r}")
        if self.n_points > 1_000_000:
            raise InputError(f"the sweep has {self.n_points} points; split it (at most 1,000,000)")

    def _check_samples_and_seed(self) -> None:
        if isinstance(self.samples, bool) or not isinstance(self.samples, (int, np.integer)):
            raise InputError(f"samples must be an integer, got {self.samples!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise InputError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.sampling == "random" and self.samples < 1:
            raise InputError(f"random sampling needs samples >= 1, got {self.samples!r}")
        if self.sampling == "grid" and self.samples != 0:
            raise InputError("samples is for random sampling; a grid has as many points as the product of its axes")

    def _normalize_run_settings(self) -> None:
        """Check duration [s], control rate [Hz] and settle time [s] and store them as floats."""
        duration = number("duration_s", self.duration_s)
        rate = number("control_rate_hz", self.control_rate_hz)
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
            settle = number("settle_time_s", self.settle_time_s)
            if not 0.0 <= settle <= duration:
                raise InputError(f"settle_time_s must lie in [0, duration_s = {duration}], got {settle!r}")
            object.__setattr__(self, "settle_time_s", settle)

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
        """Every point, as the ``dict`` :func:`~mobman.studies.sweep.run_point` takes, in index order.

        A grid expands to the cartesian product of its axes, the last parameter of
        :data:`PARAMETERS` varying fastest. Random points draw each ranged parameter from its
        own stream seeded by ``(seed, parameter position)``, so more samples extend the list
        and adding a parameter leaves the other parameters' draws unchanged.
        """
        columns = self._grid_columns() if self.sampling == "grid" else self._random_columns()
        run = {
            "duration_s": self.duration_s,
            "control_rate_hz": self.control_rate_hz,
            "settle_time_s": self.effective_settle_time_s,
        }
        out = []
        for i in range(self.n_points):
            point: dict[str, Any] = {name: columns[name][i] for name in PARAMETERS}
            point.update(run)
            out.append({"index": i, "point_id": point_id(point), **point})
        return out

    def _grid_columns(self) -> dict[str, list[float]]:
        """Each parameter's value at every grid point, the last parameter varying fastest."""
        given = dict(self.parameters)
        axes = [given.get(name, (DEFAULTS[name],)) for name in PARAMETERS]
        combos = list(itertools.product(*axes))
        return {name: [float(c[j]) for c in combos] for j, name in enumerate(PARAMETERS)}

    def _random_columns(self) -> dict[str, list[float]]:
        """Each parameter's value at every random point, one random stream per ranged parameter."""
        given = dict(self.parameters)
        n = self.n_points
        columns: dict[str, list[float]] = {}
        for j, name in enumerate(PARAMETERS):
            spec = given.get(name, (DEFAULTS[name],))
            if len(spec) == 2:
                rng = np.random.default_rng([int(self.seed), j])
                columns[name] = [float(x) + 0.0 for x in rng.uniform(spec[0], spec[1], size=n)]
            else:
                columns[name] = [spec[0]] * n
        return columns
