"""The parts of a run record: the platform's parameters, the paper arm, the backends, the label, the outcome."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from mobman.core.model import MobileManipulator
from mobman.description.paper_model import platform_parameters
from mobman.errors import InputError
from mobman.sim.record.values import (
    Scalar,
    as_plain,
    checked_number,
    checked_pair,
    checked_text,
)


@dataclass(frozen=True)
class PlatformRecord:
    """The seed's platform parameters read off a robot's model, arm excluded; the seed's notation.

    Read by :func:`mobman.description.paper_model.platform_parameters`.

    Attributes:
        m_c: chassis mass [kg].
        m_w: mass of each driving wheel [kg].
        r: wheel radius [m].
        b: half-track [m].
        d: distance from P0 forward to the chassis mass centre Pc [m].
        I_c: yaw inertia of the chassis about Pc [kg m^2].
        I_w: inertia of each wheel about its axle [kg m^2].
        I_m: inertia of each wheel about a diameter [kg m^2].
    """

    m_c: float
    m_w: float
    r: float
    b: float
    d: float
    I_c: float
    I_w: float
    I_m: float

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, checked_number(f"platform parameter {f.name}", getattr(self, f.name)))

    @classmethod
    def of(cls, robot: MobileManipulator) -> PlatformRecord:
        """The parameters of ``robot``."""
        return cls(**platform_parameters(robot))


@dataclass(frozen=True)
class PaperArm:
    """The kinematic planar two-link arm of a paper-mode run (:class:`mobman.core.planar_arm.PlanarTwoLinkArm`).

    Attributes:
        l1_m: length of the first link [m].
        l2_m: length of the second link [m].
        base_platform_m: (x, y) of its first joint in the platform frame [m].
        elbow_sign: +1 or -1, the elbow branch the arm starts on and keeps.
    """

    l1_m: float
    l2_m: float
    base_platform_m: tuple[float, float]
    elbow_sign: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "l1_m", checked_number("arm l1_m", self.l1_m))
        object.__setattr__(self, "l2_m", checked_number("arm l2_m", self.l2_m))
        object.__setattr__(self, "base_platform_m", checked_pair("arm base_platform_m", self.base_platform_m))
        if checked_number("arm elbow_sign", self.elbow_sign) not in (1, -1):
            raise InputError(f"arm elbow_sign must be +1 or -1, got {self.elbow_sign!r}")
        object.__setattr__(self, "elbow_sign", as_plain(self.elbow_sign))


@dataclass(frozen=True)
class Backends:
    """Who computed a full-mode run (chosen by :attr:`mobman.sim.options.SimulationOptions.backend`).

    Attributes:
        plant: "python" or "native" (mobman's RK4 of the reduced dynamics, in Python or the compiled kernels),
            or "mujoco" (:mod:`mobman.sim.mujoco`).
        law: "python" or "native": the whole-body law.
        distances: "python" or "native": the avoiding law's distances; None for a law without clearance rows.
    """

    plant: str
    law: str
    distances: str | None = None

    def __post_init__(self) -> None:
        checked_text("backends plant", self.plant)
        checked_text("backends law", self.law)
        checked_text("backends distances", self.distances, optional=True)


@dataclass(frozen=True)
class RunLabel:
    """What the caller says about a run, for file names, tables and titles; every entry is optional.

    Attributes:
        case: a short name of the run (table rows, figure file names).
        title: one line for the figures' and the HTML page's titles.
        path: the name of the end-effector path (:data:`mobman.studies.scenarios.PATH_NAMES`).
        path_angle_deg: the direction of a straight path [deg].
        path_speed_m_s: its speed [m/s].
        platform_outline_m: the platform outline the top views draw, a closed polygon in the platform frame,
            one (x, y) [m] per corner (default: the footprint of the robot's visual geometry).
        extra: the caller's own entries, name -> JSON scalar (str, int, float, bool or None), as pairs sorted by
            name (a mapping is accepted too).
    """

    case: str | None = None
    title: str | None = None
    path: str | None = None
    path_angle_deg: float | None = None
    path_speed_m_s: float | None = None
    platform_outline_m: tuple[tuple[float, float], ...] | None = None
    extra: tuple[tuple[str, Scalar], ...] = ()

    def __post_init__(self) -> None:
        for name in ("case", "title", "path"):
            checked_text(f"label {name}", getattr(self, name), optional=True)
        for name in ("path_angle_deg", "path_speed_m_s"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, checked_number(f"label {name}", getattr(self, name)))
        if self.platform_outline_m is not None:
            outline = as_plain(self.platform_outline_m)
            if not isinstance(outline, tuple):
                raise InputError(f"label platform_outline_m must be a sequence of (x, y), got {outline!r}")
            pairs = tuple(checked_pair(f"label platform_outline_m[{i}]", p) for i, p in enumerate(outline))
            object.__setattr__(self, "platform_outline_m", pairs)
        raw = self.extra
        items = list(raw.items()) if isinstance(raw, Mapping) else list(raw)
        extra: dict[str, Scalar] = {}
        for item in items:
            if not isinstance(item, tuple) or len(item) != 2 or not isinstance(item[0], str) or not item[0]:
                raise InputError(f"label extra must map names to JSON scalars, got {raw!r}")
            name, value = item[0], as_plain(item[1])
            if value is not None and not isinstance(value, (str, int, float, bool)):
                raise InputError(f"label extra entry {name!r} must be a str, int, float, bool or None, got {value!r}")
            if isinstance(value, float) and not math.isfinite(value):
                raise InputError(f"label extra entry {name!r} must be finite, got {value!r}")
            extra[name] = value
        object.__setattr__(self, "extra", tuple(sorted(extra.items())))


@dataclass(frozen=True)
class RunOutcome:
    """How a run ended, and what it logged.

    Attributes:
        completed: False when the run stopped early (a :class:`mobman.errors.SimulationError` carries it).
        near_singular_samples: control samples with sigma_min(Phi) below
            :attr:`mobman.sim.options.SimulationOptions.sigma_warning` [1].
        first_near_singular_time_s: the time of the first of them [s]; None when there was none.
        stopped: why the run stopped early (the error's message); None when it completed.
        log_fields: the log's entries, each with what it holds (:data:`mobman.sim.results.LOG_FIELDS`), as pairs
            sorted by name.
        verdict: a completed full-mode run: whether it delivered its task, in one line
            (:func:`mobman.sim.verdict.run_verdict`); None otherwise.
    """

    completed: bool
    near_singular_samples: int
    first_near_singular_time_s: float | None = None
    stopped: str | None = None
    log_fields: tuple[tuple[str, str], ...] = ()
    verdict: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.completed, bool):
            raise InputError(f"completed must be True or False, got {self.completed!r}")
        count = as_plain(self.near_singular_samples)
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise InputError(f"near_singular_samples must be an integer >= 0, got {count!r}")
        object.__setattr__(self, "near_singular_samples", count)
        if self.first_near_singular_time_s is not None:
            first = checked_number("first_near_singular_time_s", self.first_near_singular_time_s)
            object.__setattr__(self, "first_near_singular_time_s", first)
        checked_text("stopped", self.stopped, optional=True)
        checked_text("verdict", self.verdict, optional=True)
        raw = self.log_fields
        items = list(raw.items()) if isinstance(raw, Mapping) else list(raw)
        for item in items:
            if not isinstance(item, tuple) or len(item) != 2 or not all(isinstance(x, str) for x in item):
                raise InputError(f"log_fields must map entry names to descriptions, got {raw!r}")
        object.__setattr__(self, "log_fields", tuple(sorted(dict(items).items())))

    @property
    def logged(self) -> tuple[str, ...]:
        """The names of the log's entries, sorted."""
        return tuple(name for name, _ in self.log_fields)


# --------------------------------------------------------------------------- the record


#: :class:`RunLabel`'s entries at the top level of the JSON: field -> key.
LABEL_KEYS = {
    "case": "case",
    "title": "title",
    "path": "path",
    "path_angle_deg": "path_angle_deg",
    "path_speed_m_s": "path_speed_m_s",
    "platform_outline_m": "platform_outline_m",
}


def label_data(label: RunLabel) -> dict[str, Any]:
    """``label`` as top-level JSON entries (keys of :data:`LABEL_KEYS`, the entries that are set, and ``extra``)."""
    data = {key: getattr(label, name) for name, key in LABEL_KEYS.items() if getattr(label, name) is not None}
    if label.extra:
        data["extra"] = dict(label.extra)
    return data
