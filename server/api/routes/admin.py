from fastapi import APIRouter, HTTPException, status

from server import schemas
from server.api.deps import AdminUser, SessionDep, SettingsDep
from server.security import make_admin_token
from server.services import admins

router = APIRouter(prefix="/admin", tags=["admin"])


@router.post("/login")
def login(body: schemas.AdminLogin, db: SessionDep, settings: SettingsDep) -> schemas.Token:
    admin = admins.authenticate(db=db, username=body.username, password=body.password)
    if admin is None:
        raise HTTPException(status_code=status.HTTP_401_UNAUTHORIZED, detail="wrong credentials")
    return schemas.Token(access_token=make_admin_token(settings=settings, admin_id=admin.id))


@router.get("/progress")
def read_progress(db: SessionDep, _admin: AdminUser) -> schemas.ProgressPublic:
    """Per (part, instruction): crowd demonstrations and open assignments."""
    data = admins.progress(db=db)
    return schemas.ProgressPublic(data=data, count=len(data))
