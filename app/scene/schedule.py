"""A stored job's config and its edit schedule (issue 16, part 4): the config as submitted and the
dotted overrides applied at sample ``k`` of the run, in sample order; which of them are in force
at a time of the run, and the config they make."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from app.config.loader import apply_overrides, config_to_dict, lookup, validate
from app.config.schema import RunConfig


@dataclass(frozen=True)
class Edit:
    """The overrides applied from sample ``k`` (at ``t`` = k T) on."""

    k: int
    t: float
    overrides: dict[str, Any]


@dataclass(frozen=True)
class Schedule:
    """A job's ``config`` as submitted (a plain dict, without its ``edits``) and its ``edits``."""

    config: dict[str, Any]
    edits: tuple[Edit, ...]

    @classmethod
    def of(cls, stored: Mapping[str, Any]) -> Schedule:
        """From a job's stored config (GET /api/jobs/{id}/config), whose ``edits`` list is
        ``[{k, overrides}]`` (absent for a job stored before edit schedules: no edits)."""
        config = {name: value for name, value in stored.items() if name != "edits"}
        T = float(validate(config).T)
        edits = sorted(stored.get("edits") or [], key=lambda e: int(e["k"]))
        return cls(config, tuple(Edit(int(e["k"]), int(e["k"]) * T, dict(e["overrides"])) for e in edits))

    def in_force(self, t: float) -> int:
        """How many edits are in force at time ``t`` (s) of the run."""
        return sum(1 for e in self.edits if e.t <= t + 1e-9)

    def config_after(self, count: int) -> RunConfig:
        """The config with the first ``count`` edits applied."""
        cfg = validate(self.config)
        for edit in self.edits[:count]:
            cfg = apply_overrides(cfg, edit.overrides)
        return cfg

    def changes(self) -> list[tuple[Edit, dict[str, tuple[Any, Any]]]]:
        """Each edit with, for each field it set, the value before it and the value it set."""
        out = []
        before = config_to_dict(self.config_after(0))
        for i, edit in enumerate(self.edits):
            after = config_to_dict(self.config_after(i + 1))
            out.append((edit, {name: (lookup(before, name), lookup(after, name)) for name in edit.overrides}))
            before = after
        return out
