"""The sweep configuration: which mode, what to vary, how to sample it and how long each run is."""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mobman._validation import read_text
from mobman.errors import InputError
from mobman.studies.sweep.axes import grid_axis, number, random_axis
from mobman.studies.sweep.choices import CHOICE_KEYS, FullChoices
from mobman.studies.sweep.schema import MODES, SPECS, point_id

_SAMPLINGS = ("grid", "random")
_CONFIG_KEYS = frozenset(
    {"name", "mode", "sampling", "parameters", "samples", "seed", "duration_s", "control_rate_hz", "settle_time_s"}
    | set(CHOICE_KEYS)
)


def _normalize_parameters(raw: Any, sampling: str, mode: str) -> tuple[tuple[str, tuple[float, ...]], ...]:
    """``(name, values)`` pairs (or a mapping) as checked axes, sorted in the order of the mode's parameters."""
    specs = {p.name: p for p in SPECS[mode]}
    pairs = list(raw.items()) if isinstance(raw, Mapping) else list(raw)
    normalized: dict[str, tuple[float, ...]] = {}
    for pair in pairs:
        if not isinstance(pair, (tuple, list)) or len(pair) != 2:
            raise InputError(f"parameters must be (name, values) pairs, got {pair!r}")
        name, spec = pair
        if name not in specs:
            raise InputError(
                f"unknown sweep parameter {name!r} for mode {mode!r}; the parameters are {', '.join(specs)}"
            )
        if name in normalized:
            raise InputError(f"sweep parameter {name!r} is given twice")
        param = specs[name]
        normalized[name] = grid_axis(param, spec) if sampling == "grid" else random_axis(param, spec)
    return tuple((n, normalized[n]) for n in specs if n in normalized)


def _split_settings(settings: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword settings of :meth:`SweepConfig.grid` and :meth:`SweepConfig.random`, run-level choices gathered.

    The run-level choices (``robot=``, ``path=``, ...) go into ``choices``.
    """
    out = {k: v for k, v in settings.items() if k not in CHOICE_KEYS}
    given = {k: v for k, v in settings.items() if k in CHOICE_KEYS}
    if given:
        if out.get("mode", "paper") != "full":
            raise InputError(
                f'{", ".join(sorted(given))}: run-level choices are for "mode": "full"; a paper-mode sweep runs '
                "the paper robot on a straight line"
            )
        out["choices"] = FullChoices(**given)
    return out


@dataclass(frozen=True)
class SweepConfig:
    """What to sweep and how long each run is.

    Build it with :meth:`grid`, :meth:`random`, :meth:`from_dict` or :meth:`from_json`; the
    constructor accepts the normalized form.

    Attributes:
        parameters: ``(name, values)`` pairs, names from :data:`PARAMETERS` (paper mode) or
            :data:`FULL_PARAMETERS` (full mode), sorted in that order.
            For ``sampling="grid"``: the values of the axis (one value = fixed). For
            ``sampling="random"``: ``(low, high)`` of a uniform range, or ``(value,)`` (fixed).
            Parameters not listed take :data:`DEFAULTS` (:data:`FULL_DEFAULTS`).
        sampling: ``"grid"`` (cartesian product of the axes) or ``"random"``.
        samples: number of random points (random sampling only, >= 1).
        seed: seed of the random points (random sampling only).
        duration_s: simulated time of each run [s] (> 0).
        control_rate_hz: control rate of each run [Hz] (> 0).
        settle_time_s: the errors ``*_after_settle_m`` are taken after this time [s];
            ``None`` = min(5 s, duration_s / 2).
        name: label of the sweep (figure titles).
        mode: ``"paper"`` (the seed's paper case, the default) or ``"full"`` (whole-body runs of a named
            robot on a named path).
        choices: the run-level choices of a full-mode sweep (default :class:`FullChoices`); ``None`` in
            paper mode.
    """

    parameters: tuple[tuple[str, tuple[float, ...]], ...] = ()
    sampling: str = "grid"
    samples: int = 0
    seed: int = 0
    duration_s: float = 10.0
    control_rate_hz: float = 1000.0
    settle_time_s: float | None = None
    name: str = "sweep"
    mode: str = "paper"
    choices: FullChoices | None = None

    def __post_init__(self) -> None:
        if self.sampling not in _SAMPLINGS:
            raise InputError(f"sampling must be one of {_SAMPLINGS}, got {self.sampling!r}")
        self._check_mode()
        object.__setattr__(self, "parameters", _normalize_parameters(self.parameters, self.sampling, self.mode))
        self._check_samples_and_seed()
        self._normalize_run_settings()
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"name must be a non-empty string, got {self.name!r}")
        if self.n_points > 1_000_000:
            raise InputError(f"the sweep has {self.n_points} points; split it (at most 1,000,000)")

    def _check_mode(self) -> None:
        if self.mode not in MODES:
            raise InputError(f"mode must be one of {', '.join(MODES)}; got {self.mode!r}")
        if self.mode == "paper" and self.choices is not None:
            raise InputError('run-level choices (robot, path, ...) are for "mode": "full"')
        if self.mode == "full":
            if self.choices is None:
                object.__setattr__(self, "choices", FullChoices())
            elif not isinstance(self.choices, FullChoices):
                raise InputError(f"choices must be a FullChoices, got {type(self.choices).__name__}")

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
        """A grid sweep.

        ``parameters`` maps a name to a number, a list of values or ``{"start", "stop", "step"}`` (stop included);
        ``settings`` are the other fields and, in full mode, the run-level choices (``robot="tiago"``,
        ``path="circle"``, ...).
        """
        return cls(parameters=tuple(parameters.items()), sampling="grid", **_split_settings(settings))

    @classmethod
    def random(cls, parameters: Mapping[str, Any], samples: int, seed: int = 0, **settings: Any) -> SweepConfig:
        """A random sweep of ``samples`` points.

        ``parameters`` maps a name to a number (fixed) or ``{"low", "high"}`` (uniform); ``settings`` are the other
        fields and, in full mode, the run-level choices (``robot="tiago"``, ``path="circle"``, ...).
        """
        return cls(
            parameters=tuple(parameters.items()), sampling="random", samples=samples, seed=seed,
            **_split_settings(settings),
        )  # fmt: skip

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
        return cls(parameters=tuple(params.items()), **_split_settings(kwargs))

    @classmethod
    def from_json(cls, path: str | Path) -> SweepConfig:
        """Read a configuration from a JSON file."""
        p = Path(path)
        text = read_text(p, "sweep configuration")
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
        out: dict[str, Any] = {"name": self.name}
        if self.choices is not None:
            out.update(mode=self.mode, **self.choices.as_dict())
        out.update(sampling=self.sampling, parameters=params)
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

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The mode's parameters, in the order of grid expansion, hashing and the random streams."""
        return tuple(p.name for p in SPECS[self.mode])

    def points(self) -> list[dict[str, Any]]:
        """Every point, as the ``dict`` :func:`~mobman.studies.sweep.run_point` takes, in index order.

        A grid expands to the cartesian product of its axes, the last of the mode's parameters
        varying fastest. Random points draw each ranged parameter from its own stream seeded by
        ``(seed, parameter position)``, so more samples extend the list and adding a parameter
        leaves the other parameters' draws unchanged. A full-mode point also carries ``mode`` and
        the run-level choices.
        """
        return list(self.iter_points())

    def iter_points(self) -> Iterator[dict[str, Any]]:
        """:meth:`points`, one at a time: a sweep of a million points starts without holding them all.

        The random draws are made at once (8 bytes a point and parameter); the grid and the points' dicts and ids
        as they are taken.
        """
        fixed: dict[str, Any] = {} if self.choices is None else {"mode": self.mode, **self.choices.as_dict()}
        run = {
            "duration_s": self.duration_s,
            "control_rate_hz": self.control_rate_hz,
            "settle_time_s": self.effective_settle_time_s,
        }
        names = self.parameter_names
        rows = self._grid_rows() if self.sampling == "grid" else zip(*self._random_columns().values())
        for i, values in enumerate(rows):
            point: dict[str, Any] = {**fixed, **dict(zip(names, values)), **run}
            yield {"index": i, "point_id": point_id(point), **point}

    def _grid_rows(self) -> Iterator[tuple[float | int, ...]]:
        """Each grid point's parameter values, in the mode's order, the last parameter varying fastest."""
        given = dict(self.parameters)
        specs = SPECS[self.mode]
        axes = [[_typed(p.kind, v) for v in given.get(p.name, (p.default,))] for p in specs]
        return itertools.product(*axes)

    def _random_columns(self) -> dict[str, Sequence[Any]]:
        """Each parameter's value at every random point, one random stream per ranged parameter."""
        given = dict(self.parameters)
        n = self.n_points
        columns: dict[str, Sequence[Any]] = {}
        for j, p in enumerate(SPECS[self.mode]):
            spec = given.get(p.name, (p.default,))
            if len(spec) == 2:
                rng = np.random.default_rng([int(self.seed), j])
                if p.kind == "integer":
                    columns[p.name] = rng.integers(int(spec[0]), int(spec[1]), size=n).tolist()
                else:
                    columns[p.name] = (rng.uniform(spec[0], spec[1], size=n) + 0.0).tolist()
            else:
                columns[p.name] = itertools.repeat(_typed(p.kind, spec[0]), n)  # type: ignore[assignment]
        return columns


def _typed(kind: str, value: float) -> float | int:
    """``value`` as an ``int`` for an integer parameter, else as a float."""
    return int(value) if kind == "integer" else float(value)
