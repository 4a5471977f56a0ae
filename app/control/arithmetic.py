"""The few operations a composition (app.control.algorithm1) needs beyond ``+ - * /`` and slicing,
on numbers (numpy) and on symbols (CasADi MX): the same expression evaluated both ways."""

from __future__ import annotations

from typing import Any, Protocol

import casadi as ca
import numpy as np

Value = Any  # an ndarray, float or bool numerically; a casadi.MX symbolically


class Arithmetic(Protocol):
    def select(self, condition: Value, then: Value, otherwise: Value) -> Value:
        """``then`` where ``condition`` holds (is nonzero), else ``otherwise``."""
        ...

    def clip(self, value: Value, bound: Value) -> Value:
        """``value`` limited per axis to ``[-bound, bound]`` (NaN as C's ``fmin``/``fmax`` treat it)."""
        ...

    def concat(self, *parts: Value) -> Value: ...

    def zeros(self, n: int) -> Value: ...


class Numbers:
    """:class:`Arithmetic` on numpy arrays and floats."""

    def __init__(self) -> None:
        self._zeros: dict[int, np.ndarray] = {}

    def select(self, condition: Value, then: Value, otherwise: Value) -> Value:
        return then if condition else otherwise

    def clip(self, value: Value, bound: Value) -> Value:
        return np.fmin(np.fmax(value, -bound), bound)

    def concat(self, *parts: Value) -> Value:
        return np.concatenate(parts)

    def zeros(self, n: int) -> Value:
        """Zeros (n,), shared: never write into them."""
        if (zeros := self._zeros.get(n)) is None:
            zeros = self._zeros[n] = np.zeros(n)
            zeros.flags.writeable = False
        return zeros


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


NUMBERS = Numbers()
