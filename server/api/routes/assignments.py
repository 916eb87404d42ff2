from typing import Annotated

from fastapi import APIRouter, Query, Response, status

from server import schemas
from server.api.deps import BlobsDep, CurrentWorker, RowId, SessionDep, SettingsDep
from server.api.responses import PLY_RESPONSES, answered_before, ply_response
from server.services import demonstrations, payloads, reports, sessions

router = APIRouter(prefix="/assignments", tags=["assignments"])


@router.get("/{assignment_id}")
def read_assignment(
    assignment_id: RowId,
    db: SessionDep,
    blobs: BlobsDep,
    settings: SettingsDep,
    worker: CurrentWorker,
) -> schemas.AssignmentPayload:
    """The scene link, target part, manual, joint and seeded trajectory of an assignment.

    Loading it renews the task's reservation (``lease_s``)."""
    assignment = payloads.get_assignment(db=db, worker_id=worker.id, assignment_id=assignment_id)
    sessions.renew_lease(db=db, settings=settings, assignment=assignment)
    return payloads.assignment_payload(db=db, blobs=blobs, settings=settings, assignment=assignment)


@router.post("/{assignment_id}/heartbeat")
def heartbeat(
    assignment_id: RowId, db: SessionDep, settings: SettingsDep, worker: CurrentWorker
) -> schemas.LeasePublic:
    """The worker is editing: the task stays reserved for another ``lease_s``. The
    editor calls it while the worker is active; an abandoned task's reservation lapses."""
    assignment = payloads.get_assignment(db=db, worker_id=worker.id, assignment_id=assignment_id)
    sessions.renew_lease(db=db, settings=settings, assignment=assignment)
    return schemas.LeasePublic(
        assignment_id=assignment.id,
        status=assignment.status,  # type: ignore[arg-type]
        reserved_until=sessions.as_utc(assignment.reserved_until),
    )


@router.get(
    "/{assignment_id}/scene.ply",
    response_class=Response,
    responses=PLY_RESPONSES,
)
def read_scene(
    assignment_id: RowId,
    db: SessionDep,
    blobs: BlobsDep,
    settings: SettingsDep,
    worker: CurrentWorker,
    lod: Annotated[int, Query(ge=0, le=10)] = 0,
) -> Response:
    assignment = payloads.get_assignment(db=db, worker_id=worker.id, assignment_id=assignment_id)
    body = payloads.scene_ply_gz(
        blobs=blobs, settings=settings, scene=assignment.step.manual.object.scene, lod=lod
    )
    return ply_response(body)


@router.post(
    "/{assignment_id}/demonstration",
    status_code=status.HTTP_201_CREATED,
    responses={200: {"model": schemas.DemonstrationPublic, "description": "a retry: stored"}},
)
def submit(
    assignment_id: RowId,
    body: schemas.DemonstrationCreate,
    response: Response,
    db: SessionDep,
    blobs: BlobsDep,
    settings: SettingsDep,
    worker: CurrentWorker,
) -> schemas.DemonstrationPublic:
    """Submit the demonstration (part frame). A retry with the same key answers 200.

    The answer's ``warnings`` are the server's checks (stored with the demonstration
    for reviewers, with the ``overridden_warnings`` the editor sent)."""
    done = demonstrations.submit_demonstration(
        db=db,
        blobs=blobs,
        settings=settings,
        worker_id=worker.id,
        assignment_id=assignment_id,
        idempotency_key=body.idempotency_key,
        waypoints=body.waypoints,
        stats=body.stats,
        overridden_warnings=body.overridden_warnings,
    )
    answered_before(response, created=done.created)
    demo = done.demonstration
    return schemas.DemonstrationPublic(
        id=demo.id,
        uuid=demo.uuid,
        assignment_id=assignment_id,
        waypoints=payloads.waypoints_public(demo.waypoints),
        warnings=(demo.checks or {}).get("warnings", []),
    )


def _report(
    kind: schemas.TaskReportKind,
    assignment_id: int,
    body: schemas.TaskReportCreate,
    response: Response,
    db: SessionDep,
    worker: CurrentWorker,
) -> schemas.TaskReportPublic:
    done = reports.report_task(
        db=db,
        worker_id=worker.id,
        assignment_id=assignment_id,
        kind=kind,
        reason=body.reason,
        comment=body.comment,
    )
    answered_before(response, created=done.created)
    r = done.report
    return schemas.TaskReportPublic(
        id=r.id,
        assignment_id=r.assignment_id,
        kind=kind,
        reason=body.reason,
        comment=r.comment,
        created_at=r.created_at,
        assignment_status=r.assignment.status,  # type: ignore[arg-type]
    )


_REPORT_RESPONSES: dict[int | str, dict[str, object]] = {
    200: {"model": schemas.TaskReportPublic, "description": "the same report again: stored"}
}


@router.post(
    "/{assignment_id}/skip", status_code=status.HTTP_201_CREATED, responses=_REPORT_RESPONSES
)
def skip(
    assignment_id: RowId,
    body: schemas.TaskReportCreate,
    response: Response,
    db: SessionDep,
    worker: CurrentWorker,
) -> schemas.TaskReportPublic:
    """Skip the task, saying why: the worker moves on to the next one. Nothing counts
    towards the task's demonstrations; the tutorial cannot be skipped (409)."""
    return _report("skip", assignment_id, body, response, db, worker)


@router.post(
    "/{assignment_id}/problems", status_code=status.HTTP_201_CREATED, responses=_REPORT_RESPONSES
)
def report_problem(
    assignment_id: RowId,
    body: schemas.TaskReportCreate,
    response: Response,
    db: SessionDep,
    worker: CurrentWorker,
) -> schemas.TaskReportPublic:
    """Report a problem with the task (the admins read it); the task stays open."""
    return _report("problem", assignment_id, body, response, db, worker)
