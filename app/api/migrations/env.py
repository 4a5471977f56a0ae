"""Alembic's environment: run on the connection :func:`app.api.migrations.upgrade` hands over."""

from __future__ import annotations

from alembic import context

from app.api.db import Base

context.configure(connection=context.config.attributes["connection"], target_metadata=Base.metadata)
with context.begin_transaction():
    context.run_migrations()
