"""Which attitude bounds a baseline holds hard at sample k: the search phase's before ``k_T1``
(Eq. 29), the docking phase's from it on; the baselines re-impose them only when they change."""

from __future__ import annotations

from app.config.schema import AttitudeBounds, ConstraintsConfig


class PhaseBounds:
    """The bounds in force at each sample, reported once per change of phase."""

    def __init__(self, constraints: ConstraintsConfig, k_T1: int) -> None:
        self.constraints = constraints
        self.k_T1 = k_T1
        self._docking: bool | None = None  # the phase whose bounds were last handed out

    def changed(self, k: int) -> AttitudeBounds | None:
        """The bounds that apply from sample ``k`` if they differ from the last ones handed out, else None."""
        docking = k >= self.k_T1
        if docking == self._docking:
            return None
        self._docking = docking
        return self.constraints.docking if docking else self.constraints.search
