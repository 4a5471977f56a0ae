"""jobs.rerun_of: the job a rerun repeats (nullable, indexed; set to NULL when that job is deleted).

Revision ID: 0002
Revises: 0001
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision: str | None = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    bind = op.get_bind()
    if "rerun_of" in {c["name"] for c in sa.inspect(bind).get_columns("jobs")}:
        return  # a data dir made by commit 7632977 (create_all, no alembic_version) has it already
    # on SQLite the table is copied (ALTER cannot add a constraint there); foreign keys are off
    # while migrating (app.api.migrations), so dropping the old table does not cascade to the events
    with op.batch_alter_table("jobs") as batch:
        batch.add_column(sa.Column("rerun_of", sa.String(32), nullable=True))
        batch.create_foreign_key("fk_jobs_rerun_of", "jobs", ["rerun_of"], ["id"], ondelete="SET NULL")
        batch.create_index("ix_jobs_rerun_of", ["rerun_of"])


def downgrade() -> None:
    raise NotImplementedError("the service never downgrades; restore the backup taken before the upgrade")
