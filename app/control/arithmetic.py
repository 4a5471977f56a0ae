"""The few operations a composition (app.control.algorithm1) needs beyond ``+ - * /`` and slicing,
on symbols (CasADi MX) and on numbers (CasADi DM): the same expression evaluated both ways."""

from __future__ import annotations

from typing import Any, Protocol

import casadi as ca

Value = Any  # a casadi.DM, ndarray or float numerically; a casadi.MX symbolically


class Arithmetic(Protocol):
    def select(self, condition: Value, then: Value, otherwise: Value) -> Value:
        """``then`` where ``condition`` holds (is nonzero), else ``otherwise``."""
        ...

    def clip(self, value: Value, bound: Value) -> Value:
        """``value`` limited per axis to ``[-bound, bound]`` (NaN as C's ``fmin``/``fmax`` treat it)."""
        ...

    def concat(self, *parts: Value) -> Value: ...

    def zeros(self, n: int) -> Value: ...


class Symbols:
    """:class:`Arithmetic` on CasADi MX expressions."""

    def select(self, condition: Value, then: Value, otherwise: Value) -> Value:
        return ca.if_else(condition, then, otherwise)

    def clip(self, value: Value, bound: Value) -> Value:
        return ca.fmin(ca.fmax(value, -bound), bound)

    def concat(self, *parts: Value) -> Value:
        return ca.vertcat(*parts)

    def zeros(self, n: int) -> Value:
        return ca.MX.zeros(n)


class Numbers(Symbols):
    """:class:`Arithmetic` on numbers: CasADi's operations of :class:`Symbols` on DM values, evaluated
    at once (app.control.debug; the warm start of a single solve, app.control.mpc)."""

    def zeros(self, n: int) -> Value:
        return ca.DM.zeros(n)


NUMBERS = Numbers()
