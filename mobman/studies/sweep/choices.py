"""The run-level choices of a full-mode sweep: robot, path, coordination, limits, plant, interface, sensing.

They are the same for every point of a sweep (strings and a flag, not axes); the numbers that vary are
the parameters of :data:`mobman.studies.sweep.schema.FULL_SPECS`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from mobman.control.whole_body import COORDINATIONS
from mobman.description.robots import ROBOT_NAMES
from mobman.errors import InputError
from mobman.sim.actuation import ACTUATION_MODES
from mobman.sim.choices import LIMIT_HANDLINGS, PLANTS
from mobman.studies.scenarios import PATH_NAMES

#: "none": no limits anywhere; "urdf": the URDF's efforts, rates and positions hold (:func:`urdf_limits`).
LIMITS: tuple[str, ...] = ("none", "urdf")


def _one_of(key: str, value: Any, allowed: tuple[str, ...]) -> None:
    if not isinstance(value, str) or value not in allowed:
        raise InputError(f"{key} must be one of {', '.join(allowed)}; got {value!r}")


@dataclass(frozen=True)
class FullChoices:
    """What every run of a full-mode sweep shares.

    Attributes:
        robot: a name of :data:`mobman.description.robots.ROBOT_NAMES`.
        path: a name of :data:`mobman.studies.scenarios.PATH_NAMES` (its speed is the ``speed_m_s`` axis).
        coordination: "arm_leads" or "seed" (:mod:`mobman.control.whole_body`).
        limits: "none" or "urdf" (the URDF's limits hold; the plant's actuators saturate at its efforts).
        limit_handling: with ``limits="urdf"``: "qp" (the limited law) or "clip" (the unconstrained law,
            its torques clipped by the actuators).
        plant: "exact" (mobman's coupled dynamics) or "mujoco" (an independent MuJoCo model).
        actuation: "torque" or "velocity" (joint-rate commands through the drives' servo).
        odometry: the controller estimates the platform pose from wheel odometry.
    """

    robot: str = "paper"
    path: str = "circle"
    coordination: str = "arm_leads"
    limits: str = "none"
    limit_handling: str = "qp"
    plant: str = "exact"
    actuation: str = "torque"
    odometry: bool = False

    def __post_init__(self) -> None:
        _one_of("robot", self.robot, ROBOT_NAMES)
        _one_of("path", self.path, PATH_NAMES)
        _one_of("coordination", self.coordination, COORDINATIONS)
        _one_of("limits", self.limits, LIMITS)
        _one_of("limit_handling", self.limit_handling, LIMIT_HANDLINGS)
        _one_of("plant", self.plant, PLANTS)
        _one_of("actuation", self.actuation, ACTUATION_MODES)
        if not isinstance(self.odometry, bool):
            raise InputError(f"odometry must be true or false, got {self.odometry!r}")
        if self.limits == "none" and self.limit_handling != "qp":
            raise InputError(f'limit_handling {self.limit_handling!r} needs "limits": "urdf"')

    def as_dict(self) -> dict[str, Any]:
        """The choices as JSON-serializable data, in the order of the table's columns."""
        return asdict(self)

    def describe(self) -> str:
        """One line for a terminal, e.g. ``tiago on the circle path, arm_leads, no limits, exact plant``."""
        limits = "no limits" if self.limits == "none" else f"URDF limits ({self.limit_handling})"
        extra = f", {self.actuation} interface" + (", odometry" if self.odometry else "")
        return f"{self.robot} on the {self.path} path, {self.coordination}, {limits}, {self.plant} plant{extra}"


#: The configuration keys of the choices.
CHOICE_KEYS: tuple[str, ...] = tuple(FullChoices.__dataclass_fields__)
