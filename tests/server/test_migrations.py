"""Alembic: empty → head → base → head on SQLite and PostgreSQL; head matches the models."""

from __future__ import annotations

from pathlib import Path

import sqlalchemy as sa
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext

from server.db import make_engine
from server.models import Base
from tests.server.conftest import EmptyDatabases, alembic_config, make_settings


def _tables(url: str) -> set[str]:
    engine = make_engine(url)
    try:
        return set(sa.inspect(engine).get_table_names())
    finally:
        engine.dispose()


def test_migrations_upgrade_downgrade_round_trip(
    databases: EmptyDatabases, tmp_path: Path, blob_dir: Path
) -> None:
    url = databases.new()
    try:
        config = alembic_config(make_settings(tmp_path, url, blob_dir))
        command.upgrade(config, "head")
        assert _tables(url) == set(Base.metadata.tables) | {"alembic_version"}
        engine = make_engine(url)
        try:
            with engine.connect() as connection:
                context = MigrationContext.configure(connection, opts={"compare_type": True})
                assert compare_metadata(context, Base.metadata) == []
        finally:
            engine.dispose()
        command.downgrade(config, "base")
        assert _tables(url) <= {"alembic_version"}
        command.upgrade(config, "head")
        assert set(Base.metadata.tables) <= _tables(url)
    finally:
        databases.drop(url)


def test_sqlite_database_uses_wal_and_foreign_keys(tmp_path: Path) -> None:
    engine = make_engine(f"sqlite:///{tmp_path / 'x.sqlite3'}")
    try:
        with engine.connect() as connection:
            assert connection.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
            assert connection.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
    finally:
        engine.dispose()


def test_sessions_keep_their_study_through_0007(
    databases: EmptyDatabases, tmp_path: Path, blob_dir: Path
) -> None:
    """Each study name sessions carried becomes a study row the sessions point at."""
    url = databases.new()
    try:
        config = alembic_config(make_settings(tmp_path, url, blob_dir))
        command.upgrade(config, "0005")
        engine = make_engine(url)
        try:
            with engine.begin() as c:
                c.execute(
                    sa.text(
                        "INSERT INTO workers (id, marketplace, external_id, browser, public_name,"
                        " flagged) VALUES (1, 'invite', 'pilot:anonymous', '', 'w1', false)"
                    )
                )
                for sid, study in ((1, "pilot"), (2, "pilot"), (3, "HIT7"), (4, None)):
                    c.execute(
                        sa.text(
                            "INSERT INTO sessions (id, worker_id, marketplace, study, status,"
                            " completion_code) VALUES (:i, 1, 'invite', :s, 'open', 'C')"
                        ),
                        {"i": sid, "s": study},
                    )
            command.upgrade(config, "head")
            with engine.connect() as c:
                studies: dict[str, int] = {
                    name: int(i) for name, i in c.execute(sa.text("SELECT name, id FROM studies"))
                }
                rows = c.execute(sa.text("SELECT id, study, study_id FROM sessions ORDER BY id"))
                linked = [(i, s, sid) for i, s, sid in rows]
        finally:
            engine.dispose()
        assert set(studies) == {"pilot", "HIT7"}
        assert linked == [
            (1, "pilot", studies["pilot"]),
            (2, "pilot", studies["pilot"]),
            (3, "HIT7", studies["HIT7"]),
            (4, None, None),
        ]
        command.downgrade(config, "0005")  # the names stay in sessions.study
    finally:
        databases.drop(url)
