"""Alembic environment: the server's settings and metadata, nothing else.

The URL is ``Settings().sqlalchemy_url``; tests (and ``server.cli``) pass their own
``Settings`` as ``config.attributes["settings"]``.
"""

from __future__ import annotations

from alembic import context

from server.config import Settings, get_settings
from server.db import make_engine
from server.models import Base

config = context.config
settings: Settings = config.attributes.get("settings") or get_settings()
target_metadata = Base.metadata


def run_offline() -> None:
    context.configure(
        url=settings.sqlalchemy_url,
        target_metadata=target_metadata,
        literal_binds=True,
        render_as_batch=True,
    )
    with context.begin_transaction():
        context.run_migrations()


def run_online() -> None:
    engine = make_engine(settings.sqlalchemy_url)
    try:
        with engine.connect() as connection:
            context.configure(
                connection=connection,
                target_metadata=target_metadata,
                render_as_batch=True,  # SQLite alters tables by copying them
                compare_type=True,
            )
            with context.begin_transaction():
                context.run_migrations()
    finally:
        engine.dispose()


if context.is_offline_mode():
    run_offline()
else:
    run_online()
