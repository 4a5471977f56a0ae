"""The database's schema revisions (Alembic), applied by the service at start.

``versions/`` holds one file per revision: 0001 is the schema as of git tag ``schema-v0`` (the last
version without migrations), each later one a change to it. :func:`upgrade` brings a database to
the newest revision in one transaction: a new database is created by the revisions, one made
before migrations existed (tables, no ``alembic_version``) is stamped at the baseline first, and
one at a revision this code does not know (made by a newer version) is refused.
"""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Connection, inspect, text

from app.api.db import make_engine

BASELINE = "0001"  # the schema as of git tag schema-v0
LOCK_KEY = 0x757576  # PostgreSQL advisory lock held while upgrading: one server migrates at a time


class SchemaTooNew(RuntimeError):
    """The database was migrated by a newer version of the service than this one."""


def alembic_config(connection: Connection | None = None) -> Config:
    """Alembic's config for the revisions of this package, running on ``connection``."""
    config = Config()
    config.set_main_option("script_location", str(Path(__file__).parent))
    config.attributes["connection"] = connection
    return config


def head() -> str:
    """The newest revision this code knows."""
    revision = ScriptDirectory.from_config(alembic_config()).get_current_head()
    assert revision is not None
    return revision


def current_revision(connection: Connection) -> str | None:
    """The database's revision; None for an empty database or one made before migrations."""
    return MigrationContext.configure(connection).get_current_revision()


def upgrade(url: str) -> tuple[str | None, str]:
    """Bring the database at ``url`` to the newest revision; its revision before and after.

    :class:`SchemaTooNew` (nothing changed) if the database is at a revision this code does not know.
    """
    engine = make_engine(url, migrating=True)
    try:
        with engine.begin() as connection:
            if connection.dialect.name == "postgresql":
                connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": LOCK_KEY})
            config = alembic_config(connection)
            before = current_revision(connection)
            known = {script.revision for script in ScriptDirectory.from_config(config).walk_revisions()}
            if before is not None and before not in known:
                raise SchemaTooNew(
                    f"the database {engine.url.render_as_string(hide_password=True)} is at schema revision "
                    f"{before}, which this version of uuv does not know (its newest is {head()}): a newer "
                    "uuv upgraded it. Run that version (git pull, make install), or point --database-url "
                    "or --data-dir at another database"
                )
            if before is None and inspect(connection).has_table("jobs"):
                command.stamp(config, BASELINE)
            command.upgrade(config, "head")
            if connection.dialect.name == "sqlite":  # foreign keys were off: check them before committing
                broken = connection.exec_driver_sql("PRAGMA foreign_key_check").all()
                if broken:
                    raise RuntimeError(f"the migration broke foreign keys (rolled back): {broken[:5]}")
            after = current_revision(connection)
    finally:
        engine.dispose()
    assert after is not None
    return before, after
