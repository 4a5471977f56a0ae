"""Schema migrations, on SQLite and on PostgreSQL: a data dir written by the version before
migrations (tag schema-v0, tests/api/fixtures/) is upgraded at start with every job, event, metric
and file kept; the models and the revisions agree; a database newer than the code is refused."""

from __future__ import annotations

import shutil
import subprocess
import threading
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import MetaData, inspect, select, text

from app.api.db import Base, Database, engine_url, make_engine
from app.api.migrations import SchemaTooNew, current_revision, head, upgrade
from app.api.settings import Settings
from app.command import uuv_command
from tests.probe import free_port, sha256_tree
from tests.support import make_client, wait_ended

pytestmark = pytest.mark.timeout(120)
ON_BOTH_DATABASES = True  # what is stored: on SQLite and on PostgreSQL (tests/conftest.py)
SCHEMA_V0 = Path(__file__).parent / "fixtures" / "schema-v0"
TABLES = ("comparisons", "sweeps", "jobs", "events")  # parents first


def rows(url: str) -> dict[str, list[dict[str, Any]]]:
    """Every row of every table, in a stable order."""
    engine = make_engine(url)
    try:
        metadata = MetaData()
        metadata.reflect(engine, only=TABLES)
        with engine.connect() as connection:
            return {
                name: [dict(r._mapping) for r in connection.execute(select(table).order_by(*table.primary_key))]
                for name, table in metadata.tables.items()
            }
    finally:
        engine.dispose()


def differences(url: str) -> list[Any]:
    """What alembic's autogenerate would change to make the database match the models."""
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            return compare_metadata(MigrationContext.configure(connection), Base.metadata)
    finally:
        engine.dispose()


def revision(url: str) -> str | None:
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            return current_revision(connection)
    finally:
        engine.dispose()


def copy_schema_v0(data_dir: Path, database_url: str | None) -> str:
    """The fixture's data dir at ``data_dir``; on PostgreSQL its tables and rows moved into the empty
    database at ``database_url``, as schema-v0 made them (no alembic_version). The URL of its database."""
    shutil.copytree(SCHEMA_V0, data_dir)
    sqlite_url = Settings.model_validate({"data_dir": data_dir}).resolved_database_url
    if database_url is None:
        return sqlite_url
    source, target = make_engine(sqlite_url), make_engine(database_url)
    try:
        metadata = MetaData()
        metadata.reflect(source, only=TABLES)
        for table in metadata.tables.values():
            for column in table.columns:
                column.type = column.type.as_generic()  # SQLite's DATETIME is PostgreSQL's TIMESTAMP
        metadata.create_all(target)
        with source.connect() as reading, target.begin() as writing:
            for name in TABLES:
                table = metadata.tables[name]
                data = [dict(r._mapping) for r in reading.execute(select(table))]
                writing.execute(table.insert(), data)
            if writing.dialect.name == "postgresql":  # the copied ids were given: move the sequence past them
                writing.execute(text("SELECT setval('events_id_seq', (SELECT max(id) FROM events))"))
    finally:
        source.dispose()
        target.dispose()
    (data_dir / "jobs.db").unlink()
    return database_url


def test_a_schema_v0_data_dir_is_upgraded_with_everything_kept(tmp_path, database_url):
    data_dir = tmp_path / "data"
    url = copy_schema_v0(data_dir, database_url)
    before, files = rows(url), sha256_tree(data_dir / "jobs")
    assert revision(url) is None and len(before["jobs"]) == 7 and before["events"], "the fixture as schema-v0 left it"
    assert {"comparisons", "sweeps"} <= {t for t in TABLES if before[t]}
    assert "rerun_of" not in before["jobs"][0]

    with make_client(data_dir, database_url=database_url) as client:
        assert revision(url) == head()
        assert differences(url) == [], "the upgraded database differs from the models"
        after = rows(url)
        for name in ("comparisons", "sweeps", "events"):
            assert after[name] == before[name], f"{name} changed"
        for old, new in zip(before["jobs"], after["jobs"], strict=True):
            assert new == {**old, "rerun_of": None, "study": None}, f"job {old['id']} changed"
        assert sha256_tree(data_dir / "jobs") == files, "a result file changed"

        listed = client.get("/api/jobs", params={"limit": 500}).json()
        assert listed["count"] == 7
        for old in before["jobs"]:
            job = client.get(f"/api/jobs/{old['id']}").json()
            assert (job["status"], job["reason"]) == (old["status"], old["reason"])
            served, kept = job["metrics"] or {}, old["metrics"] or {}
            assert {name: served[name] for name in kept} == kept, "every stored measure is served as it was"
            added = {name: served[name] for name in served.keys() - kept.keys()}
            assert all(value is None for value in added.values()), f"measures it never had are null: {added}"
            events = client.get(f"/api/jobs/{old['id']}/events").json()["data"]
            stored = [e for e in before["events"] if e["job_id"] == old["id"]]
            assert [(e["k"], e["kind"], e["detail"]) for e in events] == [
                (e["k"], e["kind"], e["detail"]) for e in stored
            ]
            assert client.get(f"/api/jobs/{old['id']}/timeseries", params={"every": 10}).status_code == 200
        with_figures = [j for j in before["jobs"] if j["figures"]]
        assert with_figures and client.get(f"/api/jobs/{with_figures[0]['id']}/figures").json()["count"] > 0
        comparison = client.get(f"/api/comparisons/{before['comparisons'][0]['id']}").json()
        assert comparison["status"] == "done" and len(comparison["jobs"]) == 2, comparison
        sweep = client.get(f"/api/sweeps/{before['sweeps'][0]['id']}").json()
        assert (sweep["status"], sweep["count"], sweep["done"]) == ("done", 2, 2), sweep
        study = client.get(f"/api/sweeps/{sweep['id']}/study").json()  # its jobs stored no study point
        assert (study["summary"], study["envelope"], study["crossings"], study["untraced"]) == (None, None, [], 2), (
            study
        )

        # the upgraded database takes new work: a rerun of the failed job, recorded as one
        (failed,) = [j for j in before["jobs"] if j["status"] == "failed"]
        answer = client.post(f"/api/jobs/{failed['id']}/rerun")
        assert answer.status_code == 202, answer.text
        again = wait_ended(client, answer.json()["id"], 90)
        assert again["status"] == "failed" and again["rerun_of"] == failed["id"], again
        assert client.get(f"/api/jobs/{again['id']}/events").json()["count"] > 0
        assert client.get(f"/api/jobs/{failed['id']}").json()["reruns"] == [again["id"]]
        assert client.delete(f"/api/jobs/{failed['id']}").status_code == 204
        assert client.get(f"/api/jobs/{again['id']}").json()["rerun_of"] is None, "ON DELETE SET NULL"


def test_models_and_migrations_agree(tmp_path, database_url):
    url = database_url or Settings(data_dir=tmp_path).resolved_database_url
    assert upgrade(url) == (None, head())
    assert differences(url) == [], "a model changed without a revision (or a revision without the model)"
    assert upgrade(url) == (head(), head()), "a second upgrade changes nothing"


def test_servers_starting_together_migrate_once(tmp_path, database_url):
    url = database_url or Settings(data_dir=tmp_path).resolved_database_url
    outcomes: list[Any] = []

    def start() -> None:
        try:
            outcomes.append(upgrade(url))
        except Exception as exc:  # noqa: BLE001 - the test reports what went wrong
            outcomes.append(exc)

    threads = [threading.Thread(target=start) for _ in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(60)
    assert Counter(outcomes) == {(None, head()): 1, (head(), head()): 2}, (
        "one migrates, the others wait and find it done"
    )
    assert differences(url) == []


def test_a_database_newer_than_the_code_is_refused(tmp_path, database_url):
    url = database_url or Settings(data_dir=tmp_path).resolved_database_url
    upgrade(url)
    engine = make_engine(url)
    with engine.begin() as connection:
        connection.execute(text("UPDATE alembic_version SET version_num = '9999'"))
        connection.execute(text("CREATE TABLE later_feature (id INTEGER PRIMARY KEY)"))
    engine.dispose()

    db = Database(url)
    with pytest.raises(SchemaTooNew, match=rf"schema revision 9999, which .* \(its newest is {head()}\)"):
        db.upgrade()
    db.dispose()
    extra = ["--database-url", database_url] if database_url else []
    done = subprocess.run(
        [*uuv_command(), "serve", "--no-scene", "--port", str(free_port()), "--data-dir", str(tmp_path), *extra],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 1, done.stdout + done.stderr
    assert "error: the database" in done.stderr and "9999" in done.stderr and head() in done.stderr, done.stderr
    assert revision(url) == "9999", "the refused database was left as it was"
    engine = make_engine(url)
    assert "later_feature" in inspect(engine).get_table_names()
    engine.dispose()


def test_a_pre_migration_database_with_rerun_of_is_stamped(tmp_path, database_url):
    """Tables made by create_all with jobs.rerun_of already (commit 7632977), no alembic_version:
    stamped at the baseline, and 0002 finds its column there."""
    url = database_url or Settings(data_dir=tmp_path).resolved_database_url
    engine = make_engine(url)
    metadata = MetaData()
    for table in Base.metadata.sorted_tables:
        table.to_metadata(metadata)
    metadata.create_all(engine)  # today's tables made the pre-migration way (jobs.rerun_of included)
    engine.dispose()
    assert upgrade(url) == (None, head())
    assert differences(url) == []


def test_plain_postgresql_urls_use_psycopg():
    assert engine_url("postgresql://u@127.0.0.1:5432/db").drivername == "postgresql+psycopg"
    assert engine_url("postgresql+psycopg://u@h/db").drivername == "postgresql+psycopg"
    assert engine_url("sqlite:////tmp/jobs.db").drivername == "sqlite"
