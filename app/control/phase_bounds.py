"""Which attitude bounds a baseline holds hard at a sample: the search phase's before the transition
starts (Eq. 29, at ``k_T1`` or when the range trigger fires), the docking phase's from it on. A block
of the baselines' compositions (app.control.algorithm1), on numbers only (they run step by step):
it re-imposes the bounds only when the phase changes."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any, ClassVar

from numpy.typing import NDArray

from app.config.schema import AttitudeBounds, ConstraintsConfig


class PhaseBounds:
    """Hands ``impose`` the bounds of each sample's phase when they change."""

    # What it returns: nothing (it runs on numbers only, app.control.composition.OnNumbers)
    returns: ClassVar[Mapping[str, int]] = MappingProxyType({})

    def __init__(self, constraints: ConstraintsConfig, impose: Callable[[AttitudeBounds], None]) -> None:
        self.constraints, self.impose = constraints, impose
        self._docking: bool | None = None  # the phase whose bounds were last imposed

    def __call__(self, docking: Any) -> dict[str, NDArray[Any]]:
        """Impose the docking bounds where ``docking`` (the transition has started), else the search bounds."""
        docking = bool(docking)
        if docking != self._docking:
            self._docking = docking
            self.impose(self.constraints.docking if docking else self.constraints.search)
        return {}
