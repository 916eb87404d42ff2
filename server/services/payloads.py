"""What the editor receives for an assignment, and the scene as a compressed PLY."""

from __future__ import annotations

import numpy as np
from sqlalchemy.orm import Session

from server import models, schemas
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import FieldError, ForbiddenError, InvalidInputError, NotFoundError
from server.pointcloud import decode_array, downsample_indices, gzip_bytes, ply_bytes

GRIPPER_NAMES: list[schemas.GripperName] = ["open", "closed", "holding"]


def get_assignment(*, db: Session, worker_id: int, assignment_id: int) -> models.Assignment:
    assignment = db.get(models.Assignment, assignment_id)
    if assignment is None:
        raise NotFoundError(f"no assignment {assignment_id}")
    if assignment.worker_id != worker_id:
        raise ForbiddenError(f"assignment {assignment_id} belongs to another worker")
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
    manual = step.manual
    obj = manual.object
    xyz = decode_array(blobs.get(part.points_hash))
    keep = downsample_indices(len(xyz), settings.part_max_points)
    return schemas.AssignmentPayload(
        id=assignment.id,
        session_id=assignment.session_id,
        kind=assignment.kind,  # type: ignore[arg-type]
        position=assignment.position,
        status=assignment.status,  # type: ignore[arg-type]
        instruction=step.instruction,
        scene=schemas.SceneRef(
            url=f"/api/v1/assignments/{assignment.id}/scene.ply",
            levels_of_detail=list(range(len(settings.scene_lod_points))),
            n_points=obj.scene.n_points,
        ),
        part=schemas.PartPayload(
            name=part.name,
            label=part.label,
            frame=schemas.PartFramePublic(origin=part.frame_origin, rotation=part.frame_rotation),
            points=np.asarray(xyz)[keep].tolist(),
            joint=part.joint,
        ),
        manual=schemas.ManualPublic(
            name=manual.name,
            steps=[
                schemas.ManualStepPublic(part=s.part.name, instruction=s.instruction)
                for s in manual.steps
            ],
            step=step.position,
        ),
        seed=schemas.SeedPublic(
            case=assignment.seed_case,  # type: ignore[arg-type]
            source=assignment.seed_source,  # type: ignore[arg-type]
            waypoints=waypoints_public(assignment.seed_trajectory),
        ),
        limits=schemas.LimitsPublic(
            max_waypoints=settings.max_waypoints,
            workspace_half_extent_m=settings.workspace_half_extent_m,
        ),
    )


def scene_ply_gz(*, blobs: BlobStore, settings: Settings, scene: models.Scene, lod: int) -> bytes:
    """The scene at level of detail ``lod`` as gzip-compressed binary little-endian PLY."""
    levels = settings.scene_lod_points
    if not 0 <= lod < len(levels):
        raise InvalidInputError(
            [FieldError(("query", "lod"), f"level of detail is 0..{len(levels) - 1}")]
        )
    xyz = np.asarray(decode_array(blobs.get(scene.points_hash)), dtype=np.float64)
    rgb = None if scene.colours_hash is None else decode_array(blobs.get(scene.colours_hash))
    keep = downsample_indices(len(xyz), levels[lod])
    colours = None if rgb is None else np.asarray(rgb, dtype=np.uint8)[keep]
    return gzip_bytes(ply_bytes(xyz[keep], colours))
