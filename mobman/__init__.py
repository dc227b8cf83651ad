"""mobman: modelling and control of differential-drive mobile manipulators on Pinocchio."""
