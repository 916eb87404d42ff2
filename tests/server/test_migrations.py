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
