"""One exception hierarchy for everything mobman refuses or fails at.

Every error carries the context a user needs to fix the problem: the names that
were found, the value that was wrong, the simulation time at which it failed.
Catch :class:`MobmanError` to handle all of them.
"""

from __future__ import annotations

import math
from typing import Any


class MobmanError(Exception):
    """Base class of all errors raised by mobman."""


class ModelError(MobmanError):
    """The robot description cannot be turned into a mobile-manipulator model.

    Raised for malformed URDF, missing or duplicate joints, unsupported joint
    types, and descriptions whose base is not a differential drive.
    """


class ConstraintError(MobmanError):
    """The rolling constraints are inconsistent (e.g. wheels not coaxial)."""


class SingularityError(MobmanError):
    """A matrix that must be inverted is singular or too close to singular.

    Attributes:
        value: the determinant or smallest singular value that was found.
        time_s: simulation time at which it happened, if during a run [s].
    """

    #: What can be wrong with the decoupling matrix Phi, and how it is said (:meth:`decoupling`).
    DECOUPLING_MESSAGES = {
        "not_finite": "the decoupling matrix Phi is not finite (has the state diverged?)",
        "singular": "the decoupling matrix Phi is singular",
        "factorization": "the decoupling matrix Phi could not be factorized",
    }

    def __init__(self, message: str, *, value: float | None = None, time_s: float | None = None):
        super().__init__(message)
        self.value = value
        self.time_s = time_s

    @classmethod
    def decoupling(cls, what: str, value: float = math.nan) -> SingularityError:
        """The error for a decoupling matrix that is ``what`` (a key of :attr:`DECOUPLING_MESSAGES`), with its
        smallest singular value (NaN when unknown)."""
        return cls(cls.DECOUPLING_MESSAGES[what], value=value)


class BuildError(MobmanError):
    """The compiled plant (:mod:`mobman.backends.native`) cannot be built or loaded; the Python plant still works."""


class InputError(MobmanError, ValueError):
    """A parameter, state, gain or path value is invalid (wrong shape, non-finite, out of range)."""


class SimulationError(MobmanError):
    """A simulation stopped before its end.

    Attributes:
        time_s: simulation time of the failing control sample [s].
        partial_result: the result logged up to (not including) the failure,
            or ``None`` when nothing had been logged yet.
    """

    def __init__(self, message: str, *, time_s: float, partial_result: Any = None):
        super().__init__(message)
        self.time_s = time_s
        self.partial_result = partial_result


class ReachError(SimulationError):
    """The end-effector target left the arm's workspace during a run.

    Attributes:
        distance_m: distance from the arm's base axis to the target [m].
        reach_m: the interval of distances the arm can reach [m].
    """

    def __init__(
        self,
        message: str,
        *,
        time_s: float,
        distance_m: float,
        reach_m: tuple[float, float],
        partial_result: Any = None,
    ):
        super().__init__(message, time_s=time_s, partial_result=partial_result)
        self.distance_m = distance_m
        self.reach_m = reach_m

    @classmethod
    def out_of_reach(
        cls, distance_m: float, reach_m: tuple[float, float], time_s: float, *, what: str = "end-effector target"
    ) -> ReachError:
        """The error for ``what``, ``distance_m`` [m] from the arm's first joint, outside ``reach_m``, at ``time_s``."""
        lo, hi = reach_m
        where = f"{distance_m - hi:.4f} m too far" if distance_m > hi else f"closer than the minimum reach {lo:.4f} m"
        return cls(
            f"{what} out of the arm's reach at t = {time_s:.4f} s: it is {distance_m:.4f} m from the "
            f"arm's first joint, the arm reaches [{lo:.4f}, {hi:.4f}] m ({where})",
            time_s=time_s,
            distance_m=distance_m,
            reach_m=(lo, hi),
        )
