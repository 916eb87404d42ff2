import datetime as dt
import io
import tempfile
import zipfile
from pathlib import Path
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response

from robobarista_core.dataset.format import write_dataset
from server import schemas
from server.api.deps import BlobsDep, OwnerUser, SessionDep
from server.services import audit, catalog
from server.services.datasets import export_dataset

router = APIRouter(prefix="/admin/export", tags=["export"])

ObjectName = Annotated[str, Query(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.\-]+$")]


@router.get("/demonstrations")
def export_demonstrations(
    db: SessionDep,
    owner: OwnerUser,
    source: Literal["crowd", "expert"] = "crowd",
    fold: Annotated[int | None, Query(ge=1, le=1000)] = None,
    object: ObjectName | None = None,
    since: dt.datetime | None = None,
    until: dt.datetime | None = None,
    include_rejected: bool = False,
    study: Annotated[int | None, Query(ge=1, le=2_147_483_647, description="a study's id")] = None,
    skip: Annotated[int, Query(ge=0, le=10_000_000)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> schemas.DemonstrationsPublic:
    """Demonstrations as JSON (part frame), oldest first; filter by fold, object, date,
    study (its sessions' crowd demonstrations, its tasks' expert ones); each with its
    instruction, seed and study. Rejected ones only with
    ``include_rejected=true``."""
    data, count = catalog.list_demonstrations(
        db=db,
        source=source,
        fold=fold,
        object_name=object,
        since=since,
        until=until,
        include_rejected=include_rejected,
        study_id=study,
        skip=skip,
        limit=limit,
    )
    filters = {"source": source, "fold": fold, "object": object, "study": study}
    audit.record_now(
        db=db,
        admin=owner,
        action="export.demonstrations",
        target="demonstrations",
        after={**filters, "include_rejected": include_rejected, "skip": skip, "rows": len(data)},
    )
    return schemas.DemonstrationsPublic(data=data, count=count)


@router.get(
    "/robobarista.zip",
    response_class=Response,
    responses={
        200: {
            "content": {"application/zip": {}},
            "description": "the whole dataset in the Robobarista folder format",
        }
    },
)
def export_zip(
    db: SessionDep,
    blobs: BlobsDep,
    owner: OwnerUser,
    fold: Annotated[int | None, Query(ge=1, le=1000)] = None,
    include_rejected: bool = False,
    study: Annotated[int | None, Query(ge=1, le=2_147_483_647, description="a study's id")] = None,
) -> Response:
    """The dataset in the Robobarista folder format (expert demonstrations under
    ``objNNN/expert/``); one fold's objects with ``fold``; rejected crowd demonstrations
    only with ``include_rejected=true``; with ``study`` the objects of its tasks, the crowd
    demonstrations of its sessions, the expert ones of its tasks; objects without parts
    are left out."""
    dataset = export_dataset(
        db=db, blobs=blobs, include_rejected=include_rejected, fold=fold, study_id=study
    )
    buffer = io.BytesIO()
    with tempfile.TemporaryDirectory(prefix="robobarista-export-") as tmp:
        root = write_dataset(dataset, Path(tmp) / "robobarista")
        with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(p for p in root.rglob("*") if p.is_file()):
                info = zipfile.ZipInfo(
                    f"robobarista/{path.relative_to(root)}", (1980, 1, 1, 0, 0, 0)
                )
                info.compress_type = zipfile.ZIP_DEFLATED
                archive.writestr(info, path.read_bytes())
    audit.record_now(
        db=db,
        admin=owner,
        action="export.zip",
        target="dataset",
        after={
            "fold": fold,
            "study": study,
            "include_rejected": include_rejected,
            "objects": len(dataset.objects),
        },
    )
    return Response(
        content=buffer.getvalue(),
        media_type="application/zip",
        headers={"Content-Disposition": 'attachment; filename="robobarista.zip"'},
    )
