"""Admin accounts (Argon2 password hashes) and the dashboard's progress view."""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server import models, schemas
from server.config import Settings
from server.security import hash_password, verify_password
from server.services.sessions import utcnow


def ensure_first_admin(*, db: Session, settings: Settings) -> models.Admin:
    """The admin named in the settings, created with its password if missing. Commits."""
    admin = db.scalar(
        select(models.Admin).where(models.Admin.username == settings.first_admin_username)
    )
    if admin is None:
        admin = models.Admin(
            username=settings.first_admin_username,
            password_hash=hash_password(settings.first_admin_password.get_secret_value()),
        )
        db.add(admin)
        db.commit()
    return admin


def authenticate(*, db: Session, username: str, password: str) -> models.Admin | None:
    admin = db.scalar(select(models.Admin).where(models.Admin.username == username))
    if admin is None or not admin.active or not verify_password(password, admin.password_hash):
        return None
    return admin


def progress(*, db: Session) -> list[schemas.TaskProgress]:
    """Per (part, instruction): crowd demonstrations and open assignments."""
    demos = dict(
        db.execute(
            select(models.CrowdDemonstration.step_id, func.count()).group_by(
                models.CrowdDemonstration.step_id
            )
        ).all()
    )
    pending = dict(
        db.execute(
            select(models.Assignment.step_id, func.count())
            .where(models.Assignment.status == "open", models.Assignment.expires_at > utcnow())
            .group_by(models.Assignment.step_id)
        ).all()
    )
    rows = db.execute(
        select(models.ManualStep, models.Manual, models.Object, models.Part)
        .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
        .join(models.Object, models.Manual.object_id == models.Object.id)
        .join(models.Part, models.ManualStep.part_id == models.Part.id)
        .order_by(models.Object.position, models.Manual.position, models.ManualStep.position)
    ).all()
    return [
        schemas.TaskProgress(
            object=o.name,
            manual=m.name,
            step=s.position,
            part=p.name,
            fold=o.fold_id,
            crowd_demonstrations=demos.get(s.id, 0),
            open_assignments=pending.get(s.id, 0),
        )
        for s, m, o, p in rows
    ]
