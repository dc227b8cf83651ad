"""The rows of the limited law's QP, one kind per module, each a small provider object.

A provider (:class:`mobman.control.rows.base.RowProvider`) gives, for the state the law saw and its
unconstrained input u*, the values of its rows at u*, their bounds and, only when the QP is solved, their
matrix on u. :class:`mobman.control.constrained.LimitedInput` stacks the providers it is given:

* :mod:`mobman.control.rows.efforts`: -tau_max <= H u + S^T h <= tau_max (eq. 18), hard;
* :mod:`mobman.control.rows.rates`: the joint rates within their limits over a horizon;
* :mod:`mobman.control.rows.positions`: a second-order barrier at each position limit;
* :mod:`mobman.control.rows.platform`: the platform's speed and acceleration limits;
* :mod:`mobman.control.rows.clearances`: the clearances to obstacles and to the arm itself (C1).

Adding a kind is adding one module with one provider class and its test.
"""
