"""Parts picked from a scene's supervoxels: their points, part frame, label and joint.

A part's points are the scene points of its supervoxels; its frame is the core's
:func:`~robobarista_core.part_frame.part_frame_from_points` of them (the viewpoint is
the scan's sensor in the world); its point cloud is stored in that frame, exactly as an
imported dataset's parts are, and the frame and joint go into the object's ``info``
(``part_poses``, ``joints``) as the dataset format carries them, so that an export and a
re-import give the same part.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from robobarista_core.part_frame import PartFrame, part_frame_from_points
from server import models, schemas
from server.blobstore import BlobStore
from server.errors import ConflictError, FieldError, InvalidInputError
from server.pointcloud import decode_array, encode_array
from server.services import audit
from server.services.rows import get_row, next_position

PART_NAME = re.compile(r"^part_(\d+)$")


def get_part(*, db: Session, part_id: int) -> models.Part:
    return get_row(db, models.Part, part_id, "part")


def joint_json(joint: schemas.JointIn) -> dict[str, Any]:
    """The joint as the dataset's ``info.yaml`` ``joints`` entry (axis of unit length)."""
    axis = np.asarray(joint.axis, dtype=np.float64)
    norm = float(np.linalg.norm(axis))
    where = ("body", "joint")
    errors = []
    if norm < 1e-9:
        errors.append(FieldError((*where, "axis"), "the axis must not be zero"))
    if joint.type == "revolute":
        if joint.range is None:
            errors.append(FieldError((*where, "range"), "a revolute joint needs its range (rad)"))
        elif not all(abs(v) <= 2 * math.pi for v in joint.range):
            errors.append(FieldError((*where, "range"), "within ±2π radians"))
    elif joint.travel is None:
        errors.append(FieldError((*where, "travel"), f"a {joint.type} joint needs its travel (m)"))
    elif not 0 < abs(joint.travel) <= 1.0:
        errors.append(FieldError((*where, "travel"), "a travel of up to 1 m, not zero"))
    if errors:
        raise InvalidInputError(errors)
    entry: dict[str, Any] = {
        "type": joint.type,
        "axis": (axis / norm).tolist(),
        "origin": [float(v) for v in joint.origin],
    }
    if joint.type == "revolute":
        assert joint.range is not None
        entry["range"] = sorted(float(v) for v in joint.range)
    else:
        entry["travel"] = float(joint.travel or 0.0)
    return entry


def _label(label: str | None) -> str | None:
    if label is None:
        return None
    text = " ".join(label.split())
    if not text:
        raise InvalidInputError([FieldError(("body", "label"), "a label must not be blank")])
    return text


def _indices(
    db: Session, blobs: BlobStore, obj: models.Object, chosen: list[int], part_id: int | None
) -> NDArray[np.int64]:
    """The scene points of supervoxels ``chosen``; none may be another part's already."""
    scene = obj.scene
    if scene.supervoxels_hash is None or scene.n_supervoxels is None:
        raise ConflictError(f"the scene of {obj.name} has no supervoxels yet; segment it first")
    wanted = sorted(set(chosen))
    missing = [s for s in wanted if s >= scene.n_supervoxels]
    if missing:
        raise InvalidInputError(
            [
                FieldError(
                    ("body", "supervoxels"),
                    f"no supervoxel {missing[0]}: the scene has {scene.n_supervoxels} (0.."
                    f"{scene.n_supervoxels - 1})",
                )
            ]
        )
    labels = np.asarray(decode_array(blobs.get(scene.supervoxels_hash)), dtype=np.int64)
    indices = np.flatnonzero(np.isin(labels, wanted)).astype(np.int64)
    others = db.scalars(
        select(models.Part)
        .join(models.Object, models.Part.object_id == models.Object.id)
        .where(models.Object.scene_id == scene.id)
    ).all()
    for other in others:
        if other.id == part_id:
            continue
        theirs = np.asarray(decode_array(blobs.get(other.indices_hash)), dtype=np.int64)
        shared = np.intersect1d(theirs, indices)
        if len(shared):
            taken = sorted(set(labels[shared].tolist()))
            raise ConflictError(
                f"supervoxel(s) {', '.join(map(str, taken[:10]))} belong to "
                f"{other.object.name}/{other.name} already"
            )
    return indices


def _geometry(
    blobs: BlobStore, scene: models.Scene, indices: NDArray[np.int64]
) -> tuple[PartFrame, NDArray[np.float64], NDArray[np.uint8] | None]:
    xyz = np.asarray(decode_array(blobs.get(scene.points_hash)), dtype=np.float64)[indices]
    transform = scene.world_from_sensor
    viewpoint = (0.0, 0.0, 0.0) if transform is None else np.asarray(transform)[:3, 3]
    frame = part_frame_from_points(xyz, viewpoint=viewpoint)
    rgb = None
    if scene.colours_hash is not None:
        rgb = np.asarray(decode_array(blobs.get(scene.colours_hash)), dtype=np.uint8)[indices]
    return frame, frame.points_to_part(xyz), rgb


def _set_geometry(
    blobs: BlobStore, part: models.Part, scene: models.Scene, indices: NDArray[np.int64]
) -> None:
    frame, local, rgb = _geometry(blobs, scene, indices)
    part.indices_hash = blobs.put(encode_array(indices))
    part.points_hash = blobs.put(encode_array(local))
    part.colours_hash = None if rgb is None else blobs.put(encode_array(rgb))
    part.n_points = len(indices)
    part.frame_origin = list(frame.origin)
    part.frame_rotation = [list(r) for r in frame.rotation]


def _write_info(obj: models.Object, part: models.Part) -> None:
    """The part's frame and joint in the object's info (the dataset's ``info.yaml``)."""
    info = dict(obj.info)
    poses = dict(info.get("part_poses") or {})
    poses[part.name] = {
        "origin": list(part.frame_origin),
        "rotation": [list(r) for r in part.frame_rotation],
    }
    info["part_poses"] = poses
    joints = dict(info.get("joints") or {})
    if part.joint is None:
        joints.pop(part.name, None)
    else:
        joints[part.name] = part.joint
    if joints:
        info["joints"] = joints
    else:
        info.pop("joints", None)
    obj.info = info


def _next_name(obj: models.Object) -> str:
    used = [int(m.group(1)) for p in obj.parts if (m := PART_NAME.match(p.name))]
    return f"part_{max(used, default=0) + 1}"


def _snapshot(part: models.Part) -> dict[str, Any]:
    return {
        "name": part.name,
        "label": part.label,
        "points": part.n_points,
        "supervoxels": len(part.supervoxels or []),
        "joint": part.joint,
    }


def create_part(
    *,
    db: Session,
    blobs: BlobStore,
    object_id: int,
    body: schemas.PartCreate,
    admin: models.Admin | None,
) -> models.Part:
    """A new part of ``object_id`` from supervoxels of its scene (commits)."""
    obj = get_row(db, models.Object, object_id, "object")
    joint = None if body.joint is None else joint_json(body.joint)
    label = _label(body.label)
    indices = _indices(db, blobs, obj, body.supervoxels, None)
    part = models.Part(
        object=obj,
        name=_next_name(obj),
        position=next_position(db, models.Part.position, models.Part.object_id == obj.id),
        label=label,
        joint=joint,
        supervoxels=sorted(set(body.supervoxels)),
    )
    _set_geometry(blobs, part, obj.scene, indices)
    db.add(part)
    db.flush()
    _write_info(obj, part)
    audit.record(
        db=db, admin=admin, action="part.create", target=f"part:{part.id}", after=_snapshot(part)
    )
    db.commit()
    return part


def part_uses(*, db: Session, part_id: int) -> dict[str, int]:
    """What holds on to a part: its demonstrations, assignments and manual steps."""
    steps = select(models.ManualStep.id).where(models.ManualStep.part_id == part_id)
    count = func.count()
    return {
        "crowd demonstration(s)": db.scalar(
            select(count).where(models.CrowdDemonstration.part_id == part_id)
        )
        or 0,
        "expert demonstration(s)": db.scalar(
            select(count).where(models.ExpertDemonstration.part_id == part_id)
        )
        or 0,
        "assignment(s)": db.scalar(
            select(count).select_from(models.Assignment).where(models.Assignment.step_id.in_(steps))
        )
        or 0,
        "manual step(s)": db.scalar(select(count).select_from(steps.subquery())) or 0,
    }


def _in_use(uses: dict[str, int], *kinds: str) -> str | None:
    held = [f"{uses[k]} {k}" for k in kinds if uses[k]]
    return ", ".join(held) if held else None


def update_part(
    *,
    db: Session,
    blobs: BlobStore,
    part_id: int,
    body: schemas.PartUpdate,
    admin: models.Admin | None,
) -> models.Part:
    """Change a part's label, joint or supervoxels (only the fields given; commits).

    Its points (hence its frame) cannot change once demonstrations or assignments use it:
    they are trajectories in that frame.
    """
    part = get_part(db=db, part_id=part_id)
    before = _snapshot(part)
    given = body.model_fields_set
    if "label" in given:
        part.label = _label(body.label)
    if "joint" in given:
        part.joint = None if body.joint is None else joint_json(body.joint)
    if "supervoxels" in given and body.supervoxels is not None:
        held = _in_use(
            part_uses(db=db, part_id=part_id),
            "crowd demonstration(s)",
            "expert demonstration(s)",
            "assignment(s)",
        )
        if held:
            raise ConflictError(
                f"{part.name}'s points cannot change: {held} are trajectories in its frame"
            )
        indices = _indices(db, blobs, part.object, body.supervoxels, part.id)
        part.supervoxels = sorted(set(body.supervoxels))
        _set_geometry(blobs, part, part.object.scene, indices)
    _write_info(part.object, part)
    audit.record(
        db=db,
        admin=admin,
        action="part.update",
        target=f"part:{part.id}",
        before=before,
        after=_snapshot(part),
    )
    db.commit()
    return part


def delete_part(*, db: Session, part_id: int, admin: models.Admin | None) -> None:
    """Delete a part that nothing uses (commits)."""
    part = get_part(db=db, part_id=part_id)
    uses = part_uses(db=db, part_id=part_id)
    held = _in_use(uses, *uses)
    if held:
        raise ConflictError(f"{part.name} is in use ({held}); it cannot be deleted")
    obj = part.object
    info = dict(obj.info)
    for key in ("part_poses", "joints", "part_labels"):
        if isinstance(info.get(key), dict):
            rest = {k: v for k, v in info[key].items() if k != part.name}
            if rest:
                info[key] = rest
            else:
                info.pop(key)
    obj.info = info
    audit.record(
        db=db, admin=admin, action="part.delete", target=f"part:{part.id}", before=_snapshot(part)
    )
    db.delete(part)
    db.commit()
