"""The interface every control law offers the loop that runs it.

A law takes the state the controller measured (Pinocchio's configuration q, the independent velocities nu and
the same configuration in minimal coordinates) and the path's sample at the current time, and returns its command
with its record:

* a torque-level law (:attr:`Law.interface` ``"torque"``) returns a
  :class:`mobman.control.linearizing.ControlOutput`: the torques tau [N m or N], u = nu', the commanded output
  accelerations, the output state it used, sigma_min of Phi, whether it damped, and what the limits changed
  (:class:`mobman.control.constrained.Relaxation`, None for a law without limits);
* a velocity-level law (``"velocity"``) returns a :class:`mobman.control.velocity.VelocityCommand`: the joint
  rates nu_cmd [rad/s or m/s], the platform's twist and the same diagnostics.

The laws of :mod:`mobman.control` are the reference implementations, in Python that reads as the equations; their
compiled twins (:mod:`mobman.backends.native.laws`) offer the same interface. Which one a run uses is chosen once,
when the run is built (:func:`mobman.backends.native.laws.compiled_law`).
"""

from __future__ import annotations

from typing import Protocol

from mobman._types import FloatArray
from mobman.control.linearizing import ControlOutput
from mobman.control.velocity import VelocityCommand
from mobman.core.model import MobileManipulator
from mobman.core.outputs import OutputMap
from mobman.paths import PathSample


class Law(Protocol):
    """A control law (module docstring).

    Attributes:
        interface: ``"torque"`` or ``"velocity"``: what its command is.
        robot: the robot model the law controls with.
        outputs: its point outputs y = [y_e; y_r] (the end effector, then Pr); a law with an orientation task
            (``orientation``, :class:`mobman.core.orientation.OrientationTask`) appends the task's rows after Pr's in
            the output state it returns.
        dims: the end effector's rows of y (2 or 3).
    """

    interface: str
    robot: MobileManipulator
    outputs: OutputMap
    dims: int

    def reset(self) -> None:
        """Start a run: clear any state kept between periods."""
        ...

    def compute(
        self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray
    ) -> ControlOutput | VelocityCommand:
        """The command and its record for the measured state (q, nu) and the path's sample ``target``.

        ``coords``: q in minimal coordinates.
        """
        ...
