"""What the editor receives for an assignment, and the scene as a compressed PLY."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from sqlalchemy.orm import Session

from server import models, schemas
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import FieldError, InvalidInputError, NotFoundError
from server.pointcloud import decode_array, downsample_indices, gzip_bytes, ply_bytes
from server.services.trajectories import UNCHANGED_SEED_DEG, UNCHANGED_SEED_M

GRIPPER_NAMES: list[schemas.GripperName] = ["open", "closed", "holding"]


def get_assignment(*, db: Session, worker_id: int, assignment_id: int) -> models.Assignment:
    """The worker's assignment; another worker's is "not found", exactly like a missing one
    (the answer does not tell which ids exist)."""
    assignment = db.get(models.Assignment, assignment_id)
    if assignment is None or assignment.worker_id != worker_id:
        raise NotFoundError(f"no assignment {assignment_id}")
    return assignment


def waypoints_public(rows: list[list[float]]) -> list[schemas.WaypointPublic]:
    return [
        schemas.WaypointPublic(
            gripper=GRIPPER_NAMES[int(r[0])], translation=list(r[1:4]), rotation=list(r[4:8])
        )
        for r in rows
    ]


def assignment_payload(
    *, db: Session, blobs: BlobStore, settings: Settings, assignment: models.Assignment
) -> schemas.AssignmentPayload:
    step = assignment.step
    part = step.part
    obj = step.manual.object
    return schemas.AssignmentPayload(
        id=assignment.id,
        session_id=assignment.session_id,
        kind=assignment.kind,  # type: ignore[arg-type]
        position=assignment.position,
        status=assignment.status,  # type: ignore[arg-type]
        instruction=step.instruction,
        object=object_ref(obj),
        scene=scene_ref(
            settings=settings, scene=obj.scene, url=f"/api/v1/assignments/{assignment.id}/scene.ply"
        ),
        part=part_payload(blobs=blobs, settings=settings, part=part),
        manual=manual_public(step),
        seed=schemas.SeedPublic(
            case=assignment.seed_case,  # type: ignore[arg-type]
            source=assignment.seed_source,  # type: ignore[arg-type]
            waypoints=waypoints_public(assignment.seed_trajectory),
        ),
        limits=limits_public(settings),
        lease_s=settings.assignment_lease_s,
        checks=schemas.ChecksPublic(
            near_part_m=settings.near_part_m,
            unchanged_seed_m=UNCHANGED_SEED_M,
            unchanged_seed_deg=UNCHANGED_SEED_DEG,
        ),
    )


def object_ref(obj: models.Object) -> schemas.ObjectRef:
    """The appliance as the editor names it: its kind ("espresso machine" → "Espresso
    machine"), never its id."""
    kind = (obj.kind or "").replace("_", " ").strip()
    return schemas.ObjectRef(
        name=obj.name, kind=obj.kind, display_name=kind[:1].upper() + kind[1:] or "Appliance"
    )


def part_payload(*, blobs: BlobStore, settings: Settings, part: models.Part) -> schemas.PartPayload:
    """A part as the 3D views draw it: frame, downsampled part-frame points, joint."""
    return schemas.PartPayload(
        name=part.name,
        label=part.label,
        frame=schemas.PartFramePublic(origin=part.frame_origin, rotation=part.frame_rotation),
        points=part_points(blobs, part.points_hash, settings.part_max_points),
        joint=part.joint,
    )


def scene_ply_gz(*, blobs: BlobStore, settings: Settings, scene: models.Scene, lod: int) -> bytes:
    """The scene at level of detail ``lod`` as gzip-compressed binary little-endian PLY."""
    levels = settings.scene_lod_points
    if not 0 <= lod < len(levels):
        raise InvalidInputError(
            [FieldError(("query", "lod"), f"level of detail is 0..{len(levels) - 1}")]
        )
    return _scene_ply_gz(blobs, scene.points_hash, scene.colours_hash, levels[lod])


# Blobs are content-addressed, so what is derived from them is cached by hash and never
# stale. Each entry is at most a scene's compressed PLY (about 1 MB at the finest level).
@lru_cache(maxsize=128)
def _scene_ply_gz(
    blobs: BlobStore, points_hash: str, colours_hash: str | None, budget: int
) -> bytes:
    xyz = np.asarray(decode_array(blobs.get(points_hash)), dtype=np.float64)
    rgb = None if colours_hash is None else decode_array(blobs.get(colours_hash))
    keep = downsample_indices(len(xyz), budget)
    colours = None if rgb is None else np.asarray(rgb, dtype=np.uint8)[keep]
    return gzip_bytes(ply_bytes(xyz[keep], colours))


@lru_cache(maxsize=1024)
def _part_points(blobs: BlobStore, points_hash: str, budget: int) -> NDArray[np.float64]:
    xyz = np.asarray(decode_array(blobs.get(points_hash)), dtype=np.float64)
    kept = np.round(xyz[downsample_indices(len(xyz), budget)], 4)
    kept.flags.writeable = False
    return kept


# A tree of each part's points for the nearest-point queries of the submission checks
# (about 130 kB a part of 4000 points): built once per part, not once per submission.
@lru_cache(maxsize=256)
def _part_tree(blobs: BlobStore, points_hash: str, budget: int) -> cKDTree:
    return cKDTree(_part_points(blobs, points_hash, budget))


def part_points_tree(blobs: BlobStore, points_hash: str, budget: int) -> cKDTree:
    """A k-d tree of the (K, 3) points the editor receives of a part (at most ``budget``,
    part frame, metres, rounded to 0.1 mm), cached by the blob's hash: a part whose
    points change (a new blob) gets a new tree."""
    return _part_tree(blobs, points_hash, budget)


def part_points(blobs: BlobStore, points_hash: str, budget: int) -> list[list[float]]:
    """At most ``budget`` of a part's points (part frame), rounded to 0.1 mm for the wire.

    The cache keeps arrays, not lists: a million small lists held for the process's
    life would make every full garbage collection long (tens of ms, seen as p99).
    """
    points: list[list[float]] = _part_points(blobs, points_hash, budget).tolist()
    return points


def scene_ref(*, settings: Settings, scene: models.Scene, url: str) -> schemas.SceneRef:
    """Where the editor fetches a scene (``url`` ``?lod=``) and its levels of detail."""
    return schemas.SceneRef(
        url=url,
        levels_of_detail=list(range(len(settings.scene_lod_points))),
        lod_points=[min(scene.n_points, b) for b in settings.scene_lod_points],
        n_points=scene.n_points,
    )


def manual_public(step: models.ManualStep) -> schemas.ManualPublic:
    """The manual of ``step`` as the editor shows it, ``step`` its current one."""
    return schemas.ManualPublic(
        name=step.manual.name,
        steps=[
            schemas.ManualStepPublic(part=s.part.name, instruction=s.instruction)
            for s in step.manual.steps
        ],
        step=step.position,
    )


def limits_public(settings: Settings) -> schemas.LimitsPublic:
    """What the editor may not exceed (the server checks the same)."""
    return schemas.LimitsPublic(
        max_waypoints=settings.max_waypoints,
        workspace_half_extent_m=settings.workspace_half_extent_m,
    )
