"""Manuals: ordered steps (part + instruction), written whole, versioned once in use.

A step is the unit of crowd work: demonstrations, assignments and studies point at it. A
manual that any of them uses is never changed in place: saving new steps makes a new
version (the next ``manual_NNN``, ``replaces`` the old one) and retires the old one,
which stays with its steps and their demonstrations (exported as it was, no longer
served). No demonstration is orphaned or silently paired with another instruction.
"""

from __future__ import annotations

import re
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server import models, schemas
from server.errors import ConflictError, FieldError, InvalidInputError
from server.services import audit
from server.services.rows import get_row, next_position

MANUAL_NAME = re.compile(r"^manual_(\d+)$")


def get_manual(*, db: Session, manual_id: int) -> models.Manual:
    return get_row(db, models.Manual, manual_id, "manual")


def _checked_steps(
    obj: models.Object, steps: list[schemas.ManualStepIn]
) -> list[tuple[models.Part, str]]:
    parts = {p.id: p for p in obj.parts}
    errors = []
    checked = []
    for i, step in enumerate(steps):
        part = parts.get(step.part_id)
        text = " ".join(step.instruction.split())
        if part is None:
            errors.append(
                FieldError(
                    ("body", "steps", i, "part_id"), f"{obj.name} has no part {step.part_id}"
                )
            )
        if not text:
            errors.append(FieldError(("body", "steps", i, "instruction"), "must not be blank"))
        if part is not None and text:
            checked.append((part, text))
    if errors:
        raise InvalidInputError(errors)
    return checked


def _next_name(db: Session, object_id: int) -> str:
    names = db.scalars(select(models.Manual.name).where(models.Manual.object_id == object_id))
    used = [int(m.group(1)) for n in names if (m := MANUAL_NAME.match(n))]
    return f"manual_{max(used, default=0) + 1:03d}"


def _snapshot(manual: models.Manual) -> dict[str, Any]:
    return {
        "manual": manual.name,
        "version": manual.version,
        "steps": [[s.part.name, s.instruction] for s in manual.steps],
    }


def manual_uses(*, db: Session, manual_id: int) -> int:
    """Demonstrations (crowd, expert), assignments and studies (their tasks and tutorials)
    that point at the manual's steps."""
    steps = select(models.ManualStep.id).where(models.ManualStep.manual_id == manual_id)
    total = 0
    for column in (
        models.CrowdDemonstration.step_id,
        models.ExpertDemonstration.step_id,
        models.Assignment.step_id,
        models.StudyTask.step_id,
        models.Study.tutorial_step_id,
    ):
        total += db.scalar(select(func.count()).where(column.in_(steps))) or 0
    return total


def _new_manual(
    db: Session, obj: models.Object, steps: list[tuple[models.Part, str]], **fields: Any
) -> models.Manual:
    manual = models.Manual(
        object=obj,
        name=_next_name(db, obj.id),
        position=next_position(db, models.Manual.position, models.Manual.object_id == obj.id),
        **fields,
    )
    db.add(manual)
    _add_steps(db, manual, steps)
    return manual


def _add_steps(db: Session, manual: models.Manual, steps: list[tuple[models.Part, str]]) -> None:
    for k, (part, text) in enumerate(steps):
        db.add(models.ManualStep(manual=manual, position=k, part=part, instruction=text))
    db.flush()


def create_manual(
    *,
    db: Session,
    object_id: int,
    body: schemas.ManualWrite,
    admin: models.Admin | None,
) -> models.Manual:
    """A new manual of the object, named ``manual_NNN`` (the next free number; commits)."""
    obj = get_row(db, models.Object, object_id, "object")
    manual = _new_manual(db, obj, _checked_steps(obj, body.steps))
    db.refresh(manual)
    audit.record(
        db=db,
        admin=admin,
        action="manual.create",
        target=f"manual:{manual.id}",
        after=_snapshot(manual),
    )
    db.commit()
    return manual


def update_manual(
    *,
    db: Session,
    manual_id: int,
    body: schemas.ManualWrite,
    admin: models.Admin | None,
) -> tuple[models.Manual, bool]:
    """Save a manual's steps (commits): in place when nothing uses them, else as a new
    version that retires this one. Returns the manual now in force and whether it is new."""
    manual = get_manual(db=db, manual_id=manual_id)
    if manual.retired:
        newer = db.scalar(select(models.Manual.name).where(models.Manual.replaces_id == manual.id))
        raise ConflictError(
            f"{manual.name} is retired (replaced by {newer or 'a newer version'}); edit that one"
        )
    obj = manual.object
    steps = _checked_steps(obj, body.steps)
    before = _snapshot(manual)
    if manual_uses(db=db, manual_id=manual.id):
        new = _new_manual(db, obj, steps, version=manual.version + 1, replaces_id=manual.id)
        manual.retired = True
        db.refresh(new)
        audit.record(
            db=db,
            admin=admin,
            action="manual.version",
            target=f"manual:{manual.id}",
            before=before,
            after={**_snapshot(new), "manual_id": new.id},
        )
        db.commit()
        return new, True
    for step in list(manual.steps):
        db.delete(step)
    db.flush()
    _add_steps(db, manual, steps)
    db.refresh(manual)
    audit.record(
        db=db,
        admin=admin,
        action="manual.update",
        target=f"manual:{manual.id}",
        before=before,
        after=_snapshot(manual),
    )
    db.commit()
    return manual, False


def delete_manual(*, db: Session, manual_id: int, admin: models.Admin | None) -> str:
    """Delete a manual nothing uses, or retire one that is used (commits); says which."""
    manual = get_manual(db=db, manual_id=manual_id)
    before = _snapshot(manual)
    uses = manual_uses(db=db, manual_id=manual.id)
    if uses:
        if manual.retired:
            raise ConflictError(f"{manual.name} is retired already")
        manual.retired = True
        audit.record(
            db=db, admin=admin, action="manual.retire", target=f"manual:{manual.id}", before=before
        )
        db.commit()
        return (
            f"{manual.name} is retired: it is no longer served, and kept for its {uses} "
            "demonstration(s), assignment(s) and study task(s)"
        )
    name = manual.name
    for step in list(manual.steps):
        db.delete(step)
    db.flush()
    audit.record(
        db=db, admin=admin, action="manual.delete", target=f"manual:{manual.id}", before=before
    )
    db.delete(manual)
    db.commit()
    return f"{name} deleted"
