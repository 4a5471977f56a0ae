"""The numbers the paper reports, to set beside ours (no plotting here: the API serves them)."""

from __future__ import annotations

from typing import Final

# Case 1 (section 4.2): settling times (s) and PMPC-FTTSMC's reductions of iterations and settling time (%)
PAPER_CASE1: Final[dict[str, dict[str, float]]] = {
    "settling_time_s": {"pmpc-fttsmc": 0.44, "mpc-smc": 0.68, "mpc": 0.78},
    "iteration_reduction_pct": {"mpc-smc": 33.0, "mpc": 80.0},
    "settling_reduction_pct": {"mpc-smc": 35.0, "mpc": 44.0},
}
