"""The signed power of Eq. 39 in CasADi symbols."""

from __future__ import annotations

import casadi as ca


def sig(x: ca.SX, r: ca.SX | float) -> ca.SX:
    """``sig^r(x) = |x|^r sign(x)`` (Eq. 39), elementwise."""
    return ca.fabs(x) ** r * ca.sign(x)
