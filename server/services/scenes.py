"""Scenes in: an uploaded scan read, its support plane found (the world frame z up), stored
with a new object; its supervoxels computed by a background job; what the labelling view
colours.

Reading is the core's (:mod:`robobarista_core.pointcloud_io`): invalid points (NaN,
infinite) are dropped and counted, and every fault of a file is one
:class:`PointCloudFormatError` naming it, answered here as a 4xx before anything is
stored. The plane is :func:`~robobarista_core.segmentation.estimate_support_plane`
(open3d RANSAC): the scan is kept as read (``sensor_points_hash``) and in the world frame
the plane gives (``points_hash``), so that a flip or a correction recomputes the world
points from the scan. Supervoxels are the core's VCCS
(:func:`~robobarista_core.segmentation.supervoxels`), run by :func:`segment_scene`, the
handler of the ``scene.segment`` job.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import scene_entry
from robobarista_core.errors import CloudProblem, PointCloudFormatError, SegmentationError
from robobarista_core.pointcloud_io import DEFAULT_MAX_POINTS, ScannedCloud
from robobarista_core.pointcloud_sampling import read_scene_file
from robobarista_core.segmentation import (
    SENSOR_FRAME_UP,
    SupervoxelConfig,
    SupportPlane,
    estimate_support_plane,
    supervoxels,
)
from server import models, schemas
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import (
    ConflictError,
    FieldError,
    InvalidInputError,
    QuotaExceededError,
    TooLargeError,
)
from server.pointcloud import coordinate_problem, decode_array, downsample_indices, encode_array
from server.services import audit, jobs
from server.services.datasets import SCENE_KEY
from server.services.names import check_name, name_key
from server.services.rows import get_row, next_position
from server.worker import JobContext, job_handler

#: Where up roughly is in an uploaded file (see :func:`add_scene`).
UpHint = Literal["auto", "camera", "z"]
UP_HINTS: dict[str, tuple[float, float, float]] = {
    "camera": SENSOR_FRAME_UP,
    "z": (0.0, 0.0, 1.0),
}
#: The kind of the background job that over-segments a scene into supervoxels.
SEGMENT_JOB = "scene.segment"
#: ``progress(stage, fraction)`` as the core's segmentation reports it.
Progress = Callable[[str, float], None]


# -- reading and storing --------------------------------------------------------------------------
def check_object_name(*, db: Session, name: str) -> None:
    """A new object's name: a plain folder name (it is its folder in the export, see
    :mod:`server.services.names`), not taken in any case."""
    check_name("object", name, loc=("body", "object"))
    taken = db.scalar(select(models.Object.name).where(models.Object.name_key == name_key(name)))
    if taken is not None:
        raise ConflictError(_name_taken(name, taken))


def _name_taken(name: str, taken: str | None = None) -> str:
    same = "" if taken is None or taken == name else f" ({taken!r}: names ignore case)"
    return f"an object named {name!r} exists already{same}; choose another name"


def check_quota(*, db: Session, settings: Settings, admin: models.Admin | None) -> None:
    """Refuse (:class:`QuotaExceededError`) an upload by an admin whose stored scenes are at
    ``scene_quota_count`` or whose blobs take ``scene_quota_bytes``; the command line
    (``admin`` None) has no quota."""
    if admin is None:
        return
    count, stored = db.execute(
        select(func.count(), func.coalesce(func.sum(models.Scene.stored_bytes), 0)).where(
            models.Scene.uploaded_by == admin.id
        )
    ).one()
    limit_count, limit_bytes = settings.scene_quota_count, settings.scene_quota_bytes
    if limit_count and count >= limit_count:
        raise QuotaExceededError(
            f"{admin.username} has {count} stored scenes, the quota of {limit_count} "
            "(ROBOBARISTA_SCENE_QUOTA_COUNT); delete scenes no longer needed first"
        )
    if limit_bytes and stored >= limit_bytes:
        raise QuotaExceededError(
            f"{admin.username}'s scenes take {stored} bytes, at the quota of {limit_bytes} "
            "(ROBOBARISTA_SCENE_QUOTA_BYTES); delete scenes no longer needed first"
        )


def _read(settings: Settings, source: bytes | Path, filename: str) -> ScannedCloud:
    try:
        cloud = read_scene_file(
            source,
            keep_points=settings.max_scene_points,
            max_points=settings.max_scene_file_points or DEFAULT_MAX_POINTS,
            max_bytes=settings.max_scene_upload_bytes,
        )
    except PointCloudFormatError as error:
        message = str(error.with_source(filename))  # the file as the admin named it
        if error.problem is CloudProblem.TOO_LARGE:
            raise TooLargeError(message) from None
        raise InvalidInputError([FieldError(("body", "file"), message)]) from None
    problem = coordinate_problem(cloud.points)
    if problem is not None:
        raise InvalidInputError([FieldError(("body", "file"), f"{filename}: {problem[1]}")])
    return cloud


def _plane_json(plane: SupportPlane | None, n_points: int) -> dict[str, Any] | None:
    if plane is None:
        return None
    return {
        "coefficients": [float(v) for v in plane.coefficients],
        "inliers": plane.inlier_count,
        "inlier_share": plane.inlier_count / max(n_points, 1),
        "orientation": plane.orientation,
        "distance_threshold": plane.config.distance_threshold,
    }


def _estimate(
    points: NDArray[np.float64], hint: tuple[float, ...] | None, sensor: tuple[float, ...]
) -> SupportPlane | None:
    """The support plane near ``hint``, else the largest; None when there is none (too
    few points): the scan is kept as read, and the admin sets the plane by hand."""
    for up in (hint, None) if hint is not None else (None,):
        try:
            return estimate_support_plane(points, up_hint=up, sensor_origin=sensor)
        except SegmentationError:
            continue
    return None


def _world(points: NDArray[np.float64], plane: SupportPlane | None) -> NDArray[np.float64]:
    return points.copy() if plane is None else plane.to_world(points)


def add_scene(
    *,
    db: Session,
    blobs: BlobStore,
    settings: Settings,
    data: bytes | Path,
    filename: str,
    object_name: str,
    admin: models.Admin | None,
    segment: bool = True,
    up: UpHint = "auto",
) -> models.Object:
    """Read a scan, find its support plane, store it as the scene of a new object (commits).

    ``data``: the file's bytes, or its path (a large binary PLY is then read in chunks,
    never whole). A file with more than ``max_scene_points`` valid points is downsampled
    to that many as it is read; the scene records how many it had (``downsampled_from``).
    ``up`` says where up roughly is: ``camera`` — one depth frame in the camera's optical
    frame (y down: up is −y; the wall behind a counter is often the larger plane, so the
    hint decides); ``z`` — a scan already about z up; ``auto`` — ``camera`` for an
    organized frame, else the largest plane, its up the side holding the appliance.
    ``segment``: queue the ``scene.segment`` job. Raises :class:`InvalidInputError` (the
    name or the file's fault, named; a coordinate beyond ``MAX_COORDINATE_M``),
    :class:`TooLargeError`, :class:`QuotaExceededError` (``admin``'s quota) or
    :class:`ConflictError` (the name is taken, also by a concurrent upload) before
    anything is stored in the database.
    """
    check_object_name(db=db, name=object_name)
    check_quota(db=db, settings=settings, admin=admin)
    cloud = _read(settings, data, filename)
    sensor = cloud.viewpoint.origin if cloud.viewpoint is not None else (0.0, 0.0, 0.0)
    hint = (
        UP_HINTS[up]
        if up != "auto"
        else (SENSOR_FRAME_UP if cloud.organized_shape is not None else None)
    )
    plane = _estimate(cloud.points, hint, sensor)
    world = _world(cloud.points, plane)
    stored = _Stored(blobs)
    scene = models.Scene(
        points_hash=stored.put(encode_array(world)),
        colours_hash=None if cloud.colours is None else stored.put(encode_array(cloud.colours)),
        n_points=len(cloud),
        source_name=filename[:300],
        source_format=str(cloud.format),
        dropped_points=cloud.dropped,
        organized_shape=None if cloud.organized_shape is None else list(cloud.organized_shape),
        sensor_points_hash=stored.put(encode_array(cloud.points)),
        world_from_sensor=(np.eye(4) if plane is None else plane.transform).tolist(),
        plane=_plane_json(plane, len(cloud)),
        uploaded_by=None if admin is None else admin.id,
        downsampled_from=cloud.downsampled_from,
    )
    scene.stored_bytes = stored.bytes
    # The scan is the object's scene in the dataset format (its scene extension): the
    # export writes it whole, with each part's points marked in it.
    info = {SCENE_KEY: scene_entry(object_name)}
    position = next_position(db, models.Object.position)
    obj = models.Object(name=object_name, position=position, scene=scene, info=info)
    db.add(obj)
    try:
        db.flush()
        audit.record(
            db=db,
            admin=admin,
            action="scene.upload",
            target=f"scene:{scene.id}",
            after={
                "object": object_name,
                "object_id": obj.id,
                "file": scene.source_name,
                "format": scene.source_format,
                "points": scene.n_points,
                "dropped": scene.dropped_points,
                "downsampled_from": scene.downsampled_from,
                "stored_bytes": scene.stored_bytes,
            },
        )
        db.commit()
    except IntegrityError:  # a concurrent upload took the name first
        db.rollback()
        raise ConflictError(_name_taken(object_name)) from None
    if segment:
        queue_segmentation(db=db, scene_id=scene.id, admin=admin)
    return obj


class _Stored:
    """Blob puts that count the bytes they store."""

    def __init__(self, blobs: BlobStore) -> None:
        self.blobs, self.bytes = blobs, 0

    def put(self, data: bytes) -> str:
        self.bytes += len(data)
        return self.blobs.put(data)


# -- the support plane ----------------------------------------------------------------------------
def _stored_plane(scene: models.Scene) -> SupportPlane | None:
    if scene.plane is None:
        return None
    return SupportPlane.from_coefficients(
        scene.plane["coefficients"], orientation=scene.plane.get("orientation", "given")
    )


def _world_from_sensor(scene: models.Scene) -> NDArray[np.float64]:
    return np.asarray(scene.world_from_sensor or np.eye(4), dtype=np.float64)


def set_plane(
    *,
    db: Session,
    blobs: BlobStore,
    scene_id: int,
    change: schemas.PlaneChange,
    admin: models.Admin | None,
) -> models.Scene:
    """Flip, re-estimate or set the support plane of an uploaded scan (commits).

    Vectors in ``change`` are in the current world frame. Refused for an imported scene
    (no sensor frame) and once the scene's objects have parts (their part frames and
    demonstrations hang on the world frame).
    """
    scene = get_scene(db=db, scene_id=scene_id)
    if scene.sensor_points_hash is None:
        raise ConflictError(
            f"scene {scene_id} was imported in the world frame; it has no scan to re-orient"
        )
    parts = db.scalar(
        select(func.count())
        .select_from(models.Part)
        .join(models.Object, models.Part.object_id == models.Object.id)
        .where(models.Object.scene_id == scene_id)
    )
    if parts:
        raise ConflictError(
            f"scene {scene_id} has {parts} part(s) whose frames depend on its world frame; "
            "delete them before changing the plane"
        )
    sensor_points = np.asarray(decode_array(blobs.get(scene.sensor_points_hash)), np.float64)
    current = _world_from_sensor(scene)
    rotation, translation = current[:3, :3], current[:3, 3]
    old = _stored_plane(scene)
    try:
        if change.mode == "flip":
            if old is None:
                raise ConflictError(f"scene {scene_id} has no plane to flip; set one first")
            new = old.flipped()
        elif change.mode == "estimate":
            hint = None if change.up_hint is None else rotation.T @ np.asarray(change.up_hint)
            new = estimate_support_plane(sensor_points, up_hint=hint)
        else:
            if change.coefficients is None:
                raise InvalidInputError(
                    [FieldError(("body", "coefficients"), "required when mode is 'set'")]
                )
            normal_w = np.asarray(change.coefficients[:3], dtype=np.float64)
            coefficients = [
                *(rotation.T @ normal_w),
                normal_w @ translation + change.coefficients[3],
            ]
            given = SupportPlane.from_coefficients(coefficients)
            threshold = (scene.plane or {}).get("distance_threshold", 0.01)
            near = np.flatnonzero(np.abs(given.signed_distance(sensor_points)) <= threshold)
            new = SupportPlane.from_coefficients(given.coefficients, near)
    except SegmentationError as error:
        raise InvalidInputError([FieldError(("body",), str(error))]) from None
    before = scene.plane
    scene.plane = _plane_json(new, scene.n_points)
    scene.world_from_sensor = new.transform.tolist()
    scene.points_hash = blobs.put(encode_array(new.to_world(sensor_points)))
    audit.record(
        db=db,
        admin=admin,
        action="scene.plane",
        target=f"scene:{scene_id}",
        before=None if before is None else {"coefficients": before["coefficients"]},
        after={
            "mode": change.mode,
            "coefficients": scene.plane["coefficients"] if scene.plane else None,
        },
    )
    db.commit()
    return scene


# -- segmentation ---------------------------------------------------------------------------------
def queue_segmentation(*, db: Session, scene_id: int, admin: models.Admin | None) -> models.Job:
    """Queue the ``scene.segment`` job of a scene (commits); the worker runs it. While one
    is queued or running, that one is returned (no second job)."""
    scene = get_scene(db=db, scene_id=scene_id)
    job = _segmentation_job(db, scene)
    if job is not None and job.status in ("queued", "running"):
        return job  # asked twice: the job under way
    audit.record(db=db, admin=admin, action="scene.segment", target=f"scene:{scene_id}")
    job = jobs.enqueue_job(
        db=db,
        kind=SEGMENT_JOB,
        payload={"scene_id": scene_id},
        priority=jobs.JobPriority.INTERACTIVE,
    )
    scene.segmentation_job_id = job.id
    db.commit()
    return job


def _segmentation_job(db: Session, scene: models.Scene) -> models.Job | None:
    return (
        None if scene.segmentation_job_id is None else db.get(models.Job, scene.segmentation_job_id)
    )


def segment_scene(
    *,
    db: Session,
    blobs: BlobStore,
    scene_id: int,
    progress: Progress | None = None,
    config: SupervoxelConfig | None = None,
) -> dict[str, Any]:
    """Over-segment a scene into supervoxels and store them with it (commits).

    The handler of the ``scene.segment`` job: ``progress(stage, fraction)`` is the core's.
    Stores the supervoxel of each point ((N,) int64) and the adjacent pairs ((E, 2)
    int64) in the blob store; returns a summary for the job's result.
    """
    started = time.perf_counter()
    scene = get_scene(db=db, scene_id=scene_id)
    xyz = np.asarray(decode_array(blobs.get(scene.points_hash)), dtype=np.float64)
    rgb = None if scene.colours_hash is None else decode_array(blobs.get(scene.colours_hash))
    viewpoint = _world_from_sensor(scene)[:3, 3] if scene.world_from_sensor else None
    result = supervoxels(xyz, rgb, config=config, viewpoint=viewpoint, progress=progress)
    scene.supervoxels_hash = blobs.put(encode_array(result.labels.astype(np.int64)))
    scene.supervoxel_edges_hash = blobs.put(encode_array(result.edges.astype(np.int64)))
    scene.n_supervoxels = len(result)
    db.commit()
    return {
        "scene_id": scene_id,
        "points": len(xyz),
        "supervoxels": len(result),
        "edges": len(result.edges),
        "seconds": round(time.perf_counter() - started, 3),
        "config": result.config.to_dict(),
    }


def segment_scene_job(
    *, db: Session, blobs: BlobStore, payload: dict[str, Any], progress: Progress | None = None
) -> dict[str, Any]:
    """The ``scene.segment`` job: ``payload`` {"scene_id": N}."""
    scene_id = payload.get("scene_id")
    if not isinstance(scene_id, int) or isinstance(scene_id, bool):
        raise InvalidInputError([FieldError(("payload", "scene_id"), "a scene id is required")])
    return segment_scene(db=db, blobs=blobs, scene_id=scene_id, progress=progress)


@job_handler(SEGMENT_JOB)
def _run_segment_job(ctx: JobContext) -> dict[str, Any]:
    """The worker's side: the core's stages as the job's progress ("segmenting", the
    percent done, the stage as its message); a cancel stops it at the next stage, before
    anything is stored."""

    def progress(stage: str, fraction: float) -> None:
        ctx.progress.update(phase="segmenting", percent=100 * fraction, message=stage)

    with ctx.sessions() as db:
        return segment_scene_job(db=db, blobs=ctx.blobs, payload=ctx.payload, progress=progress)


# -- reading --------------------------------------------------------------------------------------
def get_scene(*, db: Session, scene_id: int) -> models.Scene:
    return get_row(db, models.Scene, scene_id, "scene")


def scene_detail(
    *, db: Session, blobs: BlobStore, settings: Settings, scene_id: int
) -> schemas.SceneDetail:
    scene = get_scene(db=db, scene_id=scene_id)
    xyz = np.asarray(decode_array(blobs.get(scene.points_hash)), dtype=np.float64)
    objects = db.execute(
        select(models.Object.id, models.Object.name)
        .where(models.Object.scene_id == scene_id)
        .order_by(models.Object.position)
    ).all()
    return schemas.SceneDetail(
        id=scene.id,
        n_points=scene.n_points,
        has_colours=scene.colours_hash is not None,
        bounds=[xyz.min(axis=0).tolist(), xyz.max(axis=0).tolist()],
        levels_of_detail=list(settings.scene_lod_points),
        objects=[name for _, name in objects],
        object_ids=[i for i, _ in objects],
        source_name=scene.source_name,
        source_format=scene.source_format,
        dropped_points=scene.dropped_points,
        downsampled_from=scene.downsampled_from,
        organized_shape=scene.organized_shape,
        plane=plane_of(scene),
        segmentation=segmentation_of(db=db, scene=scene),
    )


def segmentation_of(*, db: Session, scene: models.Scene) -> schemas.SegmentationPublic:
    job = _segmentation_job(db, scene)
    if job is None:
        status = "succeeded" if scene.supervoxels_hash is not None else "none"
        return schemas.SegmentationPublic(
            status=status,  # type: ignore[arg-type]
            job_id=None,
            supervoxels=scene.n_supervoxels,
        )
    return schemas.SegmentationPublic(
        status=job.status,  # type: ignore[arg-type]
        job_id=job.id,
        supervoxels=scene.n_supervoxels,
        error=job.error,
        percent=job.progress.get("percent"),
    )


def plane_of(scene: models.Scene) -> schemas.PlanePublic | None:
    if scene.plane is None or scene.world_from_sensor is None:
        return None
    transform = _world_from_sensor(scene)
    return schemas.PlanePublic(
        coefficients=scene.plane["coefficients"],
        inliers=scene.plane["inliers"],
        inlier_share=scene.plane["inlier_share"],
        orientation=scene.plane["orientation"],
        world_from_sensor=transform.tolist(),
        sensor_position=transform[:3, 3].tolist(),
    )


def scene_labels(
    *, db: Session, blobs: BlobStore, settings: Settings, scene_id: int, lod: int
) -> schemas.SceneLabels:
    """Supervoxels and parts of the points of the scene PLY at ``lod`` (the same points,
    in the same order: :func:`server.pointcloud.downsample_indices`)."""
    scene = get_scene(db=db, scene_id=scene_id)
    levels = settings.scene_lod_points
    if not 0 <= lod < len(levels):
        raise InvalidInputError(
            [FieldError(("query", "lod"), f"level of detail is 0..{len(levels) - 1}")]
        )
    keep = downsample_indices(scene.n_points, levels[lod])
    labels = None
    edges = None
    if scene.supervoxels_hash is not None and scene.supervoxel_edges_hash is not None:
        labels = np.asarray(decode_array(blobs.get(scene.supervoxels_hash)))[keep].tolist()
        edges = np.asarray(decode_array(blobs.get(scene.supervoxel_edges_hash))).tolist()
    parts = db.scalars(
        select(models.Part)
        .join(models.Object, models.Part.object_id == models.Object.id)
        .where(models.Object.scene_id == scene_id)
        .order_by(models.Object.position, models.Part.position)
    ).all()
    part_points = []
    for part in parts:
        indices = np.asarray(decode_array(blobs.get(part.indices_hash)), dtype=np.int64)
        inside = np.flatnonzero(np.isin(keep, indices))
        part_points.append(
            schemas.PartPoints(id=part.id, name=part.name, label=part.label, points=inside.tolist())
        )
    return schemas.SceneLabels(
        scene_id=scene_id,
        lod=lod,
        n_points=len(keep),
        n_supervoxels=scene.n_supervoxels,
        supervoxels=labels,
        edges=edges,
        parts=part_points,
    )
