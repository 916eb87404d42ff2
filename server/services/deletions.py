"""Deleting a scene or an object that nothing depends on yet, and the blobs only it held.

An object may go while it has no demonstration (crowd or expert) and none of its
instructions is a task of a study, a study's tutorial, an assignment or a report; else
:class:`ConflictError` says which. Deleting an object removes its manuals (and their
steps), its parts and, when no other object shares it, its scene; deleting a scene
removes every object on it (each under the same rule). Both are audited
(``object.delete``, ``scene.delete``) in the deleting transaction, and after the commit
the blobs that no remaining row refers to are removed from the blob store (blobs are
addressed by content: one that another scene or part also holds stays).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from sqlalchemy import delete, func, select
from sqlalchemy.orm import InstrumentedAttribute, Session

from server import models
from server.blobstore import BlobStore
from server.errors import ConflictError
from server.services import audit
from server.services.rows import get_row

#: Every column that holds a blob hash of a scene or a part (what a deletion may free).
BLOB_COLUMNS: tuple[InstrumentedAttribute[Any], ...] = (
    models.Scene.points_hash,
    models.Scene.colours_hash,
    models.Scene.sensor_points_hash,
    models.Scene.supervoxels_hash,
    models.Scene.supervoxel_edges_hash,
    models.Part.indices_hash,
    models.Part.points_hash,
    models.Part.colours_hash,
    models.ModelVersion.artifact_hash,
)
#: What keeps an object's instructions in use: (table, its step column, what to say).
_STEP_USERS: tuple[tuple[Any, InstrumentedAttribute[Any], str], ...] = (
    (models.Assignment, models.Assignment.step_id, "assignment(s) of crowd sessions"),
    (models.StudyTask, models.StudyTask.step_id, "task(s) of studies"),
    (models.Study, models.Study.tutorial_step_id, "study tutorial(s)"),
    (models.TaskReport, models.TaskReport.step_id, "worker report(s)"),
)


def delete_object(
    *, db: Session, blobs: BlobStore, object_id: int, admin: models.Admin | None
) -> dict[str, Any]:
    """Delete an object without demonstrations (commits); what it removed."""
    obj = get_row(db, models.Object, object_id, "object")
    _check_unused(db, obj)
    scene = obj.scene
    shared = db.scalar(
        select(func.count()).where(
            models.Object.scene_id == scene.id, models.Object.id != object_id
        )
    )
    removed: dict[str, Any] = {"object": obj.name, "object_id": object_id, "scene_id": scene.id}
    hashes = _remove_object(db, obj)
    if not shared:
        _check_not_segmenting(db, scene)
        hashes |= _scene_hashes(scene)
        db.delete(scene)
    removed["scene_deleted"] = not shared
    audit.record(
        db=db, admin=admin, action="object.delete", target=f"object:{object_id}", before=removed
    )
    db.commit()
    removed["blobs_removed"] = remove_unreferenced(db=db, blobs=blobs, hashes=hashes)
    return removed


def delete_scene(
    *, db: Session, blobs: BlobStore, scene_id: int, admin: models.Admin | None
) -> dict[str, Any]:
    """Delete a scene and every object on it, none with demonstrations (commits)."""
    scene = get_row(db, models.Scene, scene_id, "scene")
    objects = db.scalars(
        select(models.Object).where(models.Object.scene_id == scene_id).order_by(models.Object.id)
    ).all()
    for obj in objects:
        _check_unused(db, obj)
    _check_not_segmenting(db, scene)
    removed: dict[str, Any] = {
        "scene_id": scene_id,
        "objects": [obj.name for obj in objects],
        "points": scene.n_points,
        "file": scene.source_name,
    }
    hashes = _scene_hashes(scene)
    for obj in objects:
        hashes |= _remove_object(db, obj)
    db.delete(scene)
    audit.record(
        db=db, admin=admin, action="scene.delete", target=f"scene:{scene_id}", before=removed
    )
    db.commit()
    removed["blobs_removed"] = remove_unreferenced(db=db, blobs=blobs, hashes=hashes)
    return removed


def _check_unused(db: Session, obj: models.Object) -> None:
    """Refuse (409, naming why) to delete an object that something depends on."""
    reasons = []
    for table, what in (
        (models.CrowdDemonstration, "crowd demonstration(s)"),
        (models.ExpertDemonstration, "expert demonstration(s)"),
    ):
        count = db.scalar(select(func.count()).select_from(table).where(table.object_id == obj.id))
        if count:
            reasons.append(f"{count} {what}")
    steps = (
        select(models.ManualStep.id)
        .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
        .where(models.Manual.object_id == obj.id)
    )
    for table, column, what in _STEP_USERS:
        count = db.scalar(select(func.count()).select_from(table).where(column.in_(steps)))
        if count:
            reasons.append(f"{count} {what}")
    if reasons:
        raise ConflictError(
            f"object {obj.name!r} cannot be deleted: it has {', '.join(reasons)}; "
            "only an object nothing depends on yet can be deleted"
        )


def _check_not_segmenting(db: Session, scene: models.Scene) -> None:
    """Refuse (409) while the scene's segmentation job runs (it would store its result on
    a deleted scene); a queued one fails, naming the missing scene, when it starts."""
    job_id = scene.segmentation_job_id
    job = None if job_id is None else db.get(models.Job, job_id)
    if job is not None and job.status == "running":
        raise ConflictError(
            f"scene {scene.id} is being segmented (job {job.id}); delete it when the job ends"
        )


def _remove_object(db: Session, obj: models.Object) -> set[str]:
    """Delete an object's steps, manuals, parts and the object (not its scene); the blob
    hashes of its parts."""
    manuals = select(models.Manual.id).where(models.Manual.object_id == obj.id)
    parts = db.scalars(select(models.Part).where(models.Part.object_id == obj.id)).all()
    hashes = {h for part in parts for h in (part.indices_hash, part.points_hash, part.colours_hash)}
    db.execute(delete(models.ManualStep).where(models.ManualStep.manual_id.in_(manuals)))
    db.execute(
        delete(models.Manual)
        .where(models.Manual.object_id == obj.id)
        .execution_options(synchronize_session=False)
    )
    db.execute(delete(models.Part).where(models.Part.object_id == obj.id))
    db.execute(delete(models.Object).where(models.Object.id == obj.id))
    db.expunge(obj)
    return {h for h in hashes if h is not None}


def _scene_hashes(scene: models.Scene) -> set[str]:
    values = (
        scene.points_hash,
        scene.colours_hash,
        scene.sensor_points_hash,
        scene.supervoxels_hash,
        scene.supervoxel_edges_hash,
    )
    return {h for h in values if h is not None}


def remove_unreferenced(*, db: Session, blobs: BlobStore, hashes: Iterable[str]) -> int:
    """Remove from the blob store each of ``hashes`` that no row refers to; how many."""
    removed = 0
    for digest in sorted(set(hashes)):
        used = [
            select(column.class_.id).where(column == digest).limit(1) for column in BLOB_COLUMNS
        ]
        referenced = any(db.scalar(query) is not None for query in used)
        if not referenced and blobs.delete(digest):
            removed += 1
    return removed
