"""The audit log: every write by an admin, recorded in the same transaction as the write.

Services call :func:`record` before they commit, so an entry exists exactly when its
write does (a failed write leaves no entry, and no write goes unrecorded).
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server import models

#: The actor of writes made from the command line (no admin logged in).
COMMAND_LINE = "command line"
#: The actor of a failed sign-in (the name tried is in ``after``).
ANONYMOUS = "anonymous"


def record(
    *,
    db: Session,
    admin: models.Admin | None,
    action: str,
    target: str,
    before: dict[str, Any] | None = None,
    after: dict[str, Any] | None = None,
    actor: str | None = None,
) -> models.AuditEntry:
    """Add an entry to ``db`` (not committed: it goes with the caller's write).
    ``actor``: who, when no admin is (default: the admin's name, else the command line)."""
    if actor is None:
        actor = COMMAND_LINE if admin is None else admin.username
    entry = models.AuditEntry(
        admin_id=None if admin is None else admin.id,
        actor=actor,
        action=action,
        target=target,
        before=before,
        after=after,
    )
    db.add(entry)
    return entry


def record_now(
    *,
    db: Session,
    admin: models.Admin | None,
    action: str,
    target: str,
    before: dict[str, Any] | None = None,
    after: dict[str, Any] | None = None,
    actor: str | None = None,
) -> models.AuditEntry:
    """:func:`record` an event that writes nothing else (a sign-in, an export), and commit."""
    entry = record(
        db=db, admin=admin, action=action, target=target, before=before, after=after, actor=actor
    )
    db.commit()
    return entry


def list_entries(
    *, db: Session, action: str | None = None, skip: int = 0, limit: int = 100
) -> tuple[list[models.AuditEntry], int]:
    """Newest first; ``action`` filters by exact action or by a dotted prefix (``model.``)."""
    query = select(models.AuditEntry)
    if action:
        condition = (
            models.AuditEntry.action.startswith(action)
            if action.endswith(".")
            else models.AuditEntry.action == action
        )
        query = query.where(condition)
    count = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = db.scalars(query.order_by(models.AuditEntry.id.desc()).offset(skip).limit(limit)).all()
    return list(rows), count
