"""Faster evaluations of the same maths: the paper-mode closed form (:mod:`.paper_mode`) and the compiled kernels.

The compiled kernels are :mod:`.native`. Each is pinned to the reference Python by parity tests.
"""
