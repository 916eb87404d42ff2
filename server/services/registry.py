"""The model registry: versions (candidate → serving → retired), artefacts, promotion.

An artefact is the core's saved model folder (``TransferModel.save``: model.json,
arrays.npz, weights.pt) as a zip in the blob store, addressed by its SHA-256; anyone
can load it with :func:`robobarista_core.learning.load` after unzipping. Promotion and
rollback are one transaction each: the serving version is retired and the new one
serves, or nothing changes (a partial unique index allows one serving version).
"""

from __future__ import annotations

import io
import tempfile
import zipfile
from pathlib import Path
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from robobarista_core.learning import TransferModel, load
from server import models
from server.blobstore import BlobStore
from server.errors import ConflictError
from server.services import audit, jobs
from server.services.jobs import Claim
from server.services.rows import get_row
from server.services.sessions import utcnow

#: Files of a saved model folder (the core's format); nothing else is unpacked.
ARTIFACT_FILES = frozenset({"model.json", "arrays.npz", "weights.pt"})
_UNSET: Any = object()


class ArtifactError(ConflictError):
    """A stored artefact cannot be read back as a model."""


def pack_model(model: TransferModel) -> bytes:
    """The saved folder of a fitted ``model`` as zip bytes (files in name order)."""
    with tempfile.TemporaryDirectory(prefix="robobarista-model-") as tmp:
        folder = model.save(Path(tmp) / "model")
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w") as archive:
            for path in sorted(folder.iterdir()):
                info = zipfile.ZipInfo(path.name, (1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                archive.writestr(info, path.read_bytes())
        return buffer.getvalue()


def unpack_model(data: bytes) -> TransferModel:
    """A model from :func:`pack_model`'s bytes (:class:`ArtifactError` if they are not)."""
    with tempfile.TemporaryDirectory(prefix="robobarista-model-") as tmp:
        try:
            with zipfile.ZipFile(io.BytesIO(data)) as archive:
                for info in archive.infolist():
                    if info.filename not in ARTIFACT_FILES:
                        raise ArtifactError(f"unexpected file {info.filename!r} in a model zip")
                    (Path(tmp) / info.filename).write_bytes(archive.read(info))
        except zipfile.BadZipFile as error:
            raise ArtifactError(f"a model artefact is not a zip: {error}") from None
        return load(tmp)


def get_version(*, db: Session, version_id: int) -> models.ModelVersion:
    version = get_row(db, models.ModelVersion, version_id, "model version", populate_existing=True)
    return version


def serving_version(*, db: Session) -> models.ModelVersion | None:
    return db.scalar(select(models.ModelVersion).where(models.ModelVersion.status == "serving"))


def version_of_job(*, db: Session, job_id: int) -> models.ModelVersion | None:
    """The version a job trained (a retried job finds what its first attempt stored)."""
    return db.scalar(
        select(models.ModelVersion)
        .where(models.ModelVersion.job_id == job_id)
        .order_by(models.ModelVersion.id.desc())
        .limit(1)
    )


def list_versions(
    *, db: Session, status: str | None = None, skip: int = 0, limit: int = 100
) -> tuple[list[models.ModelVersion], int]:
    """Newest first; and how many match in all."""
    query = select(models.ModelVersion)
    if status:
        query = query.where(models.ModelVersion.status == status)
    count = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = db.scalars(query.order_by(models.ModelVersion.id.desc()).offset(skip).limit(limit)).all()
    return list(rows), count


def add_candidate(
    *,
    db: Session,
    blobs: BlobStore,
    model: TransferModel,
    training: dict[str, Any],
    job_id: int | None,
    parent_id: int | None,
) -> models.ModelVersion:
    """Store a fitted model as a new candidate version (commits)."""
    version = models.ModelVersion(
        model_name=model.name,
        status="candidate",
        artifact_hash=blobs.put(pack_model(model)),
        config=model.config.to_json(),
        training=training,
        job_id=job_id,
        parent_id=parent_id,
        decision="pending",
    )
    db.add(version)
    db.commit()
    return version


def load_version(*, blobs: BlobStore, version: models.ModelVersion) -> TransferModel:
    if version.artifact_hash is None:
        raise ArtifactError(f"model version {version.id} has no artefact")
    return unpack_model(blobs.get(version.artifact_hash))


def promote(
    *,
    db: Session,
    version_id: int,
    admin: models.Admin | None = None,
    claim: Claim | None = None,
    expected_serving: int | None = _UNSET,
    action: str = "model.promote",
    keep_previous: bool = False,
    reason: str | None = None,
) -> models.ModelVersion:
    """Make ``version_id`` the serving version and retire the one serving (commits).

    ``expected_serving``: refuse (:class:`ConflictError`) unless that version (or none)
    is serving now: a guard's decision holds only against the model it compared with.
    ``claim``: refuse unless the job still holds it. An admin's promotion is recorded in
    the audit log, with its ``reason`` if given. ``keep_previous`` (a rollback) keeps
    the version's own predecessor.
    """
    version = get_row(db, models.ModelVersion, version_id, "model version", with_for_update=True)
    if version.status == "serving":
        raise ConflictError(f"model version {version_id} is serving already")
    if version.artifact_hash is None:
        raise ConflictError(f"model version {version_id} has no artefact")
    current = db.scalar(
        select(models.ModelVersion).where(models.ModelVersion.status == "serving").with_for_update()
    )
    current_id = None if current is None else current.id
    if expected_serving is not _UNSET and current_id != expected_serving:
        db.rollback()
        raise ConflictError(
            f"the serving model changed (version {expected_serving} → {current_id}) since "
            f"version {version_id} was compared with it; evaluate it again"
        )
    if claim is not None and not jobs.holds(db=db, claim=claim):
        db.rollback()
        raise ConflictError(f"job {claim.job_id} lost its lease; its candidate is not promoted")
    now = utcnow()
    if current is not None:
        current.status = "retired"
        current.retired_at = now
        db.flush()  # one serving version at a time, also between the two updates
    version.status = "serving"
    version.promoted_at = now
    version.retired_at = None
    if not keep_previous:
        version.previous_id = current_id
    if admin is not None:
        audit.record(
            db=db,
            admin=admin,
            action=action,
            target=f"model:{version_id}",
            before={"serving": current_id},
            after={"serving": version_id} | ({} if reason is None else {"reason": reason}),
        )
    try:
        db.commit()
    except IntegrityError:
        db.rollback()
        raise ConflictError("another promotion happened at the same time; try again") from None
    return version


def rollback(
    *, db: Session, admin: models.Admin | None, reason: str | None = None
) -> models.ModelVersion:
    """Serve again the version that served before the serving one (commits, audited with
    its ``reason``)."""
    current = serving_version(db=db)
    if current is None:
        raise ConflictError("no model is serving: nothing to roll back")
    if current.previous_id is None:
        raise ConflictError(f"model version {current.id} has no earlier serving version")
    return promote(
        db=db,
        version_id=current.previous_id,
        admin=admin,
        expected_serving=current.id,
        action="model.rollback",
        keep_previous=True,
        reason=reason,
    )
