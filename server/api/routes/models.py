from typing import Annotated, Literal

from fastapi import APIRouter, Query, Request, Response

from server import models, schemas
from server.api.deps import AdminUser, BlobsDep, OwnerUser, RowId, SessionDep
from server.errors import NotFoundError
from server.services import registry
from server.services.promotion import PlotName

router = APIRouter(prefix="/admin/models", tags=["models"])


def _public(version: models.ModelVersion) -> schemas.ModelVersionPublic:
    training = {k: v for k, v in version.training.items() if not k.endswith("_ids")}
    return schemas.ModelVersionPublic.model_validate(
        {
            **{c: getattr(version, c) for c in schemas.ModelVersionPublic.model_fields},
            "training": training,
        }
    )


def _detail(version: models.ModelVersion, base: str) -> schemas.ModelVersionDetail:
    """``base``: the URL path of the version (its plots and artefact lie under it)."""
    report = version.report or {}
    return schemas.ModelVersionDetail(
        **_public(version).model_dump(exclude={"training"}),
        training=version.training,
        config=version.config,
        evaluation=version.evaluation,
        report_markdown=report.get("markdown"),
        plots={name: f"{base}/plots/{name}" for name in report.get("plots", {})},
        artifact_url=None if version.artifact_hash is None else f"{base}/artifact.zip",
    )


@router.get("")
def read_versions(
    db: SessionDep,
    _admin: AdminUser,
    status: Literal["candidate", "serving", "retired"] | None = None,
    skip: Annotated[int, Query(ge=0, le=10_000_000)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> schemas.ModelVersionsPublic:
    """The model registry, newest first: status, the guard's decision, metrics."""
    rows, count = registry.list_versions(db=db, status=status, skip=skip, limit=limit)
    return schemas.ModelVersionsPublic(data=[_public(v) for v in rows], count=count)


@router.get("/{version_id}")
def read_version(
    version_id: RowId, request: Request, db: SessionDep, _admin: AdminUser
) -> schemas.ModelVersionDetail:
    """A version with what it was trained on, the guard's evaluation and the report."""
    version = registry.get_version(db=db, version_id=version_id)
    return _detail(version, request.url.path.rstrip("/"))


@router.get(
    "/{version_id}/artifact.zip",
    response_class=Response,
    responses={200: {"content": {"application/zip": {}}, "description": "the saved model"}},
)
def read_artifact(
    version_id: RowId, db: SessionDep, blobs: BlobsDep, _owner: OwnerUser
) -> Response:
    """The model as ``robobarista_core`` saves it (unzip, then ``learning.load(folder)``).
    Owners only: it holds the crowd's training trajectories, which exports keep owners'."""
    version = registry.get_version(db=db, version_id=version_id)
    if version.artifact_hash is None:
        raise NotFoundError(f"model version {version_id} has no artefact")
    return Response(
        content=blobs.get(version.artifact_hash),
        media_type="application/zip",
        headers={"Content-Disposition": f'attachment; filename="model-v{version_id}.zip"'},
    )


@router.get(
    "/{version_id}/plots/{name}",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}, "description": "a plot of the evaluation"}},
)
def read_plot(
    version_id: RowId,
    name: PlotName,
    db: SessionDep,
    blobs: BlobsDep,
    _admin: AdminUser,
) -> Response:
    version = registry.get_version(db=db, version_id=version_id)
    digest = (version.report or {}).get("plots", {}).get(name)
    if digest is None:
        raise NotFoundError(f"model version {version_id} has no {name} (not evaluated yet)")
    return Response(content=blobs.get(digest), media_type="image/png")


def _reason(body: schemas.ModelChange | None) -> str | None:
    return None if body is None else body.reason


@router.post("/{version_id}/promote")
def promote(
    version_id: RowId, db: SessionDep, owner: OwnerUser, body: schemas.ModelChange | None = None
) -> schemas.ModelVersionPublic:
    """Serve this version now (the guard is not asked); recorded in the audit log with
    the optional ``reason``."""
    version = registry.promote(db=db, version_id=version_id, admin=owner, reason=_reason(body))
    return _public(version)


@router.post("/rollback")
def rollback(
    db: SessionDep, owner: OwnerUser, body: schemas.ModelChange | None = None
) -> schemas.ModelVersionPublic:
    """Serve again the version that served before the serving one (audited, with the
    optional ``reason``)."""
    return _public(registry.rollback(db=db, admin=owner, reason=_reason(body)))
