"""The one JSON format of a run record: reading a record back, every entry checked by kind.

With messages that name the source and the entry (:func:`read_record_data`, :func:`read_record`). A record's parts are
written by :func:`mobman.sim.record.values.gains_data` and :func:`mobman.sim.record.parts.label_data` (through
:meth:`mobman.sim.record.RunInfo.to_dict`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import fields
from typing import Any

from mobman.control.clearance import ClearanceOptions
from mobman.control.gains import Gains
from mobman.control.servo import ServoOptions
from mobman.control.velocity import VelocityGains
from mobman.control.whole_body import CoordinationGains
from mobman.core.orientation import OrientationTask
from mobman.description.base_profile import AxisProfile, BaseProfile
from mobman.description.drive_profile import drive_profile_from_data
from mobman.description.limits import JointLimits, PlatformLimits, RobotLimits
from mobman.description.obstacles import world_from_data
from mobman.errors import InputError, RecordError
from mobman.sim.actuation import ActuationOptions
from mobman.sim.choices import MODES
from mobman.sim.faults import Faults
from mobman.sim.options import SimulationOptions
from mobman.sim.record.info import RunInfo
from mobman.sim.record.parts import Backends, PaperArm, PlatformRecord, RunLabel, RunOutcome
from mobman.sim.record.values import (
    T,
    as_plain,
)
from mobman.sim.sensing import SensingOptions

# --------------------------------------------------------------------------- reading


class _Reader:
    """The entries of one JSON object of a record, read by key and checked by kind.

    :meth:`done` refuses the entries no one read. Every message names the source and the entry's path
    (``gains.end_effector.kp``).
    """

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

    def optional(self, key: str, read: Callable[[str], T]) -> T | None:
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

    def build(self, key: str, make: Callable[[], T]) -> T:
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


def _fields_of(reader: _Reader, cls: type[T], *, ignore: tuple[str, ...] = (), later: tuple[str, ...] = ()) -> T:
    """An options dataclass written by :func:`dataclasses.asdict` (entries ``ignore`` are derived and skipped).

    ``later``: fields added since records were first written; a record without one takes the field's default.
    """
    values: dict[str, Any] = {}
    for f in fields(cls):  # type: ignore[arg-type]
        if f.name in later and not reader.has(f.name):
            continue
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
        return as_plain(value)

    kp, kd = gain("kp"), gain("kd")
    reader.done()
    return reader.build("", lambda: Gains(kp, kd))


def _read_orientation(reader: _Reader) -> OrientationTask:
    kind, axis = reader.text("kind"), reader.numbers("tool_axis", 3)
    reader.done()
    return reader.build("", lambda: OrientationTask(kind, (axis[0], axis[1], axis[2])))


def _read_coordination_gains(reader: _Reader) -> CoordinationGains:
    ee, pr = _read_gains(reader.object("end_effector")), _read_gains(reader.object("reference_point"))
    kp, kd = reader.number("posture_kp"), reader.number("posture_kd")
    default = CoordinationGains().orientation  # records of runs before orientation tasks do not name them
    orientation = reader.optional("orientation", lambda key: _read_gains(reader.object(key))) or default
    reader.done()
    return reader.build("", lambda: CoordinationGains(ee, pr, kp, kd, orientation))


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


def _read_base_profile(reader: _Reader) -> BaseProfile:
    linear = _fields_of(reader.object("linear"), AxisProfile)
    angular = _fields_of(reader.object("angular"), AxisProfile)
    keys = ("cmd_vel_timeout_s", "wheel_radius_m", "wheel_separation_m")
    scalars = {k: reader.number(k, nullable=True) for k in keys}
    source = reader.text("source")
    reader.done()
    return reader.build("", lambda: BaseProfile(linear, angular, source=source, **scalars))


def _read_actuation(reader: _Reader) -> ActuationOptions:
    mode, delay = reader.text("mode"), reader.integer("delay_periods")
    profile = _read_base_profile(reader.object("base_profile")) if "base_profile" in reader.data else None
    drives = None
    if reader.has("drives"):
        data = reader.object("drives").data
        drives = reader.build("drives", lambda: drive_profile_from_data(data, "the record's drives"))
    if mode != "velocity":
        reader.done()
        return reader.build("", lambda: ActuationOptions(mode=mode, delay_periods=delay, base_profile=profile,
                                                         drives=drives))  # fmt: skip
    wheel = reader.number("wheel_acceleration_m_s2")
    gains = _fields_of(reader.object("velocity_gains"), VelocityGains)
    servo = _fields_of(reader.object("servo"), ServoOptions) if reader.has("servo") else None
    period = reader.integer("command_period") if "command_period" in reader.data else 1
    reader.done()
    return reader.build("", lambda: ActuationOptions(mode, delay, gains, servo, wheel, profile, period, drives))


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
    stopped, verdict = reader.optional("stopped", reader.text), reader.optional("verdict", reader.text)
    return reader.build("", lambda: RunOutcome(completed, count, first, stopped, log_fields, verdict))


def read_record_data(data: Mapping[str, Any], source: str) -> RunInfo:
    """The record held by the JSON object ``data`` read from ``source``.

    A :class:`RecordError` naming the entry when it holds none.
    """
    return read_record(_Reader(data, source, ""))


def read_record(r: _Reader) -> RunInfo:
    """The record read by ``r``: its common entries, then the paper arm and gains or the full mode's entries.

    Raises:
        RecordError: an entry missing, unknown or of the wrong kind, or the entries inconsistent (a
            ``control_rate_hz`` other than the options', an unknown mode), naming the entry.
    """
    mode = r.text("mode")
    if mode not in MODES:
        raise r.error("mode", f"must be one of {MODES}, got {mode!r}")
    options = _fields_of(r.object("options"), SimulationOptions, later=("tracking_tolerance_m",))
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
        "orientation": r.optional("orientation", lambda key: _read_orientation(r.object(key))),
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
