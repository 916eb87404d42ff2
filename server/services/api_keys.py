"""Robots' API keys: created and revoked by owners, stored as their SHA-256 only.

A key is ``rbk_`` and 43 URL-safe characters (256 random bits), shown once when it is
created. A fast hash is enough for keys this long (no one guesses 256 bits), and a
slow one (Argon2) would cost every prediction tens of milliseconds.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import secrets

from sqlalchemy import or_, select, update
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session

from server import models
from server.errors import ConflictError
from server.services import audit
from server.services.names import check_name
from server.services.rows import get_row
from server.services.sessions import as_utc, utcnow

KEY_PREFIX = "rbk_"
#: Characters of a key kept in the clear, to tell keys apart in lists.
SHOWN = 10
#: ``last_used_at`` is written at most this often per key (predictions do not all write).
LAST_USED_EVERY = dt.timedelta(minutes=1)


def key_hash(key: str) -> str:
    return hashlib.sha256(key.encode()).hexdigest()


def create_api_key(
    *, db: Session, name: str, admin: models.Admin | None
) -> tuple[models.ApiKey, str]:
    """A new key named ``name`` (commits, audited): the row and the key, shown once. The
    name follows ``server.services.names`` (kind "api_key": a visible character first and
    last); names need not be unique (the id tells keys apart)."""
    check_name("api_key", name, loc=("body", "name"))
    key = KEY_PREFIX + secrets.token_urlsafe(32)
    row = models.ApiKey(
        name=name,
        prefix=key[:SHOWN],
        key_hash=key_hash(key),
        created_by=None if admin is None else admin.id,
    )
    db.add(row)
    db.flush()
    audit.record(
        db=db,
        admin=admin,
        action="api_key.create",
        target=f"api_key:{row.id}",
        after={"name": name},
    )
    db.commit()
    return row, key


def list_api_keys(*, db: Session) -> list[models.ApiKey]:
    return list(db.scalars(select(models.ApiKey).order_by(models.ApiKey.id)).all())


def revoke_api_key(*, db: Session, key_id: int, admin: models.Admin | None) -> models.ApiKey:
    """Revoke a key at once (commits, audited); a revoked key stays listed."""
    row = get_row(db, models.ApiKey, key_id, "API key")
    if row.revoked_at is not None:
        raise ConflictError(f"API key {key_id} is already revoked")
    row.revoked_at = utcnow()
    audit.record(
        db=db,
        admin=admin,
        action="api_key.revoke",
        target=f"api_key:{key_id}",
        before={"revoked": False},
        after={"revoked": True},
    )
    db.commit()
    return row


def authenticate(*, db: Session, key: str) -> models.ApiKey | None:
    """The active key row of ``key``, or None (unknown or revoked)."""
    if not key.startswith(KEY_PREFIX) or len(key) > 200:
        return None
    row = db.scalar(select(models.ApiKey).where(models.ApiKey.key_hash == key_hash(key)))
    if row is None or row.revoked_at is not None:
        return None
    _mark_used(db, row)
    return row


def _mark_used(db: Session, row: models.ApiKey) -> None:
    """Set the key's ``last_used_at`` to now if it is older than :data:`LAST_USED_EVERY`
    (commits when it writes). Best effort: a busy database leaves it as it was rather
    than refuse the robot's request."""
    now = utcnow()
    if row.last_used_at is not None and now - as_utc(row.last_used_at) < LAST_USED_EVERY:
        return
    stale = or_(
        models.ApiKey.last_used_at.is_(None), models.ApiKey.last_used_at < now - LAST_USED_EVERY
    )
    try:
        db.execute(
            update(models.ApiKey)
            .where(models.ApiKey.id == row.id, stale)
            .values(last_used_at=now)
            .execution_options(synchronize_session=False)
        )
        db.commit()
    except OperationalError:
        db.rollback()
