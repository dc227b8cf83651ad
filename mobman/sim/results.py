"""Simulation results: a named object holding the log arrays and the run's record (:class:`RunInfo`).

Saved as ``<name>.npz`` (the arrays) plus ``<name>.json`` (the record, :meth:`RunInfo.to_json`), so a
run can be reloaded without mobman too (``numpy.load``, ``json.load``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.description.obstacles import World
from mobman.description.saved_robot import ROBOT_KEY_PREFIX, robot_entries, robot_from_entries
from mobman.errors import InputError, MobmanError
from mobman.sim.record import RunInfo

#: What each log entry holds, with its unit (documentation, and the saved record's ``log_fields``).
LOG_FIELDS: dict[str, str] = {
    "t": "time [s]",
    "q": "Pinocchio configuration of the whole robot, (N, nq)",
    "coords": "minimal coordinates (x, y, phi, joints) of the whole robot, (N, nv) [m, rad]",
    "v": "Pinocchio velocity of the whole robot, root in the platform frame, (N, nv) [m/s, rad/s]",
    "q_paper": "seed coordinates (xc, yc, phi, theta_r, theta_l) [m, m, rad, rad, rad]",
    "nu": "independent velocities (theta_r_dot, theta_l_dot[, arm rates]) [rad/s; m/s for a prismatic joint]",
    "tau": "efforts (tau_r, tau_l[, arm]) applied from this sample until the next [N m; N for a prismatic joint]",
    "y": "controlled outputs, world frame [m]",
    "y_des": "desired outputs, world frame [m]",
    "ee": "end-effector position, world frame [m]",
    "ee_des": "desired end-effector position (the path), world frame [m]",
    "pr": "reference point Pr, world frame (x, y) [m]",
    "p0": "axle midpoint P0, world frame (x, y) [m]",
    "pc": "platform mass centre Pc, world frame (x, y) [m]",
    "v_p0": "forward velocity of P0 [m/s]",
    "manipulability": "arm manipulability sqrt(det J J^T) [m^2 for a planar arm, m^3 for a spatial one]",
    "arm_q": "arm joint positions [rad; m for a prismatic joint]",
    "sigma_min": "smallest singular value of the decoupling matrix Phi",
    "limited": "1 where the law's input broke a limit or a clearance row and the limited law's QP chose it, or Pr's "
    "target was moved round an obstacle, else 0",
    "ee_relaxation_m_s2": "end effector's commanded acceleration the limits did not allow [m/s^2] (velocity "
    "interface: its commanded velocity [m/s])",
    "pr_relaxation_m_s2": "Pr's commanded acceleration the limits did not allow [m/s^2] (velocity interface: [m/s])",
    "soft_violation": "largest violation of a rate, position, platform or clearance row the QP could not meet "
    "(0: none)",
    "soft_kind": "the kind of row violated most where soft_violation exceeds 1e-9, as its index in "
    "mobman.control.constrained.SOFT_KINDS (1 rates, 2 positions, 3 platform, 4 clearances, 5 command rates, "
    "6 command positions, 7 command accelerations, 8 twist, 9 command clearances; 0: none)",
    "clearance_rows": "clearance rows binding at the law's input (obstacle avoidance; 0 without it) [1]",
    "detour_m": "how far Pr's target was moved out of the grown obstacles (obstacle avoidance) [m]",
    "pr_plan": "Pr's planned position (x, y) in W as the law followed it, NaN without a plan (planner) [m]",
    "plan_age_s": "how long before the plan in use had been asked for, NaN without one (planner) [s]",
    "pose_est": "platform pose (x, y, phi) as the controller estimates it (odometry, fixes, noise) [m, rad]",
    "ee_est": "end-effector position as the controller estimates it, in its estimated world frame [m]",
    "slip": "platform twist minus the rolling wheels' (forward [m/s], lateral [m/s], yaw [rad/s])",
    "nu_cmd": "velocity interface: commanded wheel and arm joint rates [rad/s or m/s]",
    "base_limited": "velocity interface: 1 where the emulated base controller's limiter changed the law's twist "
    "(a base profile given), else 0",
    "base_stopped": "velocity interface: 1 where the emulated base controller stopped the base, its last command "
    "older than its cmd_vel_timeout (commands lost, Faults.command_loss_s), else 0",
}


@dataclass(frozen=True)
class SavedResult:
    """Paths of a saved result."""

    npz: Path
    json: Path


@dataclass
class SimulationResult:
    """The log of one run.

    Attributes:
        log: name -> array, first axis = logged samples (see :data:`LOG_FIELDS`).
        info: the run's record (:class:`mobman.sim.record.RunInfo`: robot, mode, gains, rate, ..., and how the
            run ended); None for a log that no run made.
        robot: the simulated robot, used for animations and limit checks; :meth:`save` stores its URDF and the
            loader's choices, from which :meth:`rebuilt_robot` rebuilds it for a loaded result.
    """

    log: dict[str, FloatArray]
    info: RunInfo | None = None
    robot: MobileManipulator | None = None
    _saved_robot: tuple[dict[str, np.ndarray], str] = dataclasses.field(
        default_factory=lambda: ({}, "this result"), repr=False, compare=False
    )

    def __getitem__(self, key: str) -> FloatArray:
        try:
            return self.log[key]
        except KeyError:
            raise InputError(f"log has no entry {key!r}; it has {sorted(self.log)}") from None

    def __len__(self) -> int:
        return int(self.log["t"].shape[0]) if "t" in self.log else 0

    @property
    def completed(self) -> bool:
        """False when the run stopped early; True for a log without an outcome.

        Its record's :attr:`RunOutcome.stopped <mobman.sim.record.RunOutcome.stopped>` says why.
        """
        return self.info is None or self.info.outcome is None or self.info.outcome.completed

    @property
    def world(self) -> World | None:
        """The obstacles the run recorded (:attr:`RunInfo.world <mobman.sim.record.RunInfo.world>`), or None."""
        return self.info.world if self.info is not None else None

    @property
    def t(self) -> FloatArray:
        """Sample times [s]."""
        return self.log["t"]

    def save(self, directory: str | Path, name: str) -> SavedResult:
        """Write ``name.npz`` (the log) and ``name.json`` (the record, :meth:`RunInfo.to_json`) into ``directory``.

        The directory is created if needed. The record's ``log_fields`` are the log's entries; a log changed after the
        run is recorded as it is saved.
        """
        if self.info is None:
            raise InputError("this result has no run record (info) to save beside its log")
        info = self.info
        if info.outcome is not None and info.outcome.logged != tuple(sorted(self.log)):
            fields = tuple(log_fields(self.log).items())
            info = dataclasses.replace(info, outcome=dataclasses.replace(info.outcome, log_fields=fields))
        out = Path(directory)
        try:
            out.mkdir(parents=True, exist_ok=True)
            npz = out / f"{name}.npz"
            js = out / f"{name}.json"
            robot = robot_entries(self.robot) if self.robot is not None else self._saved_robot[0]  # kept as loaded
            np.savez_compressed(npz, allow_pickle=False, **self.log, **robot)
            js.write_text(info.to_json(), encoding="utf-8")
        except OSError as exc:
            raise MobmanError(f"cannot write results to {out}: {exc.strerror or exc}") from None
        return SavedResult(npz=npz, json=js)

    @classmethod
    def load(cls, npz_path: str | Path, name: str | None = None) -> SimulationResult:
        """Read a result written by :meth:`save`; its record equals the saved one (the robot: :meth:`rebuilt_robot`).

        ``load(directory, name)`` reads what ``save(directory, name)`` wrote; ``load(npz_path)`` the same from the
        ``.npz`` file's path.

        Raises:
            MobmanError: a file cannot be read; :class:`mobman.errors.RecordError` when the ``.json`` is not a run
                record or is malformed (naming the file and the entry).
        """
        path = Path(npz_path) if name is None else Path(npz_path) / f"{name}.npz"
        record = path.with_suffix(".json")
        try:
            with np.load(path) as data:
                log = {k: data[k] for k in data.files if not k.startswith(ROBOT_KEY_PREFIX)}
                saved_robot = {k: data[k] for k in data.files if k.startswith(ROBOT_KEY_PREFIX)}
            text = record.read_text(encoding="utf-8")
        except (OSError, ValueError, UnicodeDecodeError) as exc:
            raise MobmanError(f"cannot read result {path}: {exc}") from None
        return cls(log=log, info=RunInfo.from_json(text, str(record)), _saved_robot=(saved_robot, str(path)))

    @property
    def has_robot(self) -> bool:
        """Whether :meth:`rebuilt_robot` has a robot to give: the run's, or one saved with the loaded log."""
        return self.robot is not None or bool(self._saved_robot[0])

    def rebuilt_robot(self) -> MobileManipulator:
        """The simulated robot: :attr:`robot`, or for a loaded result the one rebuilt from what :meth:`save` stored.

        The rebuilt robot is the URDF text and the loader's choices of the run (:mod:`mobman.description.saved_robot`);
        it is kept in :attr:`robot`. Rebuilding reads the meshes' paths again, so it fails (naming them) where they
        have moved since the run.

        Raises:
            MobmanError: the result has no robot and none was saved with it.
        """
        if self.robot is None:
            entries, where = self._saved_robot
            self.robot = robot_from_entries(entries, where)
        return self.robot


def log_fields(log: dict[str, FloatArray]) -> dict[str, str]:
    """What each entry of ``log`` holds (:data:`LOG_FIELDS`; "" for an entry it does not know)."""
    return {k: LOG_FIELDS.get(k, "") for k in log}
