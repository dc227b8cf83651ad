"""The robot model and its physics.

Pinocchio model and coordinates, rolling constraints A(q) and their null-space basis S(q) (seed eq. 7-11), reduced
dynamics (eq. 14-18), outputs and the decoupling matrix Phi = J_h S (eq. 19-21), the planar arm and the preferred
configuration.

Nothing here knows of control, simulation, backends or visualisation.
"""
