"""Run logs: a pre-allocated row recorder for the inner loop, and the one assembly of the named log.

The named log (:data:`mobman.sim.results.LOG_FIELDS`) is the one every simulation mode returns.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from mobman import se2
from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.core.paper_coordinates import to_paper
from mobman.errors import InputError

#: The most memory one run's log may take [bytes]: 4 GiB, a 60 s TIAGo run at 1 kHz takes about 50 MB.
LOG_MEMORY_LIMIT_BYTES = 4 * 2**30


class RowRecorder:
    """One pre-allocated float matrix, a row per logged sample of named column groups.

    The named log is derived from the filled rows when it is read, so the inner loop only copies its raw numbers.

    Args:
        n: rows to allocate.
        columns: name -> width; a width-1 column reads as a 1-D array, a wider one as (N, width).
        derive: the named log from the raw columns.
    """

    def __init__(
        self,
        n: int,
        columns: Mapping[str, int],
        derive: Callable[[dict[str, FloatArray]], dict[str, FloatArray]],
    ):
        self.columns = dict(columns)
        width = sum(self.columns.values())
        need = 8.0 * n * width  # bytes of float64
        if need > LOG_MEMORY_LIMIT_BYTES:
            raise InputError(
                f"the log would need {need / 2**30:.3g} GiB ({n} samples of {width} numbers), more than the "
                f"{LOG_MEMORY_LIMIT_BYTES / 2**30:g} GiB a log may take: shorten {{duration_s}}, lower "
                "{control_rate_hz} or log every n-th period (log_every)",
                options={"duration_s": None, "control_rate_hz": None},
            )
        self.rows = np.zeros((n, width))
        self.slices: dict[str, slice] = {}
        start = 0
        for name, width in self.columns.items():
            self.slices[name] = slice(start, start + width)
            start += width
        self._parts = tuple(self.slices.values())
        self.derive = derive
        self.n = 0

    def reset(self) -> None:
        """Forget the rows recorded so far."""
        self.n = 0

    def add_row(self, row: Sequence[float]) -> None:
        """One row of floats, all columns in order."""
        self.rows[self.n] = row
        self.n += 1

    def add_parts(self, parts: Sequence[Any]) -> None:
        """One row given per column group (scalars or arrays), in order."""
        row = self.rows[self.n]
        for sl, value in zip(self._parts, parts):
            row[sl] = value
        self.n += 1

    def drop_last(self) -> None:
        """Forget the last row recorded (none: nothing)."""
        self.n = max(0, self.n - 1)

    def raw(self) -> dict[str, FloatArray]:
        """The filled rows per column group."""
        filled = self.rows[: self.n]
        return {
            name: filled[:, sl.start] if sl.stop - sl.start == 1 else filled[:, sl] for name, sl in self.slices.items()
        }

    def log(self) -> dict[str, FloatArray]:
        """The named log of the filled rows."""
        return self.derive(self.raw())


def named_log(
    robot: MobileManipulator,
    *,
    t: FloatArray,
    coords: FloatArray,
    v: FloatArray,
    nu: FloatArray,
    tau: FloatArray,
    base_velocity: FloatArray,
    pr: FloatArray,
    ee: FloatArray,
    ee_des: FloatArray,
    y: FloatArray,
    y_des: FloatArray,
    manipulability: FloatArray,
    sigma_min: FloatArray,
) -> dict[str, FloatArray]:
    """The named log of a run (:data:`mobman.sim.results.LOG_FIELDS`), per sample (N rows).

    Args:
        robot: the simulated robot.
        t: sample times [s].
        coords: minimal coordinates.
        v: generalized velocities S nu.
        nu: independent velocities.
        tau: applied torques [N m or N].
        base_velocity: the platform's (forward, lateral, yaw) rates in its own frame, (N, 3) [m/s, m/s, rad/s].
        pr: Pr [m].
        ee: the end effector [m].
        ee_des: the end effector's target [m].
        y: the controlled outputs [m].
        y_des: their targets [m].
        manipulability: w of the arm.
        sigma_min: smallest singular value of Phi.

    The platform points P0 and Pc and the seed's coordinates follow from ``coords``.
    """
    x, y_m, heading = coords[:, 0], coords[:, 1], coords[:, 2]
    p0_platform = robot.drive.axle_midpoint_m
    return {
        "t": t.copy(),
        "q": robot.configuration_unchecked(coords),
        "coords": coords.copy(),
        "v": v,
        "q_paper": to_paper(robot, coords),
        "nu": nu.copy(),
        "tau": tau.copy(),
        "y": y.copy(),
        "y_des": y_des,
        "ee": ee.copy(),
        "ee_des": ee_des.copy(),
        "pr": pr.copy(),
        "p0": se2.platform_to_world(x, y_m, heading, p0_platform),
        "pc": se2.platform_to_world(x, y_m, heading, robot.platform_com_m),
        "v_p0": base_velocity[:, 0] - base_velocity[:, 2] * p0_platform[1],
        "manipulability": manipulability,
        "arm_q": coords[:, robot.arm_v_indices],
        "sigma_min": sigma_min.copy(),
    }
