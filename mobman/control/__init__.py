"""Controllers on the reduced dynamics: gains and the commanded output acceleration (seed eq. 23),
the decoupling solve u = Phi^+ w (eq. 22), the linearizing torque (eq. 18), and the whole-body
coordination law. Pure computations: nothing here steps a plant."""
