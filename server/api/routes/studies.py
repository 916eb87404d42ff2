from fastapi import APIRouter, status

from server import schemas
from server.api.deps import OwnerUser, RowId, SessionDep, SettingsDep
from server.services import studies, study_progress

router = APIRouter(prefix="/admin/studies", tags=["studies"])


@router.get("")
def read_studies(db: SessionDep, settings: SettingsDep, _owner: OwnerUser) -> schemas.StudiesPublic:
    """Every study, newest first: status, tasks, demonstrations against target, sessions."""
    data = study_progress.list_studies(db=db, settings=settings)
    return schemas.StudiesPublic(data=data, count=len(data))


@router.post("", status_code=status.HTTP_201_CREATED)
def create_study(
    body: schemas.StudyCreate, db: SessionDep, settings: SettingsDep, owner: OwnerUser
) -> schemas.StudyDetail:
    """A study: its tasks (manual steps) and targets, session size, tutorial task."""
    study = studies.create_study(db=db, body=body, admin=owner)
    return study_progress.study_detail(db=db, settings=settings, study_id=study.id)


@router.get("/{study_id}")
def read_study(
    study_id: RowId, db: SessionDep, settings: SettingsDep, _owner: OwnerUser
) -> schemas.StudyDetail:
    """A study with its tasks' progress and its entry links."""
    return study_progress.study_detail(db=db, settings=settings, study_id=study_id)


@router.patch("/{study_id}")
def update_study(
    study_id: RowId,
    body: schemas.StudyUpdate,
    db: SessionDep,
    settings: SettingsDep,
    owner: OwnerUser,
) -> schemas.StudyDetail:
    """Change the fields given: title, tasks and targets, session size, tutorial, code."""
    studies.update_study(db=db, study_id=study_id, body=body, admin=owner)
    return study_progress.study_detail(db=db, settings=settings, study_id=study_id)


@router.put("/{study_id}/status")
def set_study_status(
    study_id: RowId,
    body: schemas.StudyStatusChange,
    db: SessionDep,
    settings: SettingsDep,
    owner: OwnerUser,
) -> schemas.StudyDetail:
    """Pause (its links open no new session; open sessions go on) or resume a study."""
    studies.set_status(db=db, study_id=study_id, status=body.status, admin=owner)
    return study_progress.study_detail(db=db, settings=settings, study_id=study_id)


@router.get("/{study_id}/progress")
def read_study_progress(
    study_id: RowId, db: SessionDep, settings: SettingsDep, _owner: OwnerUser
) -> schemas.StudyProgress:
    """Demonstrations per task against target, per fold and per day; sessions started and
    completed; the median time per assignment."""
    return study_progress.study_progress(db=db, settings=settings, study_id=study_id)


@router.post("/{study_id}/links", status_code=status.HTTP_201_CREATED)
def create_study_link(
    study_id: RowId,
    body: schemas.StudyLinkCreate,
    db: SessionDep,
    settings: SettingsDep,
    owner: OwnerUser,
) -> schemas.StudyLinkPublic:
    """An entry link: plain invite, MTurk ExternalQuestion URL or Prolific URL."""
    link = studies.create_link(db=db, settings=settings, study_id=study_id, body=body, admin=owner)
    return study_progress.link_public(db=db, settings=settings, link=link)


@router.delete("/{study_id}/links/{link_id}")
def revoke_study_link(
    study_id: RowId, link_id: RowId, db: SessionDep, settings: SettingsDep, owner: OwnerUser
) -> schemas.StudyLinkPublic:
    """Revoke a link: it opens no new session (it stays listed, revoked)."""
    link = studies.revoke_link(db=db, study_id=study_id, link_id=link_id, admin=owner)
    return study_progress.link_public(db=db, settings=settings, link=link)
