"""The numbers the paper reports, and its formulas to set ours beside them (no plotting here: the
API serves them)."""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import ArrayLike

PROPOSED: Final = "pmpc-fttsmc"  # the paper's method, set against each baseline

# Case 1 (section 4.2): settling times (s) and PMPC-FTTSMC's reductions of iterations and settling time (%)
PAPER_CASE1: Final[dict[str, dict[str, float]]] = {
    "settling_time_s": {"pmpc-fttsmc": 0.44, "mpc-smc": 0.68, "mpc": 0.78},
    "iteration_reduction_pct": {"mpc-smc": 33.0, "mpc": 80.0},
    "settling_reduction_pct": {"mpc-smc": 35.0, "mpc": 44.0},
}


def reduction_pct(ours: float | None, other: float | None) -> float | None:
    """How much smaller ``ours`` is than ``other``, in percent of ``other`` (the paper's formula:
    (0.68 - 0.44) / 0.68 = 35 %)."""
    if ours is None or other is None or other == 0:
        return None
    return 100.0 * (other - ours) / other


def mean_sample_iterations(iter_H: ArrayLike, iter_S: ArrayLike) -> float | None:
    """Mean solver iterations per sample (HMPC's plus SMPC's), over the samples where a solver
    reported a count (NaN: none); the measure of the paper's Fig. 7."""
    iters = np.vstack([np.asarray(iter_H, dtype=np.float64), np.asarray(iter_S, dtype=np.float64)])
    solved = np.isfinite(iters).any(axis=0)
    return float(np.nansum(iters[:, solved], axis=0).mean()) if solved.any() else None
