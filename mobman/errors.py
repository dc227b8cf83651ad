"""One exception hierarchy for everything mobman refuses or fails at.

Every error carries the context a user needs to fix the problem: the names that
were found, the value that was wrong, the simulation time at which it failed.
Catch :class:`MobmanError` to handle all of them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

#: The value shown with an option an error names: one word, several, or None for the option's name alone.
OptionValue = str | Sequence[str] | None


class MobmanError(Exception):
    """Base class of all errors raised by mobman.

    A message can name options of the caller as ``{keyword}`` fields, with ``options`` giving the value
    shown with each. ``str(error)`` spells them as the API's keyword arguments (``wheel_joints=(right, left)``);
    :meth:`spelled` as another interface names them, e.g. the command line (``--wheel-joints right left``).

    Attributes:
        template: the message with its ``{keyword}`` fields.
        options: keyword -> the value shown with it (:data:`OptionValue`).
    """

    def __init__(self, message: str = "", *, options: Mapping[str, OptionValue] | None = None):
        self.template = message
        self.options: dict[str, OptionValue] = dict(options or {})
        super().__init__(self.spelled())

    def spelled(self, flags: Mapping[str, str] | None = None) -> str:
        """The message with each option written as ``flags[keyword]`` and its value's words.

        An option whose keyword ``flags`` does not name is written as the keyword argument ``keyword=value``.
        """
        text = self.template
        for keyword, value in self.options.items():
            text = text.replace("{" + keyword + "}", _spell(keyword, value, (flags or {}).get(keyword)))
        return text

    def add_hint(self, hint: str, options: Mapping[str, OptionValue] | None = None) -> None:
        """Append ``hint`` (a clause, with ``{keyword}`` fields of its own) to the message."""
        self.template = f"{self.template.rstrip('.')}; {hint}"
        self.options.update(options or {})
        self.args = (self.spelled(),)


def _spell(keyword: str, value: OptionValue, flag: str | None) -> str:
    """``keyword=value`` (several words in parentheses), or ``flag word ...`` when a flag is given."""
    words = () if value is None else (value,) if isinstance(value, str) else tuple(value)
    if flag is not None:
        return " ".join((flag, *words))
    if value is None:
        return keyword
    return f"{keyword}={words[0] if isinstance(value, str) else '(' + ', '.join(words) + ')'}"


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
        """The error for a decoupling matrix that is ``what`` (a key of :attr:`DECOUPLING_MESSAGES`).

        It carries the matrix's smallest singular value (NaN when unknown).
        """
        return cls(cls.DECOUPLING_MESSAGES[what], value=value)


class BuildError(MobmanError):
    """The compiled plant (:mod:`mobman.backends.native`) cannot be built or loaded; the Python plant still works."""


class DependencyError(MobmanError, ImportError):
    """An optional package that the requested feature needs is not installed.

    The message says which extra installs it (for example ``pip install 'mobman[mujoco]'``).
    """


class InputError(MobmanError, ValueError):
    """A parameter, state, gain or path value is invalid (wrong shape, non-finite, out of range)."""


class RecordError(MobmanError, ValueError):
    """A run record (:class:`mobman.sim.record.RunInfo`, the ``.json`` beside a saved log) cannot be read.

    The text is not JSON, not a run record, or an entry is missing, unknown or of the wrong kind; the message names the
    file and the entry.
    """


class SimulationError(MobmanError):
    """A simulation stopped before its end.

    Attributes:
        time_s: simulation time of the failing control sample [s].
        partial_result: the result logged up to (not including) the failure,
            or ``None`` when nothing had been logged yet.
    """

    def __init__(
        self, message: str, *, time_s: float, partial_result: Any = None,
        options: Mapping[str, OptionValue] | None = None,
    ):  # fmt: skip
        super().__init__(message, options=options)
        self.time_s = time_s
        self.partial_result = partial_result


class RunInterrupted(SimulationError):
    """A run stopped from outside before its end: Ctrl-C (SIGINT) or, on the command line, SIGTERM.

    Its :attr:`partial_result` holds what was logged until then.
    """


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


class NearSingularWarning(UserWarning):
    """A run spent a meaningful share of its samples with the decoupling matrix Phi near-singular.

    Near-singular means its smallest singular value below :attr:`mobman.sim.options.SimulationOptions.sigma_warning`.
    Issued once per completed run by :meth:`mobman.sim.runner.Simulation.run`, with the share, the first time and what
    to change.
    """


class PathBlockedWarning(UserWarning):
    """A run's end-effector task gave way to the clearances (:mod:`mobman.control.clearance`).

    In some samples the limited law relaxed the end effector while a clearance row bound, because the path, or the
    platform's way along it, comes within the margin of an obstacle. Issued once per completed run by
    :meth:`mobman.sim.runner.Simulation.run`, with the share of samples and the first time.
    """


class BaseProfileWarning(UserWarning):
    """A base controller's profile does not match the robot's model (:mod:`mobman.description.base_profile`).

    Its wheel radius or separation differs from the model's by more than the tolerance: the base controller then turns
    the law's twists into other wheel rates than the law expects.
    """


class MissingLimitWarning(UserWarning):
    """A URDF gives a joint an effort or velocity limit of 0 (:func:`mobman.description.limits.urdf_limits`).

    urdfdom stores 0 where a ``<limit>`` element leaves ``effort`` or ``velocity`` out, so 0 is read as "no limit";
    the warning names the joints, so that a limit the file meant to give is not lost without a word.
    """


class LockedJointWarning(UserWarning):
    """A URDF joint of several coordinates (planar, floating, spherical) was locked (:func:`mobman.load_urdf`).

    mobman's models move revolute, continuous and prismatic joints; such a joint is locked at its neutral
    configuration, and the warning names it.
    """


class FrameNameWarning(UserWarning):
    """A frame name of the model belongs to a link and a joint (:func:`mobman.core.model.frame_index`).

    Vendor URDFs often name a fixed joint after its child link; mobman then uses the link's frame, and the warning
    names the frame.
    """


class InfeasibleTaskWarning(UserWarning):
    """A path the robot cannot follow, found before the run (:mod:`mobman.sim.feasibility`).

    Its height is beyond what the arm reaches within its position limits, or its speed beyond what the platform's
    wheels drive at their velocity limit; the warning names the figure, the time and the robot's bound.
    """
