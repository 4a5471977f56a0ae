"""jobs.study: what a run adds to a docking study (its error trace and entry-plane crossing; nullable).

Revision ID: 0003
Revises: 0002
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision: str | None = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    if "study" in {c["name"] for c in sa.inspect(op.get_bind()).get_columns("jobs")}:
        return  # tables made by create_all from these models (a pre-migration data dir's way) have it
    op.add_column("jobs", sa.Column("study", sa.JSON(), nullable=True))  # jobs run before it have none


def downgrade() -> None:
    raise NotImplementedError("the service never downgrades; restore the backup taken before the upgrade")
