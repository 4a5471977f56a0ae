"""Calling a compiled CasADi function through preallocated numpy buffers.

A plain ``Function`` call from numpy converts every argument (about 25 us per call); the buffer
interface reads and writes our own arrays in place, which is what keeps a closed-loop step fast.
"""

from __future__ import annotations

from typing import Any, ClassVar, Protocol, cast

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from app.sim.fresh import evaluated


class _Buffer(Protocol):
    """``casadi.FunctionBuffer`` as its Python binding takes it: one buffer per argument (casadi's
    stubs list the C++ pointer and byte size separately, which Python does not pass)."""

    def set_arg(self, i: int, a: memoryview) -> None: ...

    def set_res(self, i: int, a: memoryview) -> None: ...

    def stats(self) -> dict[str, Any]: ...

    def ret(self) -> int: ...


class BufferedFunction:
    """Owns one float64 array per input and output of ``fn``; ``__call__`` evaluates in place.

    Write inputs into ``self.inputs[name]`` (or pass them to :meth:`__call__`), then read
    ``self.outputs[name]``. Matrices are stored column-major (CasADi's layout), flattened. Made in a
    run's setup, it evaluates the run's own instance of a function with solver memory (``evaluates``,
    app.sim.fresh); ``fn`` stays the function it was made from (graphs are built and keyed on it).
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self.inputs: dict[str, NDArray[np.float64]] = {fn.name_in(i): np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())}
        self.outputs: dict[str, NDArray[np.float64]] = {
            fn.name_out(i): np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())
        }
        self.evaluates = evaluated(fn)
        buffer, self._eval = self.evaluates.buffer()
        self._buffer = cast(_Buffer, buffer)
        for i in range(fn.n_in()):
            self._buffer.set_arg(i, self.inputs[fn.name_in(i)].data)
        for i in range(fn.n_out()):
            self._buffer.set_res(i, self.outputs[fn.name_out(i)].data)

    def bind_input(self, name: str, array: NDArray[np.float64]) -> None:
        """Read input ``name`` from ``array`` (float64, contiguous, of the input's size) in place of
        its own buffer: whatever writes ``array`` sets the input, with no copy."""
        i = self.fn.index_in(name)
        if array.dtype != np.float64 or array.size != self.fn.nnz_in(i) or not array.flags.c_contiguous:
            raise ValueError(f"input {name}: needs a contiguous float64 array of {self.fn.nnz_in(i)} entries")
        self.inputs[name] = array
        self._buffer.set_arg(i, array.data)

    def __call__(self, **inputs: Any) -> dict[str, NDArray[np.float64]]:
        own = self.inputs
        for name, value in inputs.items():
            if value is not own[name]:  # an input handed its own buffer is in place already
                own[name][:] = value
        self._eval()
        return self.outputs

    def ret(self) -> int:
        """The return code of the last evaluation (0: success)."""
        return self._buffer.ret()

    def stats(self) -> dict[str, Any]:
        """Solver statistics of the last evaluation (for solver functions)."""
        return self._buffer.stats()


class BufferedBlock:
    """A component of a composed sample (app.control.algorithm1): its sample function with buffers
    (``buffer``), and the inputs that are its parameters (read in place, so an edit between samples
    applies from the next) and its carried state, by the names its kind declares."""

    PARAMETERS: ClassVar[tuple[str, ...]] = ()
    STATE: ClassVar[tuple[str, ...]] = ()

    def __init__(self, fn: ca.Function) -> None:
        self.buffer = BufferedFunction(fn)

    @property
    def parameters(self) -> dict[str, NDArray[np.float64]]:
        return {name: self.buffer.inputs[name] for name in self.PARAMETERS}

    @property
    def state(self) -> dict[str, NDArray[np.float64]]:
        return {name: self.buffer.inputs[name] for name in self.STATE}
