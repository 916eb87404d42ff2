"""Engine and sessions. SQLite gets WAL, foreign keys and a busy timeout."""

from __future__ import annotations

import os
import stat
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, SessionTransaction, sessionmaker


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA busy_timeout=10000")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.close()


#: SQLite's companions of a database file (WAL mode), made with the file's own mode.
SQLITE_COMPANIONS = ("-wal", "-shm", "-journal")


def private_database_file(path: Path) -> None:
    """Create the SQLite file (and its folder) readable by its owner only (0600), or take
    group and other permissions away from one that has them: it holds password hashes
    and marketplace ids. SQLite makes the -wal and -shm files with the database file's
    mode; existing ones are narrowed too."""
    path.parent.mkdir(parents=True, exist_ok=True)
    os.close(os.open(path, os.O_WRONLY | os.O_CREAT, 0o600))
    for file in (path, *(path.with_name(path.name + suffix) for suffix in SQLITE_COMPANIONS)):
        try:
            mode = stat.S_IMODE(file.stat().st_mode)
            if mode & 0o077:
                file.chmod(mode & 0o700)
        except FileNotFoundError:
            continue


def make_engine(url: str, *, pool_size: int = 5, max_overflow: int = 10) -> Engine:
    """An engine for ``url``; a SQLite file's folder is created when missing.

    ``pool_size`` + ``max_overflow`` bound the connections, hence the requests that
    use the database at once (the app passes its settings' pool sizes).
    """
    pool = {"pool_size": pool_size, "max_overflow": max_overflow}
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        database = parsed.database
        if database and database != ":memory:" and not database.startswith("file:"):
            private_database_file(Path(database))
        engine = create_engine(
            url, connect_args={"check_same_thread": False, "timeout": 10}, **pool
        )
        event.listen(engine, "connect", _sqlite_pragmas)
        return engine
    return create_engine(url, pool_pre_ping=True, **pool)


def make_session_factory(engine: Engine) -> sessionmaker[Session]:
    factory = sessionmaker(bind=engine, expire_on_commit=False)
    if engine.dialect.name == "sqlite":
        _serialise_writes(factory, threading.Lock())
    return factory


def _serialise_writes(factory: sessionmaker[Session], lock: threading.Lock) -> None:
    """One writing transaction at a time in this process, queued on a lock.

    SQLite lets one writer in at a time; the others wait in its busy handler, which
    polls with sleeps of up to 100 ms, so under load writes convoy and hold pooled
    connections for seconds. Here a session takes ``lock`` at its first flush and
    gives it back when its outermost transaction ends (commit, rollback or close):
    waiting writers wake at once, in order. Other processes (a CLI import while
    serving) still meet the busy timeout.
    """

    @event.listens_for(factory, "before_flush")
    def _take(session: Session, _context: Any, _instances: Any) -> None:
        if not session.info.get("holds_write_lock"):
            lock.acquire()
            session.info["holds_write_lock"] = True

    @event.listens_for(factory, "after_transaction_end")
    def _give(session: Session, transaction: SessionTransaction) -> None:
        if transaction.parent is None and session.info.pop("holds_write_lock", False):
            lock.release()


@contextmanager
def session_scope(factory: sessionmaker[Session]) -> Iterator[Session]:
    """A session that commits on success and rolls back on any error."""
    session = factory()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()
