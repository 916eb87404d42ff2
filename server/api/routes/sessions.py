from fastapi import APIRouter, status

from server import models, schemas
from server.api.deps import CurrentWorker, RowId, SessionDep, SettingsDep
from server.security import make_worker_token
from server.services import sessions as service

router = APIRouter(prefix="/sessions", tags=["sessions"])


def _public(session: models.WorkSession) -> schemas.SessionPublic:
    items = [
        schemas.AssignmentSummary.model_validate(a, from_attributes=True)
        for a in session.assignments
    ]
    return schemas.SessionPublic.model_validate(
        {
            "id": session.id,
            "marketplace": session.marketplace,
            "status": session.status,
            "assignments": items,
            "remaining": sum(1 for a in items if a.status != "submitted"),
        }
    )


@router.post("", status_code=status.HTTP_200_OK)
def enter(body: schemas.EntryCreate, db: SessionDep, settings: SettingsDep) -> schemas.EntryPublic:
    """Open (or resume) a session from a marketplace's entry link.

    MTurk preview (``assignmentId=ASSIGNMENT_ID_NOT_AVAILABLE``) stores nothing.
    """
    if isinstance(body, schemas.MTurkEntryCreate):
        if body.assignment_id == service.MTURK_PREVIEW:
            return schemas.EntryPublic(
                mode="preview", message="preview: accept the HIT to start the tutorial"
            )
        entry = service.mturk_entry(
            settings=settings,
            worker_id=body.worker_id,
            assignment_id=body.assignment_id,
            hit_id=body.hit_id,
            turk_submit_to=body.turk_submit_to,
        )
    elif isinstance(body, schemas.ProlificEntryCreate):
        entry = service.prolific_entry(
            pid=body.prolific_pid, study_id=body.study_id, session_id=body.session_id
        )
    else:
        entry = service.invite_entry(
            settings=settings, invite=body.invite, participant=body.participant
        )
    session = service.start_session(db=db, settings=settings, entry=entry)
    return schemas.EntryPublic(
        mode="session",
        token=make_worker_token(settings=settings, worker_id=session.worker_id),
        session=_public(session),
        message="the tutorial comes first" if session.assignments[0].kind == "tutorial" else "",
    )


@router.get("/{session_id}")
def read_session(session_id: RowId, db: SessionDep, worker: CurrentWorker) -> schemas.SessionPublic:
    return _public(service.get_session(db=db, worker_id=worker.id, session_id=session_id))


@router.post("/{session_id}/complete")
def complete(
    session_id: RowId, db: SessionDep, settings: SettingsDep, worker: CurrentWorker
) -> schemas.CompletionPublic:
    """Finish a session whose assignments are all submitted; the marketplace's code."""
    done = service.complete_session(
        db=db, settings=settings, worker_id=worker.id, session_id=session_id
    )
    form = (
        schemas.SubmitForm(action=done.submit_action, fields=done.submit_fields)
        if done.submit_action
        else None
    )
    return schemas.CompletionPublic(
        completion_code=done.code, redirect_url=done.redirect_url, submit_form=form
    )
