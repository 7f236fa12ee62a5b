"""Result and storage helpers shared by the modules of :mod:`elregion.fuzzy`.

Every fuzzy call returns a Python float for scalar inputs and an array otherwise, and every
precomputed table is stored read-only; these helpers are that one rule, written once.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["SCALARS", "FloatOrArray", "frozen", "scalar_or_array"]

FloatOrArray = float | NDArray[np.float64]

# The types a scalar fast path accepts as they are. numpy scalars and 0-d arrays are not among
# them: they take the array path, which returns a float for them too.
SCALARS = (float, int)


def scalar_or_array(y: NDArray[np.float64]) -> FloatOrArray:
    """Return a 0-d result as a Python float and anything else unchanged."""
    return float(y) if y.ndim == 0 else y


def frozen(a: ArrayLike) -> NDArray[np.float64]:
    """Return a read-only float64 copy of ``a``."""
    arr = np.array(a, dtype=float)
    arr.flags.writeable = False
    return arr
