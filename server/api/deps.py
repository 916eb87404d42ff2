"""Shared dependencies: one DB session per request, the settings, the caller."""

from __future__ import annotations

from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from server import models
from server.api.cookies import WORKER_COOKIE, require_csrf
from server.blobstore import BlobStore
from server.config import Settings
from server.security import AdminCredential, read_admin_token, read_worker_token
from server.services.quality import QualityCache

bearer = HTTPBearer(auto_error=False, description="a worker or admin token")


# Async where nothing blocks: FastAPI runs a sync dependency on a worker thread, a hop
# that costs more than these do.
async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_blobs(request: Request) -> BlobStore:
    return request.app.state.blobs


async def get_quality_cache(request: Request) -> QualityCache:
    return request.app.state.quality_cache


async def get_db(request: Request) -> AsyncIterator[Session]:
    """One session per request, closed (its connection back in the pool) on the event loop.

    Async on purpose: a sync generator's clean-up would need a free worker thread, and
    under load every worker thread can be waiting for a pooled connection that only
    that clean-up gives back — a deadlock. Closing is quick (a rollback at most).
    """
    session: Session = request.app.state.session_factory()
    try:
        yield session
    finally:
        session.close()


#: A row id in a path: a positive 32-bit integer (larger ones would overflow the database).
RowId = Annotated[int, Path(ge=1, le=2_147_483_647)]

SettingsDep = Annotated[Settings, Depends(get_settings)]
SessionDep = Annotated[Session, Depends(get_db)]
BlobsDep = Annotated[BlobStore, Depends(get_blobs)]
QualityCacheDep = Annotated[QualityCache, Depends(get_quality_cache)]
Credentials = Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]


def _unauthorized(message: str) -> HTTPException:
    return HTTPException(
        status_code=status.HTTP_401_UNAUTHORIZED,
        detail=message,
        headers={"WWW-Authenticate": "Bearer"},
    )


def get_current_worker(
    request: Request, db: SessionDep, settings: SettingsDep, creds: Credentials
) -> models.Worker:
    """The worker of the bearer token, else of the session cookie (whose state-changing
    requests must carry the CSRF token, see ``server.api.cookies``)."""
    token = creds.credentials if creds is not None else request.cookies.get(WORKER_COOKIE)
    if token is None:
        raise _unauthorized(
            "missing worker token (the session cookie, or Authorization: Bearer <token>); "
            "open the entry link"
        )
    credential = read_worker_token(settings=settings, token=token)
    worker = None if credential is None else db.get(models.Worker, credential.worker_id)
    if worker is None or credential is None:
        raise _unauthorized("invalid or expired worker token; open the entry link again")
    if creds is None:
        require_csrf(request, settings=settings, session_id=credential.browser)
    return worker


@dataclass(frozen=True)
class SignedIn:
    """An active admin and the credential of the token the request carried."""

    admin: models.Admin
    credential: AdminCredential


#: Why a token that reads as an admin's is refused: its version is not the account's.
REVOKED = "admins only: this token was revoked (signed out, or a new password); sign in again"


def signed_in_of_token(*, db: Session, settings: Settings, token: str) -> SignedIn | str:
    """The active admin of a genuine, unexpired, unrevoked bearer token (its version is
    the account's ``token_version``), else why not. The one check of an admin token: the
    routes' (``get_signed_in``) and the body limit's, which decides before the body is
    read (``server.api.bodies``)."""
    credential = read_admin_token(settings=settings, token=token)
    admin = None if credential is None else db.get(models.Admin, credential.admin_id)
    if admin is None or credential is None or not admin.active:
        return "admins only"
    if credential.version != admin.token_version:
        return REVOKED
    return SignedIn(admin, credential)


def admin_of_token(*, db: Session, settings: Settings, token: str) -> models.Admin | None:
    """The admin of a token that :func:`signed_in_of_token` accepts, else None."""
    signed_in = signed_in_of_token(db=db, settings=settings, token=token)
    return signed_in.admin if isinstance(signed_in, SignedIn) else None


def get_signed_in(db: SessionDep, settings: SettingsDep, creds: Credentials) -> SignedIn:
    """The signed-in admin of the request's bearer token, else 401 (none) or 403."""
    if creds is None:
        raise _unauthorized("missing admin token (Authorization: Bearer <token>)")
    signed_in = signed_in_of_token(db=db, settings=settings, token=creds.credentials)
    if isinstance(signed_in, str):
        raise HTTPException(status_code=status.HTTP_403_FORBIDDEN, detail=signed_in)
    return signed_in


def get_admin(signed_in: Annotated[SignedIn, Depends(get_signed_in)]) -> models.Admin:
    return signed_in.admin


def get_owner(admin: Annotated[models.Admin, Depends(get_admin)]) -> models.Admin:
    if admin.role != "owner":
        raise HTTPException(status_code=status.HTTP_403_FORBIDDEN, detail="owners only")
    return admin


CurrentWorker = Annotated[models.Worker, Depends(get_current_worker)]
#: The signed-in admin and its token's credential (refresh, sign-out).
SignedInAdmin = Annotated[SignedIn, Depends(get_signed_in)]
#: Any active admin (owner or labeller).
AdminUser = Annotated[models.Admin, Depends(get_admin)]
#: An active admin with the owner role (studies, exports, accounts, reviews, models).
OwnerUser = Annotated[models.Admin, Depends(get_owner)]
