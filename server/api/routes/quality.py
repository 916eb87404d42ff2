from fastapi import APIRouter

from server import schemas
from server.api.deps import (
    AdminUser,
    BlobsDep,
    OwnerUser,
    QualityCacheDep,
    RowId,
    SessionDep,
    SettingsDep,
)
from server.services import quality

router = APIRouter(prefix="/admin", tags=["quality"])


@router.get("/quality/tasks")
def read_tasks_quality(
    db: SessionDep, cache: QualityCacheDep, _admin: AdminUser
) -> schemas.TasksQualityPublic:
    """Per (part, instruction): accepted demonstrations, consensus, median DTW-MT to it."""
    data = quality.tasks_quality(db=db, cache=cache)
    return schemas.TasksQualityPublic(data=data, count=len(data))


@router.get("/quality/tasks/{step_id}")
def read_task_quality(
    step_id: RowId,
    db: SessionDep,
    blobs: BlobsDep,
    settings: SettingsDep,
    cache: QualityCacheDep,
    _admin: AdminUser,
) -> schemas.TaskQualityDetail:
    """One task: every crowd demonstration with its DTW-MT to the consensus (and to the
    expert on a gold task), the expert demonstrations, the part to draw them on."""
    return quality.task_quality(db=db, blobs=blobs, settings=settings, cache=cache, step_id=step_id)


@router.get("/quality/workers")
def read_workers_quality(
    db: SessionDep, cache: QualityCacheDep, _admin: AdminUser
) -> schemas.WorkersQualityPublic:
    """Per worker: demonstrations, median DTW-MT to consensus, unchanged seeds, time."""
    data = quality.workers_quality(db=db, cache=cache)
    return schemas.WorkersQualityPublic(data=data, count=len(data))


@router.post("/demonstrations/{demonstration_id}/review")
def review_demonstration(
    demonstration_id: RowId, body: schemas.ReviewIn, db: SessionDep, owner: OwnerUser
) -> schemas.ReviewedPublic:
    """Accept or reject a crowd demonstration (a rejection needs a reason); rejected ones
    stay, left out of training, consensus and export unless asked for."""
    return quality.review_demonstration(
        db=db, demonstration_id=demonstration_id, body=body, admin=owner
    )


@router.post("/workers/{worker_id}/review")
def review_worker(
    worker_id: RowId, body: schemas.ReviewIn, db: SessionDep, owner: OwnerUser
) -> schemas.ReviewedPublic:
    """Accept or reject all of a worker's crowd demonstrations."""
    return quality.review_worker(db=db, worker_id=worker_id, body=body, admin=owner)


@router.put("/workers/{worker_id}/flag")
def flag_worker(
    worker_id: RowId, body: schemas.FlagIn, db: SessionDep, owner: OwnerUser
) -> schemas.Message:
    worker = quality.flag_worker(db=db, worker_id=worker_id, body=body, admin=owner)
    return schemas.Message(
        message=f"{worker.public_name} {'flagged' if worker.flagged else 'no longer flagged'}"
    )
