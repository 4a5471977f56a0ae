"""Named layouts of flat vectors: a solver's parameter vector, a sample's inputs, its carried state
and its record, each declared once by its parts' names and sizes and read or written by name."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca


@dataclass(frozen=True)
class Part:
    """A slice of a flat vector."""

    start: int
    size: int

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)


class Layout:
    """Names and sizes of the parts of a flat vector, in order."""

    def __init__(self, sizes: Mapping[str, int]) -> None:
        self.parts, start = {}, 0
        for name, size in sizes.items():
            self.parts[name] = Part(start, size)
            start += size
        self.size = start

    def __contains__(self, name: str) -> bool:
        return name in self.parts

    def split(self, v: Any) -> dict[str, Any]:
        """The parts of ``v`` (an array or a CasADi vector) by name."""
        return {name: v[part.slice] for name, part in self.parts.items()}

    def join(self, values: Mapping[str, Any]) -> Any:
        """The vector of ``values`` (one for each part, CasADi), in order."""
        return ca.vertcat(*[values[name] for name in self.parts])

    def symbols(self) -> dict[str, ca.MX]:
        """A symbol for each part, of its name and size."""
        return {name: ca.MX.sym(name, part.size) for name, part in self.parts.items()}

    def get(self, v: Any, name: str) -> Any:
        """Part ``name`` of ``v``."""
        return v[self.parts[name].slice]

    def set(self, v: Any, **values: Any) -> None:
        """Write ``values`` into their parts of ``v`` (an array, or a CasADi vector), in place."""
        for name, value in values.items():
            v[self.parts[name].slice] = value
