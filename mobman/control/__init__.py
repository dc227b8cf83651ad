"""Controllers on the reduced dynamics: gains and the commanded output acceleration (seed eq. 23,
:mod:`.gains`), the decoupling solve u = Phi^+ w (eq. 22, :mod:`.decoupling`), the linearizing law
(eq. 18, :mod:`.linearizing`) and the whole-body coordination law (:mod:`.whole_body`). Pure
computations: nothing here steps a plant, and nothing imports a backend.
"""

from mobman.control.decoupling import DecouplingSolver
from mobman.control.gains import Gains, commanded_acceleration
from mobman.control.linearizing import ControlOutput, LinearizingController
from mobman.control.whole_body import CoordinationGains, WholeBodyController

__all__ = [
    "ControlOutput",
    "CoordinationGains",
    "DecouplingSolver",
    "Gains",
    "LinearizingController",
    "WholeBodyController",
    "commanded_acceleration",
]
