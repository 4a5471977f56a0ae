"""Thinning a sequence for display: which of its samples to keep (frames, a table's rows, a trail)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def spread(n: int, most: int) -> NDArray[np.intp]:
    """Indices of at most ``most`` of ``n`` samples, increasing and evenly spread, the first and the
    last one always among them (all ``n`` when ``n <= most``; none when ``most <= 0``)."""
    if most <= 0 or n == 0:
        return np.zeros(0, np.intp)
    if n <= most:
        return np.arange(n, dtype=np.intp)
    if most == 1:
        return np.array([n - 1], np.intp)
    return np.unique(np.linspace(0, n - 1, most).round().astype(np.intp))
