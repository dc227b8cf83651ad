"""What the controller knows of the robot: encoders, wheel odometry, external localization, noise.

The controller never sees a plant's state. Each control period the loop hands the true state to a
:class:`Sensor`, which returns the estimate (coords, nu) the law uses, as a robot would form it:

* **Encoders.** The joint values (wheels and arm) are read by encoders of resolution
  ``wheel_encoder_resolution_rad`` and ``arm_encoder_resolution`` [rad, or m for a prismatic
  joint]: the reading is the value rounded to the nearest count. 0 reads exactly.
* **Wheel odometry** (``odometry=True``). The platform pose (x, y, heading) is dead-reckoned from
  the wheel encoders' increments with the *controller's* drive geometry G = ``base_from_wheels``
  (forward [m], lateral (0), heading [rad] per wheel radian): per period,
  (ds, 0, dtheta) = G (dphi_r, dphi_l), and the pose moves by ds along the mid-period heading
  theta + dtheta / 2. It starts at the true pose, so the odometry frame is the world frame at
  t = 0; wheel slip and a wrong wheel radius make it drift. Without odometry the controller sees
  the true pose.
* **External localization** (``localization_rate_hz`` > 0, with odometry): at that rate the pose
  estimate is replaced by a fix, the true pose plus Gaussian noise of std ``localization_noise_m``
  [m] on x, y and ``localization_noise_rad`` [rad] on the heading; odometry carries on from it.
* **Noise** (:class:`mobman.sim.faults.Faults`): Gaussian noise of std ``coordinate_noise`` on
  every estimated coordinate and ``rate_noise`` on the measured rates nu, as before.

The rates nu are those of the drives' own velocity estimate (not differenced encoder counts).
All random draws come from one generator seeded with ``seed`` (a run is reproducible). The
default :class:`SensingOptions` is exact sensing: the controller sees the true state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mobman import se2
from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.core.constraints import RollingConstraints
from mobman.core.model import MobileManipulator
from mobman.errors import InputError
from mobman.sim.faults import Faults

#: The slowest localization rate [Hz] a run takes: one fix every 11.6 days (slower ones would only overflow).
MIN_LOCALIZATION_RATE_HZ = 1e-6


@dataclass(frozen=True)
class SensingOptions:
    """What the robot measures and how it estimates its pose (see the module docstring)."""

    #: Wheel encoder count [rad] (0: exact).
    wheel_encoder_resolution_rad: float = 0.0
    #: Arm encoder count [rad, or m for prismatic joints] (0: exact).
    arm_encoder_resolution: float = 0.0
    #: Estimate the platform pose from wheel odometry instead of seeing the true pose.
    odometry: bool = False
    #: Rate of external pose fixes [Hz] (0: none); needs ``odometry``.
    localization_rate_hz: float = 0.0
    #: Std of a fix's position noise [m].
    localization_noise_m: float = 0.0
    #: Std of a fix's heading noise [rad].
    localization_noise_rad: float = 0.0
    #: Seed of the localization noise (sensor noise uses the seed of :class:`Faults`).
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("wheel_encoder_resolution_rad", "arm_encoder_resolution", "localization_rate_hz",
                     "localization_noise_m", "localization_noise_rad"):  # fmt: skip
            finite_float(name, getattr(self, name), nonnegative=True)
        if not isinstance(self.odometry, bool):
            raise InputError(f"odometry must be True or False, got {self.odometry!r}")
        if 0.0 < self.localization_rate_hz < MIN_LOCALIZATION_RATE_HZ:
            raise InputError(
                f"{{localization_rate_hz}} {self.localization_rate_hz:g} Hz is below the slowest rate a run takes, "
                f"{MIN_LOCALIZATION_RATE_HZ:g} Hz (one fix every 11.6 days): give a faster one, or 0 for no fixes",
                options={"localization_rate_hz": None},
            )
        if self.localization_rate_hz > 0 and not self.odometry:
            raise InputError("{localization_rate_hz} needs {odometry}: fixes correct the odometry's estimate",
                             options={"localization_rate_hz": None, "odometry": None})  # fmt: skip
        if not isinstance(self.seed, (int, np.integer)):
            raise InputError(f"seed must be an integer, got {self.seed!r}")

    @property
    def exact(self) -> bool:
        """True when the controller sees the true state (with the faults' noise only)."""
        return self == SensingOptions(seed=self.seed)

    def describe(self) -> str:
        """The sensing in words, separated by semicolons ("exact" when nothing departs from the true state)."""
        parts = []
        if self.wheel_encoder_resolution_rad or self.arm_encoder_resolution:
            parts.append(
                f"encoders {self.wheel_encoder_resolution_rad:g} rad (wheels), {self.arm_encoder_resolution:g} (arm)"
            )
        if self.odometry:
            parts.append("pose from wheel odometry")
        if self.localization_rate_hz:
            parts.append(
                f"localization fixes at {self.localization_rate_hz:g} Hz "
                f"(noise {self.localization_noise_m:g} m, {self.localization_noise_rad:g} rad)"
            )
        return "; ".join(parts) or "exact"


def quantize(values: FloatArray, resolution: FloatArray) -> FloatArray:
    """``values`` rounded to the nearest multiple of ``resolution`` (per entry; unchanged where it is 0)."""
    counted = resolution > 0
    step = np.where(counted, resolution, 1.0)
    return np.where(counted, np.round(values / step) * step, values)


def odometry_step(pose: FloatArray, wheel_increment_rad: FloatArray, base_from_wheels: FloatArray) -> FloatArray:
    """The pose (x, y, heading) after the wheels turned by ``wheel_increment_rad`` (right, left).

    With (ds, 0, dtheta) = G dphi, the platform moves ds along the mid-period heading.
    """
    ds, _, dtheta = base_from_wheels @ wheel_increment_rad
    mid = pose[2] + 0.5 * dtheta
    dx, dy = se2.rotate_xy(math.cos(mid), math.sin(mid), ds, 0.0)
    return np.array([pose[0] + dx, pose[1] + dy, pose[2] + dtheta])


class Sensor:
    """The estimate of the state the controller uses, from the true state (module docstring).

    Args:
        robot: the robot as the controller believes it is (its drive geometry is the odometry's).
        faults: the sensor noise of :class:`mobman.sim.faults.Faults`.
        options: encoders, odometry and localization.
        dt_s: the control period [s] (the localization clock).
    """

    def __init__(self, robot: MobileManipulator, faults: Faults, options: SensingOptions, dt_s: float):
        self.faults = faults
        self.options = options
        self._noise = np.random.default_rng(faults.seed)
        self._fixes = np.random.default_rng(options.seed)
        self._base_from_wheels = RollingConstraints(robot).base_from_wheels
        self._wheels = robot.wheel_v_indices
        self._joints = np.arange(3, robot.nv)
        is_wheel = np.isin(self._joints, self._wheels)
        self._resolution = np.where(is_wheel, options.wheel_encoder_resolution_rad, options.arm_encoder_resolution)
        self._quantized = bool(np.any(self._resolution > 0))
        self._fix_every = (
            max(1, int(round(1.0 / (options.localization_rate_hz * dt_s)))) if options.localization_rate_hz else 0
        )
        self.passthrough = options.exact and not faults.noisy
        self._pose: FloatArray | None = None
        self._wheel_reading: FloatArray | None = None
        self._k = 0

    def reset(self) -> None:
        """Forget the pose estimate and restart the noise (the next call starts a run)."""
        self._noise = np.random.default_rng(self.faults.seed)
        self._fixes = np.random.default_rng(self.options.seed)
        self._pose, self._wheel_reading, self._k = None, None, 0

    def measure(self, coords: FloatArray, nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The estimate (coords, nu) from the true ``coords``, ``nu`` (one call per control period)."""
        if self.passthrough:
            return coords, nu
        seen = coords.copy()
        if self._quantized:
            seen[3:] = quantize(coords[3:], self._resolution)
        if self.options.odometry:
            seen[:3] = self._odometry(coords[:3], seen[self._wheels])
        self._k += 1
        f = self.faults
        if not f.noisy:
            return seen, nu
        return (
            seen + f.coordinate_noise * self._noise.standard_normal(seen.shape),
            nu + f.rate_noise * self._noise.standard_normal(nu.shape),
        )

    def _odometry(self, true_pose: FloatArray, wheels: FloatArray) -> FloatArray:
        """The dead-reckoned pose, restarted from a localization fix when one is due."""
        if self._pose is None or self._wheel_reading is None:
            self._pose = true_pose.copy()
        else:
            self._pose = odometry_step(self._pose, wheels - self._wheel_reading, self._base_from_wheels)
        self._wheel_reading = wheels.copy()
        if self._fix_every and self._k > 0 and self._k % self._fix_every == 0:
            o = self.options
            std = np.array([o.localization_noise_m, o.localization_noise_m, o.localization_noise_rad])
            noise = self._fixes.standard_normal(3) * std
            self._pose = true_pose + noise
        return self._pose.copy()


def pose_error(estimate: FloatArray, truth: FloatArray) -> FloatArray:
    """Per row: the position error [m] and the heading error [rad] of estimated against true platform poses.

    The position error is the distance between the positions; the heading error is wrapped to (-pi, pi]. ``estimate``
    and ``truth`` are (N, 3) poses.
    """
    d = np.hypot(estimate[:, 0] - truth[:, 0], estimate[:, 1] - truth[:, 1])
    heading = np.angle(np.exp(1j * (estimate[:, 2] - truth[:, 2])))
    return np.column_stack([d, heading])
