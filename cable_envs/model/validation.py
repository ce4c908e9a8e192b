"""Input checks shared by the model layer: clear errors instead of numpy tracebacks."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["as_finite_array"]


def as_finite_array(x: ArrayLike, what: str, dtype: type = np.float64) -> NDArray:
    """``np.asarray(x, dtype)`` that names ``what`` when it is not numeric or not finite."""
    try:
        arr = np.asarray(x, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be a numeric array: {exc}") from None
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))
        where = tuple(int(i) for i in bad[0]) if bad.size else ()
        raise ValueError(
            f"{what} has {len(bad)} non-finite value(s) (NaN or inf), first at index {where}"
        )
    return arr

