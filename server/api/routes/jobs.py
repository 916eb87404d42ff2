from typing import Annotated

from fastapi import APIRouter, Query, Response, status
from sqlalchemy.orm import Session

from server import models, schemas
from server.api.deps import AdminUser, OwnerUser, RowId, SessionDep, SettingsDep
from server.services import jobs, retraining

router = APIRouter(prefix="/admin/jobs", tags=["jobs"])


def _publics(db: Session, rows: list[models.Job]) -> list[schemas.JobPublic]:
    skipped = jobs.skipped_rows(db=db, jobs=rows)
    return [
        schemas.JobPublic.model_validate(
            {
                **{c: getattr(job, c) for c in schemas.JobPublic.model_fields if c != "skipped"},
                "skipped": skipped[job.id],
            }
        )
        for job in rows
    ]


def _public(db: Session, job: models.Job) -> schemas.JobPublic:
    return _publics(db, [job])[0]


@router.get("")
def read_jobs(
    db: SessionDep,
    _admin: AdminUser,
    status: schemas.JobStatus | None = None,
    kind: Annotated[str | None, Query(max_length=40, pattern=r"^[a-z_.\-]+$")] = None,
    skip: Annotated[int, Query(ge=0, le=10_000_000)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> schemas.JobsPublic:
    """Background jobs, newest first, with their progress (phase, fold, epoch, %)."""
    rows, count = jobs.list_jobs(db=db, status=status, kind=kind, skip=skip, limit=limit)
    return schemas.JobsPublic(data=_publics(db, rows), count=count)


@router.get("/{job_id}")
def read_job(job_id: RowId, db: SessionDep, _admin: AdminUser) -> schemas.JobPublic:
    return _public(db, jobs.get_job(db=db, job_id=job_id))


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    responses={200: {"model": schemas.JobPublic, "description": "joined the queued retrain"}},
)
def create_job(
    body: schemas.JobCreate,
    db: SessionDep,
    settings: SettingsDep,
    owner: OwnerUser,
    response: Response,
) -> schemas.JobPublic:
    """Enqueue a retrain job (a recipe other than the settings' if given) or an
    evaluation of a stored version; a worker runs it (audited). One retrain runs at a
    time: while one is queued, a retrain request joins it (200, that job; 409 if both
    name different recipes)."""
    if isinstance(body, schemas.RetrainJobCreate):
        enqueued = retraining.enqueue_retrain(
            db=db,
            settings=settings,
            trigger=f"asked by {owner.username}",
            model=body.model,
            preset=body.preset,
            config=body.config,
            admin=owner,
        )
        if enqueued.joined:
            response.status_code = status.HTTP_200_OK
        job = enqueued.job
    else:
        job = retraining.enqueue_evaluation(
            db=db, settings=settings, version_id=body.version, admin=owner
        )
    return _public(db, job)


@router.post("/{job_id}/cancel")
def cancel(job_id: RowId, db: SessionDep, owner: OwnerUser) -> schemas.JobPublic:
    """Stop a job: a queued one now, a running one at its worker's next heartbeat."""
    return _public(db, jobs.cancel_job(db=db, job_id=job_id, admin=owner))


@router.post("/{job_id}/retry", status_code=status.HTTP_201_CREATED)
def retry(job_id: RowId, db: SessionDep, owner: OwnerUser) -> schemas.JobPublic:
    """Run a failed or cancelled job again: the answer is a new queued job with the same
    kind and payload (``retry_of`` names this one), which keeps its error (audited;
    409 for a queued, running or succeeded job)."""
    return _public(db, jobs.retry_job(db=db, job_id=job_id, admin=owner))
