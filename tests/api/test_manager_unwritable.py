"""A job's end that the database refuses to store (a full disk) does not stop the service: its
clients get their final message and the queue goes on."""

from __future__ import annotations

import pytest
from sqlalchemy.exc import OperationalError

from app.api.db import Database
from app.config.loader import config_to_dict, load_config
from app.messages import failure
from tests.api.running import running_job


class Refusing:
    """A session factory whose sessions fail on write, as SQLite does on a full disk."""

    def __init__(self, db: Database) -> None:
        self.db = db

    def __call__(self):
        session = self.db.sessions()

        def refuse(*_args, **_kwargs):
            raise OperationalError("UPDATE jobs", {}, Exception("database or disk is full"))

        session.flush = refuse
        return session


def test_an_end_that_cannot_be_stored_still_reaches_the_clients_and_frees_the_queue(tmp_path, capsys):
    manager, db, row = running_job(tmp_path, "b" * 32, config_to_dict(load_config("case1")))
    manager.pending.clear()  # it runs: nothing is waiting
    stream = manager.streams[row.id]
    db.session = Refusing(db)
    manager._finish(row.id, failure("writing results failed: OSError: [Errno 28] No space left on device"))
    assert row.id not in manager.running and row.id not in manager.streams, "the job is no longer tracked"
    assert stream.final is not None and stream.final["status"] == "failed", "its clients get the final message"
    assert "could not be stored" in capsys.readouterr().err
    with pytest.raises(OperationalError):
        db.session().flush()
