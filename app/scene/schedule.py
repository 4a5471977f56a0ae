"""A stored job's edit schedule as the scene shows it (issue 16, part 4): which edits are in force
at a sample of the run, the config they make, and what each changed (from which value to which)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from app.config.loader import config_to_dict, in_force, lookup
from app.config.schema import Edit, RunConfig


@dataclass(frozen=True)
class Schedule:
    """A job's config as submitted, with its ``edits`` (RunConfig.edits: overrides from sample k on)."""

    cfg: RunConfig

    @property
    def edits(self) -> tuple[Edit, ...]:
        return self.cfg.edits

    def count_at(self, k: int) -> int:
        """How many edits are in force at sample ``k``."""
        return sum(1 for edit in self.edits if edit.k <= k)

    def config_at(self, k: int) -> RunConfig:
        """The config in force at sample ``k`` (the edits from sample k or before applied)."""
        return in_force(self.cfg, before=k + 1)

    def changes(self) -> list[tuple[Edit, dict[str, tuple[Any, Any]]]]:
        """Each edit with, for each field it set, the value before it and the value it set."""
        out = []
        for edit in self.edits:
            before = config_to_dict(self.config_at(edit.k - 1))
            after = config_to_dict(self.config_at(edit.k))
            out.append((edit, {name: (lookup(before, name), lookup(after, name)) for name in edit.overrides}))
        return out
