"""The mission phases of a run (paper section 2.3). Each sample's phase is the one the weight
allocator ran it in (app.control.allocator: from ``k_T1``, ``k_T2`` or the range trigger), as the
log records it."""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import NDArray


class Phase(IntEnum):
    SEARCH = 0
    TRANSITION = 1
    DOCKING = 2


def transition_start(phase: NDArray[np.int8]) -> int | None:
    """The ``k_T1`` a run used: its first sample past the search phase; None if it never left it."""
    left = np.flatnonzero(phase != Phase.SEARCH)
    return int(left[0]) if left.size else None
