"""Rows named by their id or by a unique prefix of it (the short ids the dashboard shows)."""

from __future__ import annotations

import re
from typing import TypeVar

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.api.db import ComparisonRow, JobRow, SweepRow
from app.api.exceptions import NotFound

ID_OR_PREFIX = re.compile(r"^[0-9a-f]{8,32}$")  # a uuid4 hex, or its first 8 characters or more
Row = TypeVar("Row", JobRow, ComparisonRow, SweepRow)


def find(session: Session, model: type[Row], ident: str, what: str) -> Row:
    """The row of ``model`` whose id is ``ident`` or starts with it; :class:`NotFound` (a 404) naming
    ``what`` if none does, or if several do."""
    if not ID_OR_PREFIX.match(ident):
        raise NotFound(f"no {what} {ident[:40]!r} (an id is 32 hex characters, or 8 or more of its first)")
    if len(ident) == 32:
        row = session.get(model, ident)
    else:
        matches = session.scalars(select(model).where(model.id.startswith(ident)).limit(2)).all()
        if len(matches) > 1:
            raise NotFound(f"{what} id {ident!r} is the start of several {what}s' ids; give more characters")
        row = matches[0] if matches else None
    if row is None:
        raise NotFound(f"no {what} {ident!r}")
    return row
