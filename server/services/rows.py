"""Row look-ups the services share: a row by id or a 404 that names it; the next position."""

from __future__ import annotations

from typing import Any, TypeVar

from sqlalchemy import ColumnElement, func, select
from sqlalchemy.orm import InstrumentedAttribute, Session

from server import models
from server.errors import NotFoundError

Row = TypeVar("Row", bound=models.Base)


def get_row(db: Session, model: type[Row], row_id: int, what: str, **options: Any) -> Row:
    """The ``model`` row ``row_id``, or :class:`NotFoundError` "no {what} {row_id}".
    ``options`` go to ``Session.get`` (``populate_existing``, ``with_for_update``)."""
    row = db.get(model, row_id, **options)
    if row is None:
        raise NotFoundError(f"no {what} {row_id}")
    return row


def next_position(
    db: Session, column: InstrumentedAttribute[Any], *where: ColumnElement[bool]
) -> int:
    """One more than the largest ``column`` among the rows ``where`` holds (0 for none)."""
    top = db.scalar(select(func.coalesce(func.max(column), -1)).where(*where))
    return (top if top is not None else -1) + 1
