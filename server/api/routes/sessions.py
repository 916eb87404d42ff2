from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request, Response, status

from server import models, schemas
from server.api.cookies import WORKER_COOKIE, set_session_cookie
from server.api.deps import Credentials, CurrentWorker, RowId, SessionDep, SettingsDep
from server.api.responses import no_store
from server.ratelimit import client_address, enforce
from server.security import (
    browser_fingerprint,
    csrf_token,
    make_worker_token,
    new_browser_id,
    read_worker_token,
)
from server.services import sessions as service

router = APIRouter(prefix="/sessions", tags=["sessions"])


def _public(session: models.WorkSession) -> schemas.SessionPublic:
    items = [
        schemas.AssignmentSummary.model_validate(a, from_attributes=True)
        for a in session.assignments
    ]
    terms = service.session_terms(session)
    return schemas.SessionPublic.model_validate(
        {
            "id": session.id,
            "marketplace": session.marketplace,
            "status": session.status,
            "assignments": items,
            "remaining": sum(1 for a in items if a.status == "open"),
            "demonstrations_needed": terms.needed,
            "skips_left": terms.skips_left,
        }
    )


@router.post("", status_code=status.HTTP_200_OK, dependencies=[Depends(no_store)])
def enter(
    body: schemas.EntryCreate,
    request: Request,
    response: Response,
    db: SessionDep,
    settings: SettingsDep,
    creds: Credentials,
    bearer: Annotated[bool, Query(description="also return a bearer token")] = False,
) -> schemas.EntryPublic:
    """Open (or resume) a session from a marketplace's entry link.

    The answer sets the session cookie (HttpOnly, Secure; partitioned for MTurk's
    cross-site frame). The same marketplace ids from a browser without that cookie
    open a separate session of their own. MTurk preview
    (``assignmentId=ASSIGNMENT_ID_NOT_AVAILABLE``) stores nothing. New sessions per
    client address and hour are limited (429).
    """
    if isinstance(body, schemas.MTurkEntryCreate) and body.assignment_id == service.MTURK_PREVIEW:
        return schemas.EntryPublic(
            mode="preview", message="preview: accept the HIT to start the tutorial"
        )
    # The browser id travels in the cookie (or, for a client without cookies, in the
    # bearer token it was given): the same ids from elsewhere are another worker.
    held = creds.credentials if creds is not None else request.cookies.get(WORKER_COOKIE)
    credential = read_worker_token(settings=settings, token=held) if held else None
    browser_id = credential.browser if credential and credential.browser else new_browser_id()
    browser = browser_fingerprint(browser_id)
    if isinstance(body, schemas.MTurkEntryCreate):
        entry = service.mturk_entry(
            settings=settings,
            worker_id=body.worker_id,
            assignment_id=body.assignment_id,
            hit_id=body.hit_id,
            turk_submit_to=body.turk_submit_to,
            browser=browser,
            link=body.link,
        )
    elif isinstance(body, schemas.ProlificEntryCreate):
        entry = service.prolific_entry(
            pid=body.prolific_pid,
            study_id=body.study_id,
            session_id=body.session_id,
            browser=browser,
            link=body.link,
        )
    else:
        entry = service.invite_entry(
            settings=settings, invite=body.invite, browser=browser, now=service.utcnow()
        )

    def admit() -> None:
        if settings.new_sessions_per_address_per_hour:
            enforce(
                request,
                scope="new sessions",
                key=client_address(request),
                limit=f"{settings.new_sessions_per_address_per_hour}/hour",
            )

    session = service.start_session(db=db, settings=settings, entry=entry, admit=admit)
    token = make_worker_token(settings=settings, worker_id=session.worker_id, browser=browser_id)
    set_session_cookie(
        response,
        name=WORKER_COOKIE,
        value=token,
        max_age_s=settings.worker_token_max_age_s,
        cross_site=entry.marketplace == "mturk",
    )
    return schemas.EntryPublic(
        mode="session",
        token=token if bearer else None,
        csrf_token=csrf_token(settings=settings, session_id=browser_id),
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
