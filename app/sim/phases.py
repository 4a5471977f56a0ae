"""The mission phases of a run (paper section 2.3), decided by the switching samples k_T1, k_T2."""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import NDArray


class Phase(IntEnum):
    SEARCH = 0
    TRANSITION = 1
    DOCKING = 2


def phase_series(steps: int, k_T1: int, k_T2: int) -> NDArray[np.int8]:
    """Phase of each sample ``k``: search before ``k_T1``, transition until ``k_T2``, docking after."""
    k = np.arange(steps)
    return np.where(k < k_T1, Phase.SEARCH, np.where(k < k_T2, Phase.TRANSITION, Phase.DOCKING)).astype(np.int8)
