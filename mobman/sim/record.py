"""The record of one run: :class:`RunInfo`, typed, validated and frozen, and its one JSON format.

A run's record says what was simulated and how: the robot, the mode, Pr, the options, the gains, the full-mode
choices (coordination, limits, plant, backends, actuation, sensing, faults, obstacles), the caller's labels
(:class:`RunLabel`) and, once the run is over, how it ended (:class:`RunOutcome`). The builders of
:mod:`mobman.sim.paper_loop` and :mod:`mobman.sim.full_loop` make it (``Simulation.info``),
:meth:`mobman.sim.runner.Simulation.run` adds the outcome, and the result carries it unchanged
(:attr:`mobman.sim.results.SimulationResult.info`) to the saved log, the figures and the HTML page. Its parts are
held as the objects the run used (:class:`mobman.description.obstacles.World`,
:class:`mobman.control.whole_body.CoordinationGains`, :class:`mobman.sim.options.SimulationOptions`, ...).

:meth:`RunInfo.to_json` writes the ``.json`` beside a saved ``.npz`` and :meth:`RunInfo.from_json` reads it back
as an equal RunInfo; a text that is not JSON, not a run record, or has a missing, unknown or malformed entry is
refused with a :class:`mobman.errors.RecordError` naming the source and the entry. The format (one JSON object,
keys sorted; ``docs/runs.md`` lists every entry) is the one mobman has always written; only the caller's own
entries (:attr:`RunLabel.extra`) sit under one key, ``"extra"``. This module is the only code that reads a run's
record by its keys.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any, TypeVar, get_args

import numpy as np
from numpy.typing import ArrayLike

from mobman.control.clearance import ClearanceOptions
from mobman.control.gains import Gains
from mobman.control.servo import ServoOptions
from mobman.control.velocity import VelocityGains
from mobman.control.whole_body import Compensation, Coordination, CoordinationGains
from mobman.core.model import MobileManipulator
from mobman.description.limits import JointLimits, PlatformLimits, RobotLimits
from mobman.description.obstacles import World, world_from_data
from mobman.description.paper_model import platform_parameters
from mobman.errors import InputError, RecordError
from mobman.sim.actuation import ActuationOptions
from mobman.sim.choices import LIMIT_HANDLINGS, MODES, Mode
from mobman.sim.faults import Faults
from mobman.sim.options import SimulationOptions
from mobman.sim.sensing import SensingOptions

#: A caller's own entry (:attr:`RunLabel.extra`): a JSON scalar.
Scalar = str | int | float | bool | None


# --------------------------------------------------------------------------- plain values


def _plain(value: Any) -> Any:
    """``value`` in plain Python: arrays, lists and tuples as (nested) tuples, NumPy scalars as bool, int or
    float (an int stays an int, so the JSON keeps its numbers as they were given)."""
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return tuple(_plain(v) for v in value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def _number(name: str, value: Any) -> float:
    """A finite real number (an int or a float, not a bool), as it was given; :class:`InputError` otherwise."""
    value = _plain(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    return value


def _numbers(name: str, value: Any, n: int | None = None) -> tuple[float, ...]:
    """A tuple of finite numbers (``n`` of them when given)."""
    items = _plain(value)
    if not isinstance(items, tuple) or (n is not None and len(items) != n):
        raise InputError(f"{name} must be {n if n is not None else 'a sequence of'} numbers, got {value!r}")
    return tuple(_number(f"{name}[{i}]", x) for i, x in enumerate(items))


def _pair(name: str, value: Any) -> tuple[float, float]:
    a, b = _numbers(name, value, 2)
    return a, b


def _text(name: str, value: Any, *, optional: bool = False) -> Any:
    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise InputError(f"{name} must be a string, got {value!r}")
    return value


def _plain_gains(gains: Gains) -> Gains:
    """``gains`` with plain values (a vector or matrix as nested tuples), so that records compare equal."""
    return Gains(_plain(gains.kp), _plain(gains.kd))


def _jsonable(value: Any) -> Any:
    """``value`` as JSON data: tuples as lists, non-finite floats as None (JSON null)."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in value]
    value = _plain(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# --------------------------------------------------------------------------- the parts of a record


@dataclass(frozen=True)
class PlatformRecord:
    """The seed's platform parameters read off a robot's model, arm excluded
    (:func:`mobman.description.paper_model.platform_parameters`); the seed's notation.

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
            object.__setattr__(self, f.name, _number(f"platform parameter {f.name}", getattr(self, f.name)))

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
        object.__setattr__(self, "l1_m", _number("arm l1_m", self.l1_m))
        object.__setattr__(self, "l2_m", _number("arm l2_m", self.l2_m))
        object.__setattr__(self, "base_platform_m", _pair("arm base_platform_m", self.base_platform_m))
        if _number("arm elbow_sign", self.elbow_sign) not in (1, -1):
            raise InputError(f"arm elbow_sign must be +1 or -1, got {self.elbow_sign!r}")
        object.__setattr__(self, "elbow_sign", _plain(self.elbow_sign))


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
        _text("backends plant", self.plant)
        _text("backends law", self.law)
        _text("backends distances", self.distances, optional=True)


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
            _text(f"label {name}", getattr(self, name), optional=True)
        for name in ("path_angle_deg", "path_speed_m_s"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _number(f"label {name}", getattr(self, name)))
        if self.platform_outline_m is not None:
            outline = _plain(self.platform_outline_m)
            if not isinstance(outline, tuple):
                raise InputError(f"label platform_outline_m must be a sequence of (x, y), got {outline!r}")
            pairs = tuple(_pair(f"label platform_outline_m[{i}]", p) for i, p in enumerate(outline))
            object.__setattr__(self, "platform_outline_m", pairs)
        raw = self.extra
        items = list(raw.items()) if isinstance(raw, Mapping) else list(raw)
        extra: dict[str, Scalar] = {}
        for item in items:
            if not isinstance(item, tuple) or len(item) != 2 or not isinstance(item[0], str) or not item[0]:
                raise InputError(f"label extra must map names to JSON scalars, got {raw!r}")
            name, value = item[0], _plain(item[1])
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
    """

    completed: bool
    near_singular_samples: int
    first_near_singular_time_s: float | None = None
    stopped: str | None = None
    log_fields: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.completed, bool):
            raise InputError(f"completed must be True or False, got {self.completed!r}")
        count = _plain(self.near_singular_samples)
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise InputError(f"near_singular_samples must be an integer >= 0, got {count!r}")
        object.__setattr__(self, "near_singular_samples", count)
        if self.first_near_singular_time_s is not None:
            first = _number("first_near_singular_time_s", self.first_near_singular_time_s)
            object.__setattr__(self, "first_near_singular_time_s", first)
        _text("stopped", self.stopped, optional=True)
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


@dataclass(frozen=True)
class RunInfo:
    """The record of one run (module docstring): what was simulated, how, and how it ended.

    Every run records the entries up to ``label``; a paper-mode run also ``arm``; a full-mode run also the
    entries from ``backends`` to ``sensing`` (None in paper mode), and, with a world of obstacles, ``world``,
    ``world_start_margin_m`` and ``clearance``. The fields are checked when the record is made, and values such
    as gains and postures are stored as plain numbers and tuples, so that a record read back from its JSON
    compares equal.

    Attributes:
        robot: the robot's name (:attr:`mobman.core.model.MobileManipulator.name`).
        mode: "paper" (the seed's platform law, kinematic arm) or "full" (the whole-body law).
        platform_parameters: the platform's parameters in the seed's notation (:class:`PlatformRecord`).
        reference_point_platform_m: Pr (x, y) in the platform frame [m].
        reference_point_pc_frame_m: Pr (x, y) relative to the platform mass centre Pc, platform axes [m].
        options: duration, control rate, substeps, logging, backend (:class:`SimulationOptions`).
        integrator: how the plant was integrated between control samples, in words.
        gains: :class:`mobman.control.gains.Gains` (paper mode, eq. 23) or
            :class:`mobman.control.whole_body.CoordinationGains` (full mode).
        max_manipulability: the reference manipulability w: the planar arm's maximum l1 l2 [m^2] (paper mode),
            w at the preferred posture [m^2 for a planar arm, m^3 for a spatial one] (full mode).
        label: the caller's names for the run (:class:`RunLabel`).
        arm: the kinematic arm (paper mode; :class:`PaperArm`).
        backends: who computed the plant, the law and the distances (:class:`Backends`).
        compensation: the coupling the torque law used ("full", "platform", "arm", "none").
        coordination: the division of labour, "arm_leads" or "seed" (:mod:`mobman.control.whole_body`).
        ee_dims: the end effector's controlled coordinates, 2 (x, y) or 3 (x, y, z).
        preferred_arm_q: the preferred arm posture held in the null space [rad; m for a prismatic joint].
        redundant: whether the arm has more joints than the outputs need (a null space).
        weight: W of the weighted least-norm inverse, (n_nu, n_nu) as nested tuples; None: the identity.
        faults: sensor noise, saturation, payload, wrong wheel radius (:class:`mobman.sim.faults.Faults`).
        limits: the limits the law and the actuators respected (:class:`mobman.description.limits.RobotLimits`),
            or None.
        limit_handling: with ``limits``: "qp" (the limited law) or "clip" (the actuators clip); else None.
        plant: "exact" (mobman's reduced dynamics) or "mujoco".
        actuation: the torque or velocity interface and its delay (:class:`mobman.sim.actuation.ActuationOptions`;
            outside velocity mode its velocity-mode settings are dropped, in velocity mode the defaults are
            filled in).
        sensing: what the controller measured (:class:`mobman.sim.sensing.SensingOptions`).
        world: the obstacles around the robot (:class:`mobman.description.obstacles.World`), or None.
        world_start_margin_m: with ``world``: the margin of the start pose's check [m]
            (:data:`mobman.sim.choices.START_CLEARANCE_MARGIN_M`).
        clearance: the avoiding law's margins and rates (:class:`mobman.control.clearance.ClearanceOptions`);
            None when the run did not avoid the obstacles (or had none).
        outcome: how the run ended (:class:`RunOutcome`); None for a run not yet run (``Simulation.info``).
    """

    robot: str
    mode: Mode
    platform_parameters: PlatformRecord
    reference_point_platform_m: tuple[float, float]
    reference_point_pc_frame_m: tuple[float, float]
    options: SimulationOptions
    integrator: str
    gains: Gains | CoordinationGains
    max_manipulability: float
    label: RunLabel = RunLabel()
    arm: PaperArm | None = None
    backends: Backends | None = None
    compensation: Compensation | None = None
    coordination: Coordination | None = None
    ee_dims: int | None = None
    preferred_arm_q: tuple[float, ...] | None = None
    redundant: bool | None = None
    weight: tuple[tuple[float, ...], ...] | None = None
    faults: Faults | None = None
    limits: RobotLimits | None = None
    limit_handling: str | None = None
    plant: str | None = None
    actuation: ActuationOptions | None = None
    sensing: SensingOptions | None = None
    world: World | None = None
    world_start_margin_m: float | None = None
    clearance: ClearanceOptions | None = None
    outcome: RunOutcome | None = None

    def __post_init__(self) -> None:
        _text("robot", self.robot)
        if self.mode not in MODES:
            raise InputError(f"mode must be one of {MODES}, got {self.mode!r}")
        _instance("platform_parameters", self.platform_parameters, PlatformRecord)
        for name in ("reference_point_platform_m", "reference_point_pc_frame_m"):
            object.__setattr__(self, name, _pair(name, getattr(self, name)))
        _instance("options", self.options, SimulationOptions)
        _text("integrator", self.integrator)
        object.__setattr__(self, "max_manipulability", _number("max_manipulability", self.max_manipulability))
        _instance("label", self.label, RunLabel)
        _instance("outcome", self.outcome, RunOutcome, optional=True)
        if self.mode == "paper":
            self._check_paper()
        else:
            self._check_full()

    def _check_paper(self) -> None:
        object.__setattr__(self, "gains", _plain_gains(_instance("gains", self.gains, Gains)))
        _instance("arm", self.arm, PaperArm)
        given = [f.name for f in fields(self) if f.name in _FULL_ONLY and getattr(self, f.name) is not None]
        if given:
            raise InputError(f"a paper-mode run has no {given[0]}; got {getattr(self, given[0])!r}")

    def _check_full(self) -> None:
        if self.arm is not None:
            raise InputError("a full-mode run has no kinematic arm (arm applies to paper mode)")
        gains = _instance("gains", self.gains, CoordinationGains)
        plain = CoordinationGains(
            end_effector=_plain_gains(_instance("gains end_effector", gains.end_effector, Gains)),
            reference_point=_plain_gains(_instance("gains reference_point", gains.reference_point, Gains)),
            posture_kp=_number("gains posture_kp", gains.posture_kp),
            posture_kd=_number("gains posture_kd", gains.posture_kd),
        )
        object.__setattr__(self, "gains", plain)
        _instance("backends", self.backends, Backends)
        _choice("compensation", self.compensation, get_args(Compensation))
        _choice("coordination", self.coordination, get_args(Coordination))
        dims = _plain(self.ee_dims)
        if not isinstance(dims, int) or isinstance(dims, bool) or dims not in (2, 3):
            raise InputError(f"ee_dims must be 2 or 3, got {self.ee_dims!r}")
        object.__setattr__(self, "ee_dims", dims)
        object.__setattr__(self, "preferred_arm_q", _numbers("preferred_arm_q", self.preferred_arm_q))
        if not isinstance(_plain(self.redundant), bool):
            raise InputError(f"redundant must be True or False, got {self.redundant!r}")
        object.__setattr__(self, "redundant", _plain(self.redundant))
        if self.weight is not None:
            rows = _plain(self.weight)
            if not isinstance(rows, tuple) or not rows:
                raise InputError(f"weight must be a square matrix or None (the identity), got {self.weight!r}")
            matrix = tuple(_numbers(f"weight[{i}]", row, len(rows)) for i, row in enumerate(rows))
            object.__setattr__(self, "weight", matrix)
        _instance("faults", self.faults, Faults)
        _instance("limits", self.limits, RobotLimits, optional=True)
        if self.limits is None and self.limit_handling is not None:
            raise InputError(f"limit_handling applies to a run with limits, got {self.limit_handling!r}")
        if self.limits is not None:
            _choice("limit_handling", self.limit_handling, LIMIT_HANDLINGS)
        _text("plant", self.plant)
        actuation = _instance("actuation", self.actuation, ActuationOptions)
        object.__setattr__(self, "actuation", _plain_actuation(actuation))
        _instance("sensing", self.sensing, SensingOptions)
        _instance("world", self.world, World, optional=True)
        _instance("clearance", self.clearance, ClearanceOptions, optional=True)
        if self.world is None:
            if self.world_start_margin_m is not None or self.clearance is not None:
                raise InputError("world_start_margin_m and clearance apply to a run with a world of obstacles")
        else:
            margin = _number("world_start_margin_m", self.world_start_margin_m)
            object.__setattr__(self, "world_start_margin_m", margin)

    @property
    def control_rate_hz(self) -> float:
        """The control rate [Hz] (of :attr:`options`)."""
        return self.options.control_rate_hz

    @property
    def avoidance(self) -> bool:
        """Whether the law kept its clearances from the obstacles (a world and ``clearance`` given)."""
        return self.clearance is not None

    # ----------------------------------------------------------------------- JSON

    def to_dict(self) -> dict[str, Any]:
        """The record as JSON data (what :meth:`to_json` writes)."""
        data: dict[str, Any] = {
            "mode": self.mode,
            "robot": self.robot,
            "platform_parameters": dataclasses.asdict(self.platform_parameters),
            "reference_point_platform_m": self.reference_point_platform_m,
            "reference_point_pc_frame_m": self.reference_point_pc_frame_m,
            "control_rate_hz": self.options.control_rate_hz,
            "options": dataclasses.asdict(self.options),
            "integrator": self.integrator,
            "gains": _gains_data(self.gains),
            "max_manipulability": self.max_manipulability,
        }
        data.update(_label_data(self.label))
        if self.arm is not None:
            a = self.arm
            data["arm"] = {"l1": a.l1_m, "l2": a.l2_m, "base_platform_m": a.base_platform_m, "elbow_sign": a.elbow_sign}
        if self.mode == "full":
            data.update(self._full_data())
        if self.world is not None:
            data.update(world=self.world.as_metadata(), world_start_margin_m=self.world_start_margin_m)
            data["avoidance"] = self.clearance is not None
            if self.clearance is not None:
                data["clearance"] = self.clearance.as_metadata()
        if self.outcome is not None:
            o = self.outcome
            data.update(completed=o.completed, near_singular_samples=o.near_singular_samples)
            data.update(first_near_singular_time_s=o.first_near_singular_time_s, log_fields=dict(o.log_fields))
            if o.stopped is not None:
                data["stopped"] = o.stopped
        return _jsonable(data)

    def _full_data(self) -> dict[str, Any]:
        assert self.backends is not None and self.faults is not None and self.sensing is not None
        assert self.actuation is not None
        data: dict[str, Any] = {
            "backend": self.backends.plant,
            "law_backend": self.backends.law,
            "compensation": self.compensation,
            "coordination": self.coordination,
            "ee_dims": self.ee_dims,
            "preferred_arm_q": self.preferred_arm_q,
            "redundant": self.redundant,
            "weight": "identity" if self.weight is None else self.weight,
            "faults": {**dataclasses.asdict(self.faults), "description": self.faults.describe()},
            "limits": None if self.limits is None else self.limits.as_metadata(),
            "limit_handling": self.limit_handling,
            "plant": self.plant,
            "actuation": self.actuation.as_metadata(),
            "sensing": {**dataclasses.asdict(self.sensing), "description": self.sensing.describe()},
        }
        if self.backends.distances is not None:
            data["distance_backend"] = self.backends.distances
        return data

    def to_json(self) -> str:
        """The record as JSON text: one object, keys sorted, indented by 2, with a final newline."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n"

    @classmethod
    def from_json(cls, text: str, source: str = "the run record") -> RunInfo:
        """The record of JSON ``text`` (as :meth:`to_json` writes it); ``source`` names it in errors.

        Raises:
            RecordError: ``text`` is not JSON, not a run record (no ``mode``, ``robot`` and ``options``), or
                an entry is missing, unknown, or of the wrong kind or value (the message names it).
        """
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise RecordError(
                f"{source} is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
            ) from None
        return cls.from_dict(data, source)

    @classmethod
    def from_dict(cls, data: Any, source: str = "the run record") -> RunInfo:
        """The record of JSON data (as :meth:`to_dict` gives it); errors as :meth:`from_json`."""
        if not isinstance(data, dict) or not {"mode", "robot", "options"} <= set(data):
            found = sorted(data) if isinstance(data, dict) else type(data).__name__
            raise RecordError(
                f"{source} is not a mobman run record (a JSON object with the entries 'mode', 'robot', 'options' "
                f"and the rest that a run writes); found {found}"
            )
        return _read_record(_Reader(data, source, ""))


_FULL_ONLY = (
    "backends", "compensation", "coordination", "ee_dims", "preferred_arm_q", "redundant", "weight", "faults",
    "limits", "limit_handling", "plant", "actuation", "sensing", "world", "world_start_margin_m", "clearance",
)  # fmt: skip

_T = TypeVar("_T")


def _instance(name: str, value: Any, cls: type[_T], *, optional: bool = False) -> Any:
    """``value``, checked to be a ``cls`` (or None with ``optional``)."""
    if not isinstance(value, cls) and not (optional and value is None):
        raise InputError(f"{name} must be a {cls.__name__}, got {value!r}")
    return value


def _choice(name: str, value: Any, choices: tuple[Any, ...]) -> None:
    if value not in choices:
        raise InputError(f"{name} must be one of {choices}, got {value!r}")


def _plain_actuation(actuation: ActuationOptions) -> ActuationOptions:
    """The interface as recorded: velocity-mode settings only in velocity mode, with their defaults filled in."""
    if actuation.mode != "velocity":
        return ActuationOptions(mode=actuation.mode, delay_periods=int(actuation.delay_periods))
    return dataclasses.replace(
        actuation,
        delay_periods=int(actuation.delay_periods),
        velocity_gains=actuation.velocity_gains or VelocityGains(),
        servo=actuation.servo or ServoOptions(),
    )


def _gains_data(gains: Gains | CoordinationGains) -> dict[str, Any]:
    if isinstance(gains, Gains):
        return gains.as_dict()
    return {
        "end_effector": gains.end_effector.as_dict(),
        "reference_point": gains.reference_point.as_dict(),
        "posture_kp": gains.posture_kp,
        "posture_kd": gains.posture_kd,
    }


#: :class:`RunLabel`'s entries at the top level of the JSON: field -> key.
_LABEL_KEYS = {
    "case": "case",
    "title": "title",
    "path": "path",
    "path_angle_deg": "path_angle_deg",
    "path_speed_m_s": "path_speed_m_s",
    "platform_outline_m": "platform_outline_m",
}


def _label_data(label: RunLabel) -> dict[str, Any]:
    data = {key: getattr(label, name) for name, key in _LABEL_KEYS.items() if getattr(label, name) is not None}
    if label.extra:
        data["extra"] = dict(label.extra)
    return data


# --------------------------------------------------------------------------- reading


class _Reader:
    """The entries of one JSON object of a record, read by key and checked by kind; :meth:`done` refuses the
    entries no one read. Every message names the source and the entry's path (``gains.end_effector.kp``)."""

    def __init__(self, data: Mapping[str, Any], source: str, path: str):
        self.data, self.source, self.path = data, source, path
        self.read: set[str] = set()

    def where(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, message: str) -> RecordError:
        return RecordError(f"{self.source}: entry '{self.where(key)}' {message}")

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str) -> Any:
        if key not in self.data:
            raise RecordError(f"{self.source} misses entry '{self.where(key)}'")
        self.read.add(key)
        return self.data[key]

    def optional(self, key: str, read: Callable[[str], _T]) -> _T | None:
        if key not in self.data:
            return None
        if self.data[key] is None:
            self.read.add(key)
            return None
        return read(key)

    def number(self, key: str, *, nullable: bool = False) -> Any:
        value = self.raw(key)
        if value is None and nullable:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f"must be a number, got {value!r}")
        return value

    def integer(self, key: str) -> int:
        value = self.raw(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"must be an integer, got {value!r}")
        return value

    def boolean(self, key: str) -> bool:
        value = self.raw(key)
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {value!r}")
        return value

    def text(self, key: str, *, nullable: bool = False) -> Any:
        value = self.raw(key)
        if value is None and nullable:
            return None
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {value!r}")
        return value

    def numbers(self, key: str, n: int | None = None, *, nullable: bool = False) -> tuple[Any, ...]:
        value = self.raw(key)
        count = "" if n is None else f"{n} "
        if not isinstance(value, list) or (n is not None and len(value) != n):
            raise self.error(key, f"must be a list of {count}numbers, got {value!r}")
        for x in value:
            if (x is None and not nullable) or isinstance(x, bool) or not isinstance(x, (int, float, type(None))):
                raise self.error(key, f"must hold numbers{' or null' if nullable else ''}, got {x!r}")
        return tuple(value)

    def lists(self, key: str) -> list[Any]:
        value = self.raw(key)
        if not isinstance(value, list):
            raise self.error(key, f"must be a list, got {value!r}")
        return value

    def object(self, key: str) -> _Reader:
        value = self.raw(key)
        if not isinstance(value, dict):
            raise self.error(key, f"must be a JSON object, got {value!r}")
        return _Reader(value, self.source, self.where(key))

    def build(self, key: str, make: Callable[[], _T]) -> _T:
        """``make()``, its :class:`InputError` or ``TypeError`` turned into a :class:`RecordError` naming ``key``."""
        try:
            return make()
        except (InputError, TypeError, ValueError) as exc:
            where = self.where(key) if key else self.path
            raise RecordError(f"{self.source}: entry '{where}': {exc}" if where else f"{self.source}: {exc}") from None

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.read)
        if unknown:
            more = f" (and {len(unknown) - 1} more)" if len(unknown) > 1 else ""
            raise RecordError(f"{self.source} has unknown entry '{self.where(unknown[0])}'{more}")


#: How :func:`_fields_of` reads a dataclass field, by its annotation (any other: a string).
_KINDS = {"float": "number", "int": "integer", "bool": "boolean", "float | None": "nullable"}


def _fields_of(reader: _Reader, cls: type[_T], *, ignore: tuple[str, ...] = ()) -> _T:
    """An options dataclass written by :func:`dataclasses.asdict` (entries ``ignore`` are derived and skipped)."""
    values: dict[str, Any] = {}
    for f in fields(cls):  # type: ignore[arg-type]
        kind = _KINDS.get(f.type if isinstance(f.type, str) else getattr(f.type, "__name__", ""), "text")
        if kind == "nullable":
            values[f.name] = reader.number(f.name, nullable=True)
        else:
            values[f.name] = getattr(reader, kind)(f.name)
    for key in ignore:
        reader.text(key)
    reader.done()
    return reader.build("", lambda: cls(**values))


def _read_gains(reader: _Reader) -> Gains:
    def gain(key: str) -> Any:
        value = reader.raw(key)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok and not (isinstance(value, list) and value):
            raise reader.error(key, f"must be a number, or a list of numbers or of rows, got {value!r}")
        return _plain(value)

    kp, kd = gain("kp"), gain("kd")
    reader.done()
    return reader.build("", lambda: Gains(kp, kd))


def _read_coordination_gains(reader: _Reader) -> CoordinationGains:
    ee, pr = _read_gains(reader.object("end_effector")), _read_gains(reader.object("reference_point"))
    kp, kd = reader.number("posture_kp"), reader.number("posture_kd")
    reader.done()
    return reader.build("", lambda: CoordinationGains(ee, pr, kp, kd))


def _read_limits(reader: _Reader) -> RobotLimits:
    names = reader.lists("joint_names")
    effort, velocity = reader.numbers("effort", nullable=True), reader.numbers("velocity", nullable=True)
    lower, upper = reader.numbers("lower", nullable=True), reader.numbers("upper", nullable=True)
    platform = _fields_of(reader.object("platform"), PlatformLimits)
    reader.done()
    return reader.build("", lambda: RobotLimits(JointLimits(tuple(names), effort, velocity, lower, upper), platform))


def _read_clearance(reader: _Reader) -> ClearanceOptions:
    values = {
        "margin_m": reader.number("margin_m"),
        "self_margin_m": reader.number("self_margin_m"),
        "influence_m": reader.number("influence_m"),
        "arm_influence_m": reader.number("arm_influence_m"),
        "barrier_rate": reader.number("barrier_rate_1_s"),
        "arm_barrier_rate": reader.number("arm_barrier_rate_1_s"),
        "self_collision": reader.boolean("self_collision"),
        "detour": reader.boolean("detour"),
        "vertex_band_m": reader.number("vertex_band_m", nullable=True),
    }
    reader.done()
    return reader.build("", lambda: ClearanceOptions(**values))


def _read_actuation(reader: _Reader) -> ActuationOptions:
    mode, delay = reader.text("mode"), reader.integer("delay_periods")
    if mode != "velocity":
        reader.done()
        return reader.build("", lambda: ActuationOptions(mode=mode, delay_periods=delay))
    wheel = reader.number("wheel_acceleration_m_s2")
    gains = _fields_of(reader.object("velocity_gains"), VelocityGains)
    servo = _fields_of(reader.object("servo"), ServoOptions)
    reader.done()
    return reader.build("", lambda: ActuationOptions(mode, delay, gains, servo, wheel))


def _read_label(reader: _Reader) -> RunLabel:
    values: dict[str, Any] = {
        "case": reader.optional("case", reader.text),
        "title": reader.optional("title", reader.text),
        "path": reader.optional("path", reader.text),
        "path_angle_deg": reader.optional("path_angle_deg", reader.number),
        "path_speed_m_s": reader.optional("path_speed_m_s", reader.number),
    }
    if reader.has("platform_outline_m"):
        rows = reader.lists("platform_outline_m")
        values["platform_outline_m"] = reader.build("platform_outline_m", lambda: tuple(tuple(r) for r in rows))
    if reader.has("extra"):
        extra = reader.object("extra")
        values["extra"] = tuple(extra.data.items())
        extra.read.update(extra.data)
    return reader.build("", lambda: RunLabel(**values))


def _read_outcome(reader: _Reader) -> RunOutcome | None:
    keys = ("completed", "near_singular_samples", "first_near_singular_time_s", "log_fields")
    if not any(reader.has(k) for k in keys):
        return None
    completed, count = reader.boolean("completed"), reader.integer("near_singular_samples")
    first = reader.number("first_near_singular_time_s", nullable=True)
    fields_reader = reader.object("log_fields")
    log_fields = tuple((k, fields_reader.text(k)) for k in list(fields_reader.data))
    stopped = reader.optional("stopped", reader.text)
    return reader.build("", lambda: RunOutcome(completed, count, first, stopped, log_fields))


def _read_record(r: _Reader) -> RunInfo:
    mode = r.text("mode")
    if mode not in MODES:
        raise r.error("mode", f"must be one of {MODES}, got {mode!r}")
    options = _fields_of(r.object("options"), SimulationOptions)
    rate = r.number("control_rate_hz")
    if rate != options.control_rate_hz:
        raise r.error("control_rate_hz", f"is {rate!r} but options.control_rate_hz is {options.control_rate_hz!r}")
    common: dict[str, Any] = {
        "robot": r.text("robot"),
        "mode": mode,
        "platform_parameters": _fields_of(r.object("platform_parameters"), PlatformRecord),
        "reference_point_platform_m": r.numbers("reference_point_platform_m", 2),
        "reference_point_pc_frame_m": r.numbers("reference_point_pc_frame_m", 2),
        "options": options,
        "integrator": r.text("integrator"),
        "max_manipulability": r.number("max_manipulability"),
        "label": _read_label(r),
        "outcome": _read_outcome(r),
    }
    if mode == "paper":
        arm = r.object("arm")
        l1, l2, elbow = arm.number("l1"), arm.number("l2"), arm.number("elbow_sign")
        base = arm.numbers("base_platform_m", 2)
        arm.done()
        common["arm"] = arm.build("", lambda: PaperArm(l1, l2, (base[0], base[1]), elbow))
        common["gains"] = _read_gains(r.object("gains"))
    else:
        common.update(_read_full(r))
    r.done()
    return r.build("", lambda: RunInfo(**common))


def _read_full(r: _Reader) -> dict[str, Any]:
    weight: Any = r.raw("weight")
    if weight == "identity":
        weight = None
    elif not isinstance(weight, list) or not all(isinstance(row, list) for row in weight):
        raise r.error("weight", f"must be 'identity' or a list of rows, got {weight!r}")
    limits = None if r.raw("limits") is None else _read_limits(r.object("limits"))  # null: no limits
    values: dict[str, Any] = {
        "gains": _read_coordination_gains(r.object("gains")),
        "backends": Backends(r.text("backend"), r.text("law_backend"), r.optional("distance_backend", r.text)),
        "compensation": r.text("compensation"),
        "coordination": r.text("coordination"),
        "ee_dims": r.integer("ee_dims"),
        "preferred_arm_q": r.numbers("preferred_arm_q"),
        "redundant": r.boolean("redundant"),
        "weight": weight,
        "faults": _fields_of(r.object("faults"), Faults, ignore=("description",)),
        "limits": limits,
        "limit_handling": r.text("limit_handling", nullable=True),
        "plant": r.text("plant"),
        "actuation": _read_actuation(r.object("actuation")),
        "sensing": _fields_of(r.object("sensing"), SensingOptions, ignore=("description",)),
    }
    if r.has("world"):
        values["world"] = r.build("world", lambda: world_from_data(r.raw("world"), "the world"))
        values["world_start_margin_m"] = r.number("world_start_margin_m")
        avoidance = r.boolean("avoidance")
        clearance = r.optional("clearance", lambda key: _read_clearance(r.object(key)))
        if avoidance != (clearance is not None):
            which = "misses" if avoidance else "has"
            raise r.error("avoidance", f"is {str(avoidance).lower()} but the record {which} 'clearance'")
        values["clearance"] = clearance
    return values


def record_for(
    robot: MobileManipulator,
    mode: Mode,
    reference_point_m: ArrayLike,
    options: SimulationOptions,
    label: RunLabel | None,
    *,
    integrator: str | None = None,
    **entries: Any,
) -> RunInfo:
    """The record of a run of ``robot`` about to start: the entries every run has (Pr in the platform frame
    ``reference_point_m`` [m] and relative to Pc, the platform's parameters, the options, the caller's ``label``,
    the ``integrator``, by default RK4 with the options' substeps) and the mode's ``entries`` (fields of
    :class:`RunInfo`)."""
    pr = np.asarray(reference_point_m, dtype=float)
    return RunInfo(
        robot=robot.name,
        mode=mode,
        platform_parameters=PlatformRecord.of(robot),
        reference_point_platform_m=_pair("reference_point_platform_m", pr.tolist()),
        reference_point_pc_frame_m=_pair("Pr - Pc", (pr - np.asarray(robot.platform_com_m)).tolist()),
        options=options,
        integrator=integrator or f"RK4, {options.substeps} step(s) per control period, torques held",
        label=label if label is not None else RunLabel(),
        **entries,
    )
