"""Weight allocator of the PMPC (Eqs. 29-30); the prescribed time of Eq. 31 is
``RunConfig.prescribed_transition_s``."""

from __future__ import annotations


def hmpc_weight(k: int, k_T1: int, k_T2: int) -> float:
    """``w_H(k)`` of Eq. 29: 0 before ``k_T1``, the smoothstep ``3x^2 - 2x^3`` of ``x`` (Eq. 30) in
    between, 1 from ``k_T2`` on. ``k_T1 == k_T2`` is a step switch. ``w_S = 1 - w_H``."""
    if k < k_T1:
        return 0.0
    if k >= k_T2:
        return 1.0
    x = (k - k_T1) / (k_T2 - k_T1)
    return 3 * x**2 - 2 * x**3
