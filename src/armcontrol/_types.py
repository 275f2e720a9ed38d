"""The array type of the public API: float64 NumPy arrays (shapes and units in each docstring)."""

import numpy as np
from numpy.typing import NDArray

#: A float64 array; every array the package takes or returns is one (after conversion).
Array = NDArray[np.float64]

__all__ = ["Array"]
