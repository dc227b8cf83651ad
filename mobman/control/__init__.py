"""Controllers on the reduced dynamics, as pure computations: nothing here steps a plant or imports a backend.

The law interface every law implements (:mod:`.law`), gains and the commanded output acceleration (seed eq. 23,
:mod:`.gains`), the decoupling solve u = Phi^+ w (eq. 22, :mod:`.decoupling`), the linearizing law (eq. 18,
:mod:`.linearizing`), the whole-body coordination law (:mod:`.whole_body`), that law under the robot's limits
(:mod:`.constrained`, its QP's rows as providers in :mod:`.rows`) and round obstacles (:mod:`.clearance`), the
velocity-level law (:mod:`.velocity`) and the same under limits (:mod:`.velocity_qp`), and the drives' velocity servo
(:mod:`.servo`).
"""

from mobman.control.constrained import LimitedInput, LimitedWholeBodyController, LimitOptions, Relaxation
from mobman.control.decoupling import DecouplingSolver
from mobman.control.gains import Gains, commanded_acceleration
from mobman.control.linearizing import ControlOutput, LinearizingController
from mobman.control.servo import ServoOptions, VelocityServo
from mobman.control.velocity import VelocityCommand, VelocityCoordinationLaw, VelocityGains
from mobman.control.whole_body import CoordinationGains, WholeBodyController

__all__ = [
    "ControlOutput",
    "CoordinationGains",
    "DecouplingSolver",
    "Gains",
    "LimitOptions",
    "LimitedInput",
    "LimitedWholeBodyController",
    "LinearizingController",
    "Relaxation",
    "ServoOptions",
    "VelocityCommand",
    "VelocityCoordinationLaw",
    "VelocityGains",
    "VelocityServo",
    "WholeBodyController",
    "commanded_acceleration",
]
