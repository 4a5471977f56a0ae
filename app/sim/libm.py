"""Elementary functions of arrays computed by the C library's scalar routines, as the closed loop's.

The compiled libraries (app.sim.compiled) and CasADi's virtual machine call the C library's ``sin``,
``cos``, ``exp``, ``atan2``... one number at a time. numpy's ufuncs choose SIMD kernels by CPU at
import: on an AVX-512 CPU (numpy's X86_V4) ``np.exp`` and ``np.arctan2`` are other implementations,
whose last bits differ from the C library's, so a run's inputs (the reference, the disturbance)
would differ from one x86-64 CPU to another, and chaotic runs with them (docs/repeatability.md).
These go through Python's ``math``, which calls the C library: the same numbers on every CPU whose C
library computes them alike (the same numbers numpy gives where it has no SIMD kernel of its own).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _elementwise(fn: Callable[..., float]) -> Callable[..., NDArray[np.float64]]:
    def apply(*args: ArrayLike) -> NDArray[np.float64]:
        arrays = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in args))
        shape = arrays[0].shape
        values = map(fn, *(a.ravel().tolist() for a in arrays))
        return np.fromiter(values, np.float64, math.prod(shape)).reshape(shape)

    apply.__doc__ = f"``{fn.__name__}`` of each element (numpy broadcasting), by the C library."
    return apply


sin = _elementwise(math.sin)
cos = _elementwise(math.cos)
exp = _elementwise(math.exp)
arctan2 = _elementwise(math.atan2)
