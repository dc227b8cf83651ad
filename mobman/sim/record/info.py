"""The record of one run, :class:`RunInfo`, and :func:`record_for`, which the builders use to make it."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, fields
from typing import Any, get_args

import numpy as np
from numpy.typing import ArrayLike

from mobman.control.clearance import ClearanceOptions
from mobman.control.gains import Gains
from mobman.control.whole_body import Compensation, Coordination, CoordinationGains
from mobman.core.model import MobileManipulator
from mobman.core.orientation import OrientationTask
from mobman.description.limits import RobotLimits
from mobman.description.obstacles import World
from mobman.errors import InputError, RecordError
from mobman.sim.actuation import ActuationOptions
from mobman.sim.choices import LIMIT_HANDLINGS, MODES, Mode
from mobman.sim.faults import Faults
from mobman.sim.options import SimulationOptions
from mobman.sim.record.parts import Backends, PaperArm, PlatformRecord, RunLabel, RunOutcome, label_data
from mobman.sim.record.values import (
    as_plain,
    checked_choice,
    checked_instance,
    checked_number,
    checked_numbers,
    checked_pair,
    checked_text,
    gains_data,
    jsonable,
    plain_actuation,
    plain_gains,
)
from mobman.sim.sensing import SensingOptions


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
    orientation: OrientationTask | None = None

    def __post_init__(self) -> None:
        checked_text("robot", self.robot)
        if self.mode not in MODES:
            raise InputError(f"mode must be one of {MODES}, got {self.mode!r}")
        checked_instance("platform_parameters", self.platform_parameters, PlatformRecord)
        for name in ("reference_point_platform_m", "reference_point_pc_frame_m"):
            object.__setattr__(self, name, checked_pair(name, getattr(self, name)))
        checked_instance("options", self.options, SimulationOptions)
        checked_text("integrator", self.integrator)
        object.__setattr__(self, "max_manipulability", checked_number("max_manipulability", self.max_manipulability))
        checked_instance("label", self.label, RunLabel)
        checked_instance("outcome", self.outcome, RunOutcome, optional=True)
        if self.mode == "paper":
            self._check_paper()
        else:
            self._check_full()

    def _check_paper(self) -> None:
        object.__setattr__(self, "gains", plain_gains(checked_instance("gains", self.gains, Gains)))
        checked_instance("arm", self.arm, PaperArm)
        given = [f.name for f in fields(self) if f.name in _FULL_ONLY and getattr(self, f.name) is not None]
        if given:
            raise InputError(f"a paper-mode run has no {given[0]}; got {getattr(self, given[0])!r}")

    def _check_full(self) -> None:
        if self.arm is not None:
            raise InputError("a full-mode run has no kinematic arm (arm applies to paper mode)")
        gains = checked_instance("gains", self.gains, CoordinationGains)
        plain = CoordinationGains(
            end_effector=plain_gains(checked_instance("gains end_effector", gains.end_effector, Gains)),
            reference_point=plain_gains(checked_instance("gains reference_point", gains.reference_point, Gains)),
            posture_kp=checked_number("gains posture_kp", gains.posture_kp),
            posture_kd=checked_number("gains posture_kd", gains.posture_kd),
            orientation=plain_gains(checked_instance("gains orientation", gains.orientation, Gains)),
        )
        if self.orientation is not None:
            checked_instance("orientation", self.orientation, OrientationTask)
        object.__setattr__(self, "gains", plain)
        checked_instance("backends", self.backends, Backends)
        checked_choice("compensation", self.compensation, get_args(Compensation))
        checked_choice("coordination", self.coordination, get_args(Coordination))
        dims = as_plain(self.ee_dims)
        if not isinstance(dims, int) or isinstance(dims, bool) or dims not in (2, 3):
            raise InputError(f"ee_dims must be 2 or 3, got {self.ee_dims!r}")
        object.__setattr__(self, "ee_dims", dims)
        object.__setattr__(self, "preferred_arm_q", checked_numbers("preferred_arm_q", self.preferred_arm_q))
        if not isinstance(as_plain(self.redundant), bool):
            raise InputError(f"redundant must be True or False, got {self.redundant!r}")
        object.__setattr__(self, "redundant", as_plain(self.redundant))
        if self.weight is not None:
            rows = as_plain(self.weight)
            if not isinstance(rows, tuple) or not rows:
                raise InputError(f"weight must be a square matrix or None (the identity), got {self.weight!r}")
            matrix = tuple(checked_numbers(f"weight[{i}]", row, len(rows)) for i, row in enumerate(rows))
            object.__setattr__(self, "weight", matrix)
        checked_instance("faults", self.faults, Faults)
        checked_instance("limits", self.limits, RobotLimits, optional=True)
        if self.limits is None and self.limit_handling is not None:
            raise InputError(f"limit_handling applies to a run with limits, got {self.limit_handling!r}")
        if self.limits is not None:
            checked_choice("limit_handling", self.limit_handling, LIMIT_HANDLINGS)
        checked_text("plant", self.plant)
        actuation = checked_instance("actuation", self.actuation, ActuationOptions)
        object.__setattr__(self, "actuation", plain_actuation(actuation))
        checked_instance("sensing", self.sensing, SensingOptions)
        checked_instance("world", self.world, World, optional=True)
        checked_instance("clearance", self.clearance, ClearanceOptions, optional=True)
        if self.world is None:
            if self.world_start_margin_m is not None or self.clearance is not None:
                raise InputError("world_start_margin_m and clearance apply to a run with a world of obstacles")
        else:
            margin = checked_number("world_start_margin_m", self.world_start_margin_m)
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
            "gains": gains_data(self.gains),
            "max_manipulability": self.max_manipulability,
        }
        data.update(label_data(self.label))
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
            if o.verdict is not None:
                data["verdict"] = o.verdict
        return jsonable(data)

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
        if self.orientation is not None:
            data["orientation"] = dataclasses.asdict(self.orientation)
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
        from mobman.sim.record.json_format import read_record_data  # it makes RunInfo objects

        return read_record_data(data, source)


_FULL_ONLY = (
    "backends", "compensation", "coordination", "ee_dims", "preferred_arm_q", "redundant", "weight", "faults",
    "limits", "limit_handling", "plant", "actuation", "sensing", "world", "world_start_margin_m", "clearance",
)  # fmt: skip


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
    """The record of a run of ``robot`` about to start: the entries every run has and the mode's ``entries``.

    Every run has Pr in the platform frame ``reference_point_m`` [m] and relative to Pc, the platform's parameters, the
    options, the caller's ``label`` and the ``integrator`` (by default RK4 with the options' substeps); the mode's
    ``entries`` are fields of :class:`RunInfo`.
    """
    pr = np.asarray(reference_point_m, dtype=float)
    return RunInfo(
        robot=robot.name,
        mode=mode,
        platform_parameters=PlatformRecord.of(robot),
        reference_point_platform_m=checked_pair("reference_point_platform_m", pr.tolist()),
        reference_point_pc_frame_m=checked_pair("Pr - Pc", (pr - np.asarray(robot.platform_com_m)).tolist()),
        options=options,
        integrator=integrator or f"RK4, {options.substeps} step(s) per control period, torques held",
        label=label if label is not None else RunLabel(),
        **entries,
    )
