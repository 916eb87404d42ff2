"""Admin accounts (roles, Argon2 password hashes) and the dashboard's progress view."""

from __future__ import annotations

import secrets
import string
from dataclasses import dataclass
from typing import get_args

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server import models, schemas
from server.config import Settings, password_problem
from server.errors import ConflictError, FieldError, InvalidInputError, NotFoundError
from server.security import hash_password, verify_password
from server.services import audit
from server.services.names import name_key, name_problem
from server.services.rows import get_row
from server.services.sessions import utcnow

ROLES: tuple[str, ...] = get_args(schemas.AdminRole)
#: The name ``ensure_first_admin`` gives the first owner unless the settings name one:
#: this and 6 random characters, so that no two installs share a guessable name.
FIRST_OWNER_PREFIX = "owner-"
#: Names attackers try first; ``robobarista admin create`` suggests another.
GUESSABLE_NAMES = frozenset({"admin", "administrator", "root", "owner", "user", "test", "demo"})


def _check_password(password: str, username: str) -> None:
    problem = password_problem(password, username)
    if problem is not None:
        raise InvalidInputError([FieldError(("password",), problem)])


def _find(db: Session, username: str) -> models.Admin | None:
    """The account of ``username``, regardless of case (names are unique so)."""
    key = name_key(username)
    return db.scalar(select(models.Admin).where(models.Admin.username_key == key))


def get_admin_by_name(*, db: Session, username: str) -> models.Admin:
    admin = _find(db, username)
    if admin is None:
        raise NotFoundError(f"no admin named {username!r}")
    return admin


def suggested_owner_name() -> str:
    """A first owner's name that no other install shares: ``owner-`` + 6 random characters."""
    return FIRST_OWNER_PREFIX + "".join(
        secrets.choice(string.ascii_lowercase + string.digits) for _ in range(6)
    )


def create_admin(
    *,
    db: Session,
    username: str,
    password: str,
    role: str = "owner",
    actor: models.Admin | None = None,
) -> models.Admin:
    """A new active account (commits); the name must be valid and free regardless of
    case (``server.services.names``), the password hard to guess."""
    errors = []
    problem = name_problem("admin", username)
    if problem is not None:
        errors.append(FieldError(("username",), problem))
    if role not in ROLES:
        errors.append(FieldError(("role",), f"must be one of {', '.join(ROLES)}"))
    if errors:
        raise InvalidInputError(errors)
    _check_password(password, username)
    taken = _conflict(username)
    if _find(db, username) is not None:
        raise taken
    admin = models.Admin(
        username=username,
        username_key=name_key(username),
        password_hash=hash_password(password),
        role=role,
    )
    db.add(admin)
    try:
        db.flush()
    except IntegrityError:  # created at the same moment by another request
        db.rollback()
        raise taken from None
    audit.record(
        db=db,
        admin=actor,
        action="admin.create",
        target=f"admin:{admin.id}",
        after={"username": username, "role": role},
    )
    db.commit()
    return admin


def _conflict(username: str) -> ConflictError:
    return ConflictError(
        f"an admin named {username!r} exists already (names are compared regardless of case)"
    )


def revoke_tokens(admin: models.Admin) -> None:
    """Every token issued to ``admin`` so far stops working (not committed)."""
    admin.token_version += 1


def sign_out(*, db: Session, admin: models.Admin) -> None:
    """Revoke every token of ``admin`` (commits, audited): sign-out ends the session on
    every device."""
    revoke_tokens(admin)
    audit.record(db=db, admin=admin, action="login.signed_out", target=f"admin:{admin.id}")
    db.commit()


def set_password(
    *, db: Session, username: str, password: str, actor: models.Admin | None = None
) -> models.Admin:
    """Replace an account's password (commits); the old one and every token issued
    before stop working at once."""
    admin = get_admin_by_name(db=db, username=username)
    _check_password(password, admin.username)
    admin.password_hash = hash_password(password)
    revoke_tokens(admin)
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
    if new_active != admin.active:  # disabled: its tokens end; enabled: none comes back
        revoke_tokens(admin)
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
    """The first owner, created if missing (commits).

    With ``first_admin_username`` set: that account, created if missing. Without (the
    default): the oldest owner if any admin exists, else a new owner named
    :func:`suggested_owner_name`. ``first_admin_password`` applies only at creation;
    without one the password is random. An existing account is never changed:
    ``robobarista admin set-password`` changes a password.
    """
    username = settings.first_admin_username
    if username is not None:
        admin = _find(db, username)
    else:
        admin = db.scalar(
            select(models.Admin).order_by(models.Admin.role != "owner", models.Admin.id).limit(1)
        )
    if admin is not None:
        return FirstAdmin(admin, created=False, new_password=None)
    given = settings.first_admin_password
    password = given.get_secret_value() if given is not None else secrets.token_urlsafe(15)
    name = username if username is not None else suggested_owner_name()
    admin = create_admin(db=db, username=name, password=password, role="owner")
    return FirstAdmin(admin, created=True, new_password=None if given is not None else password)


def authenticate(*, db: Session, username: str, password: str) -> models.Admin | None:
    """The active admin with these credentials (the name regardless of case), else None.
    The password is verified (Argon2) whether or not the account exists, so both answers
    take the same time."""
    admin = _find(db, username)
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
