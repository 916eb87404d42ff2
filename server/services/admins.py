"""Admin accounts (roles, Argon2 password hashes) and the dashboard's progress view."""

from __future__ import annotations

import re
import secrets
from dataclasses import dataclass
from typing import get_args

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server import models, schemas
from server.config import MIN_PASSWORD_LENGTH, Settings
from server.errors import ConflictError, FieldError, InvalidInputError, NotFoundError
from server.security import hash_password, verify_password
from server.services import audit
from server.services.rows import get_row
from server.services.sessions import utcnow

ROLES: tuple[str, ...] = get_args(schemas.AdminRole)
USERNAME = re.compile(r"^[A-Za-z0-9_.@\-]{1,100}$")


def _check_password(password: str) -> None:
    if len(password) < MIN_PASSWORD_LENGTH:
        raise InvalidInputError(
            [
                FieldError(
                    ("password",),
                    f"must be at least {MIN_PASSWORD_LENGTH} characters (got {len(password)})",
                )
            ]
        )


def get_admin_by_name(*, db: Session, username: str) -> models.Admin:
    admin = db.scalar(select(models.Admin).where(models.Admin.username == username))
    if admin is None:
        raise NotFoundError(f"no admin named {username!r}")
    return admin


def create_admin(
    *,
    db: Session,
    username: str,
    password: str,
    role: str = "owner",
    actor: models.Admin | None = None,
) -> models.Admin:
    """A new active account (commits); the name must be free, the password long enough."""
    errors = []
    if not USERNAME.match(username):
        errors.append(FieldError(("username",), "1-100 letters, digits, '_', '.', '@' or '-'"))
    if role not in ROLES:
        errors.append(FieldError(("role",), f"must be one of {', '.join(ROLES)}"))
    if errors:
        raise InvalidInputError(errors)
    _check_password(password)
    if db.scalar(select(models.Admin.id).where(models.Admin.username == username)) is not None:
        raise ConflictError(f"an admin named {username!r} exists already")
    admin = models.Admin(username=username, password_hash=hash_password(password), role=role)
    db.add(admin)
    db.flush()
    audit.record(
        db=db,
        admin=actor,
        action="admin.create",
        target=f"admin:{admin.id}",
        after={"username": username, "role": role},
    )
    db.commit()
    return admin


def set_password(
    *, db: Session, username: str, password: str, actor: models.Admin | None = None
) -> models.Admin:
    """Replace an account's password (commits); the old one stops working at once."""
    admin = get_admin_by_name(db=db, username=username)
    _check_password(password)
    admin.password_hash = hash_password(password)
    audit.record(db=db, admin=actor, action="admin.set_password", target=f"admin:{admin.id}")
    db.commit()
    return admin


def invite_admin(
    *,
    db: Session,
    username: str,
    role: str,
    password: str | None,
    actor: models.Admin | None,
) -> tuple[models.Admin, str | None]:
    """A new account from an owner's page (commits): with ``password``, or a random one
    returned (to be handed over once: it is never shown again)."""
    made = None if password is not None else secrets.token_urlsafe(15)
    admin = create_admin(
        db=db, username=username, password=password or made or "", role=role, actor=actor
    )
    return admin, made


def update_admin(
    *,
    db: Session,
    admin_id: int,
    role: str | None,
    active: bool | None,
    actor: models.Admin,
) -> models.Admin:
    """Re-role or disable/enable an account (commits). An owner cannot demote or disable
    themselves, and the last active owner stays an active owner."""
    admin = get_row(db, models.Admin, admin_id, "admin")
    if role is not None and role not in ROLES:
        raise InvalidInputError(
            [FieldError(("body", "role"), f"must be one of {', '.join(ROLES)}")]
        )
    new_role = admin.role if role is None else role
    new_active = admin.active if active is None else active
    if admin.id == actor.id and (new_role != admin.role or not new_active):
        raise ConflictError("you cannot demote or disable your own account; ask another owner")
    if admin.role == "owner" and admin.active and (new_role != "owner" or not new_active):
        owners = db.scalar(
            select(func.count())
            .select_from(models.Admin)
            .where(models.Admin.role == "owner", models.Admin.active.is_(True))
        )
        if (owners or 0) <= 1:
            raise ConflictError(f"{admin.username} is the last active owner; make another first")
    before = {"role": admin.role, "active": admin.active}
    admin.role, admin.active = new_role, new_active
    audit.record(
        db=db,
        admin=actor,
        action="admin.update",
        target=f"admin:{admin.id}",
        before=before,
        after={"role": new_role, "active": new_active},
    )
    db.commit()
    return admin


def list_admins(*, db: Session) -> list[models.Admin]:
    return list(db.scalars(select(models.Admin).order_by(models.Admin.id)))


@dataclass(frozen=True)
class FirstAdmin:
    """The first admin after start-up; ``new_password`` is set only when it was just
    created with a random password (to be shown once, then never again)."""

    admin: models.Admin
    created: bool
    new_password: str | None


def ensure_first_admin(*, db: Session, settings: Settings) -> FirstAdmin:
    """The admin named in the settings, created if missing (commits).

    ``first_admin_password`` applies only at creation; without one the password is
    random. An existing account is never changed: ``robobarista admin set-password``
    changes a password.
    """
    username = settings.first_admin_username
    admin = db.scalar(select(models.Admin).where(models.Admin.username == username))
    if admin is not None:
        return FirstAdmin(admin, created=False, new_password=None)
    given = settings.first_admin_password
    password = given.get_secret_value() if given is not None else secrets.token_urlsafe(15)
    admin = create_admin(db=db, username=username, password=password, role="owner")
    return FirstAdmin(admin, created=True, new_password=None if given is not None else password)


def authenticate(*, db: Session, username: str, password: str) -> models.Admin | None:
    """The active admin with these credentials, else None. The password is verified
    (Argon2) whether or not the account exists, so both answers take the same time."""
    admin = db.scalar(select(models.Admin).where(models.Admin.username == username))
    matches = verify_password(password, admin.password_hash if admin is not None else None)
    if admin is None or not admin.active or not matches:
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
            .where(models.Assignment.status == "open", models.Assignment.reserved_until > utcnow())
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
