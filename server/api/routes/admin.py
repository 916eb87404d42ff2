from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, status

from server import schemas
from server.api.deps import AdminUser, OwnerUser, RowId, SessionDep, SettingsDep
from server.security import make_admin_token
from server.services import admins, audit

router = APIRouter(prefix="/admin", tags=["admin"])


@router.post("/login")
def login(body: schemas.AdminLogin, db: SessionDep, settings: SettingsDep) -> schemas.Token:
    admin = admins.authenticate(db=db, username=body.username, password=body.password)
    if admin is None:
        raise HTTPException(status_code=status.HTTP_401_UNAUTHORIZED, detail="wrong credentials")
    return schemas.Token(access_token=make_admin_token(settings=settings, admin_id=admin.id))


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
