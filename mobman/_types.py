"""Array type aliases shared by every layer."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

#: A float array of any shape (NumPy's float64 in practice).
FloatArray = NDArray[np.floating[Any]]
#: An integer index array.
IntArray = NDArray[np.intp]
