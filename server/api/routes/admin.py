from typing import Annotated

from fastapi import APIRouter, Query, status

from server import schemas
from server.api.deps import AdminUser, OwnerUser, RowId, SessionDep, SettingsDep
from server.services import admins, audit, reports, studies

router = APIRouter(prefix="/admin", tags=["admin"])


@router.post("/invites", status_code=status.HTTP_201_CREATED)
def create_invite(
    body: schemas.InviteCreate, db: SessionDep, settings: SettingsDep, owner: OwnerUser
) -> schemas.InvitePublic:
    """An invite link's code: plain (anyone with the link) or personal (``participant``:
    the code names them, so nobody else can enter as them). Every code expires."""
    issued = studies.create_invite(
        db=db,
        settings=settings,
        actor=owner,
        study=body.study,
        participant=body.participant,
        expires_in_days=body.expires_in_days,
    )
    return schemas.InvitePublic(
        code=issued.code,
        link=issued.link,
        study=issued.study,
        participant=issued.participant,
        expires_at=issued.expires_at,
    )


@router.get("/me")
def read_me(admin: AdminUser) -> schemas.AdminPublic:
    """The logged-in admin: name and role (the dashboard shows what the role allows)."""
    return schemas.AdminPublic.model_validate(admin, from_attributes=True)


@router.get("/progress")
def read_progress(db: SessionDep, _admin: AdminUser) -> schemas.ProgressPublic:
    """Per (part, instruction): crowd demonstrations and open assignments."""
    data = admins.progress(db=db)
    return schemas.ProgressPublic(data=data, count=len(data))


@router.get("/admins")
def read_admins(db: SessionDep, _owner: OwnerUser) -> schemas.AdminsPublic:
    data = [
        schemas.AdminPublic.model_validate(a, from_attributes=True)
        for a in admins.list_admins(db=db)
    ]
    return schemas.AdminsPublic(data=data, count=len(data))


@router.post("/admins", status_code=status.HTTP_201_CREATED)
def invite_admin(
    body: schemas.AdminCreate, db: SessionDep, owner: OwnerUser
) -> schemas.AdminCreated:
    """A new admin account; without a password, a random one is made and shown once."""
    admin, password = admins.invite_admin(
        db=db, username=body.username, role=body.role, password=body.password, actor=owner
    )
    return schemas.AdminCreated(
        admin=schemas.AdminPublic.model_validate(admin, from_attributes=True), password=password
    )


@router.patch("/admins/{admin_id}")
def update_admin(
    admin_id: RowId, body: schemas.AdminUpdate, db: SessionDep, owner: OwnerUser
) -> schemas.AdminPublic:
    """Re-role, disable or enable an account (not your own; the last owner stays)."""
    admin = admins.update_admin(
        db=db, admin_id=admin_id, role=body.role, active=body.active, actor=owner
    )
    return schemas.AdminPublic.model_validate(admin, from_attributes=True)


@router.get("/audit")
def read_audit(
    db: SessionDep,
    _owner: OwnerUser,
    action: Annotated[str | None, Query(max_length=100, pattern=r"^[a-z_]+(\.[a-z_]*)*$")] = None,
    skip: Annotated[int, Query(ge=0, le=10_000_000)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> schemas.AuditPublic:
    """Every write, newest first; ``action`` is exact (``admin.create``) or a prefix
    ending in a dot (``admin.``)."""
    rows, count = audit.list_entries(db=db, action=action, skip=skip, limit=limit)
    data = [schemas.AuditEntryPublic.model_validate(r, from_attributes=True) for r in rows]
    return schemas.AuditPublic(data=data, count=count)


@router.get("/reports")
def read_reports(
    db: SessionDep,
    _admin: AdminUser,
    kind: schemas.TaskReportKind | None = None,
    skip: Annotated[int, Query(ge=0, le=10_000_000)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> schemas.TaskReportsPublic:
    """Workers' skips and problem reports, newest first (``kind`` to choose one)."""
    data, count = reports.list_reports(db=db, kind=kind, skip=skip, limit=limit)
    return schemas.TaskReportsPublic(data=data, count=count)
