"""Import a core :class:`Dataset` into the database, and export the database back.

``export_dataset(import_dataset(d))`` equals ``d``: part-frame points and colours are
stored as exact ``.npy`` blobs, trajectories as exact JSON floats, ``info.yaml`` keys
and entry extras verbatim, and every order (objects, folds.json, parts, manuals,
steps, demonstrations) is kept.

The scene of an object is its scan where the dataset has one (the format's scene
extension: the whole appliance in the world frame), each part's indices pointing at
its points in it, and ``info["scene"]`` recording that it is one. Without a scan, the
scene is all the parts' points mapped to the world by ``info["part_poses"]``
(identity where a pose is absent), each part a run of consecutive indices.
"""

from __future__ import annotations

import json
from collections.abc import Collection
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import ColumnElement, func, select, true
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import check_scene, scene_entry
from robobarista_core.dataset.model import (
    Dataset,
    Demonstration,
    Manual,
    ManualStep,
    ObjectRecord,
    Part,
    PointCloud,
    Scene,
)
from robobarista_core.errors import RobobaristaError, TrajectoryError
from robobarista_core.learning.features import training_problem
from robobarista_core.part_frame import PartFrame
from server import models
from server.blobstore import BlobStore
from server.errors import ImportRejectedError
from server.pointcloud import decode_array, encode_array
from server.services import studies
from server.services.folds import not_practice
from server.services.trajectories import trajectory_from_rows, trajectory_rows, unreadable

DATASET_MARKETPLACE = "dataset"
#: The key of an object's ``info`` that says its scene is a scan (``info.yaml``'s own).
SCENE_KEY = "scene"
#: Position of demonstrations submitted on the platform: after every imported one.
SUBMITTED_POSITION = 1_000_000_000


@dataclass(frozen=True)
class ImportSummary:
    objects: int
    parts: int
    steps: int
    crowd_demonstrations: int
    expert_demonstrations: int


def _verbatim_json(value: Any, where: str) -> Any:
    """``value`` if it survives JSON unchanged (so that an export is exact), else refuse."""
    try:
        back = json.loads(json.dumps(value, allow_nan=False))
    except (TypeError, ValueError) as error:
        raise ImportRejectedError(f"{where} cannot be stored as JSON: {error}") from None
    if back != value:
        raise ImportRejectedError(
            f"{where} does not survive JSON unchanged (non-string keys or tuples?); "
            "use string keys and lists"
        )
    return value


def _part_frame(obj: ObjectRecord, part_id: str) -> PartFrame:
    poses = obj.info.get("part_poses")
    if not isinstance(poses, dict) or part_id not in poses:
        return PartFrame.identity()
    pose = poses[part_id]
    try:
        return PartFrame.make(pose["origin"], pose["rotation"])
    except (KeyError, TypeError, ValueError, RobobaristaError) as error:
        raise ImportRejectedError(
            f"{obj.id}: info.yaml part_poses.{part_id} needs origin (3,) and a proper "
            f"rotation (3, 3): {error}"
        ) from None


def _joint(obj: ObjectRecord, part_id: str) -> dict[str, Any] | None:
    joints = obj.info.get("joints")
    joint = joints.get(part_id) if isinstance(joints, dict) else None
    return joint if isinstance(joint, dict) else None


def _worker(db: Session, cache: dict[str, models.Worker], name: str) -> models.Worker:
    if name in cache:
        return cache[name]
    worker = db.scalar(
        select(models.Worker).where(
            models.Worker.marketplace == DATASET_MARKETPLACE, models.Worker.external_id == name
        )
    )
    if worker is None:
        clash = db.scalar(select(models.Worker).where(models.Worker.public_name == name))
        if clash is not None:
            raise ImportRejectedError(f"worker name {name!r} is already used by another worker")
        worker = models.Worker(marketplace=DATASET_MARKETPLACE, external_id=name, public_name=name)
        db.add(worker)
    cache[name] = worker
    return worker


def import_dataset(*, db: Session, blobs: BlobStore, dataset: Dataset) -> ImportSummary:
    """Add every object of ``dataset`` (none may exist yet). The caller commits.

    Raises :class:`ImportRejectedError` naming the object; nothing is added then (the
    caller rolls back; blobs already written are content-addressed and harmless).
    """
    keys = [models.name_key(name) for name in dataset.objects]
    twins = sorted(name for name in dataset.objects if keys.count(models.name_key(name)) > 1)
    if twins:
        raise ImportRejectedError(f"object names that differ only in case: {', '.join(twins)}")
    existing = db.scalars(select(models.Object.name).where(models.Object.name_key.in_(keys))).all()
    if existing:
        raise ImportRejectedError(
            f"objects already in the database: {', '.join(sorted(existing))} (names ignore case)"
        )
    for fold in sorted(set(dataset.folds.values())):
        if db.get(models.Fold, fold) is None:
            db.add(models.Fold(id=fold))
    base = db.scalar(select(func.coalesce(func.max(models.Object.position), -1))) or -1
    fold_order = {oid: k for k, oid in enumerate(dataset.folds)}
    workers: dict[str, models.Worker] = {}
    counts = [0, 0, 0, 0]
    for k, (oid, obj) in enumerate(dataset.objects.items()):
        info = _verbatim_json(obj.info, f"{oid}: info.yaml")
        if SCENE_KEY in info:
            raise ImportRejectedError(f"{oid}: info may not hold {SCENE_KEY!r}; set the scene")
        frames = {pid: _part_frame(obj, pid) for pid in obj.parts}
        if obj.scene is not None:
            try:
                check_scene(obj, obj.scene)
            except RobobaristaError as error:
                raise ImportRejectedError(str(error)) from None
            info = {**info, SCENE_KEY: scene_entry(oid)}
        scene = _scene_of(obj, frames)
        xyz, rgb = scene.points.xyz, scene.points.rgb
        scene_row = models.Scene(
            points_hash=blobs.put(encode_array(xyz)),
            colours_hash=None if rgb is None else blobs.put(encode_array(rgb)),
            n_points=len(xyz),
        )
        kind = obj.info.get("kind")
        row = models.Object(
            name=oid,
            position=base + 1 + k,
            fold_id=dataset.folds.get(oid),
            fold_position=fold_order.get(oid),
            scene=scene_row,
            kind=kind if isinstance(kind, str) else None,
            info=info,
        )
        db.add(row)
        parts: dict[str, models.Part] = {}
        for j, (pid, part) in enumerate(obj.parts.items()):
            n = len(part.points)
            frame = frames[pid]
            parts[pid] = models.Part(
                object=row,
                name=pid,
                position=j,
                label=part.label,
                indices_hash=blobs.put(encode_array(scene.part_indices[pid])),
                points_hash=blobs.put(encode_array(part.points.xyz)),
                colours_hash=None
                if part.points.rgb is None
                else blobs.put(encode_array(part.points.rgb)),
                n_points=n,
                frame_origin=list(frame.origin),
                frame_rotation=[list(r) for r in frame.rotation],
                joint=_joint(obj, pid),
            )
            db.add(parts[pid])
        steps: dict[tuple[str, int], models.ManualStep] = {}
        for j, manual in enumerate(obj.manuals):
            mrow = models.Manual(object=row, name=manual.id, position=j)
            db.add(mrow)
            for s, step in enumerate(manual.steps):
                steps[(manual.id, s)] = models.ManualStep(
                    manual=mrow, position=s, part=parts[step.part_id], instruction=step.instruction
                )
                db.add(steps[(manual.id, s)])
        for source, demos in (("crowd", obj.crowd), ("expert", obj.expert)):
            for j, demo in enumerate(demos):
                where = f"{oid}: {source} demonstration {demo.uuid}"
                extra = _verbatim_json(demo.extra, where)
                try:
                    key = obj.task_of(demo)
                    step_row: models.ManualStep | None = steps[(key.manual_id, key.step)]
                except RobobaristaError:
                    step_row = None  # a part that no manual step uses
                common: dict[str, Any] = {
                    "uuid": demo.uuid,
                    "object": row,
                    "part": parts[demo.part_id],
                    "step": step_row,
                    "names_step": demo.manual_id is not None,
                    "position": j,
                    "waypoints": trajectory_rows(demo.trajectory),
                    "extra": extra,
                }
                if source == "crowd":
                    worker = (
                        None if demo.worker_id is None else _worker(db, workers, demo.worker_id)
                    )
                    db.add(models.CrowdDemonstration(**common, worker=worker))
                else:
                    db.add(models.ExpertDemonstration(**common, expert_name=demo.worker_id))
                counts[2 if source == "crowd" else 3] += 1
        counts[0] += len(obj.parts)
        counts[1] += len(steps)
    db.flush()
    return ImportSummary(len(dataset.objects), counts[0], counts[1], counts[2], counts[3])


def _scene_of(obj: ObjectRecord, frames: dict[str, PartFrame]) -> Scene:
    """The object's scan, or else the union of its parts in the world."""
    if obj.scene is not None:
        return obj.scene
    world = [frames[pid].points_to_world(p.points.xyz) for pid, p in obj.parts.items()]
    coloured = all(p.points.rgb is not None for p in obj.parts.values())
    rgb = np.concatenate([p.points.rgb for p in obj.parts.values()]) if coloured else None
    indices: dict[str, NDArray[np.int64]] = {}
    offset = 0
    for pid, part in obj.parts.items():
        indices[pid] = np.arange(offset, offset + len(part.points))
        offset += len(part.points)
    try:
        return Scene.make(PointCloud.make(np.concatenate(world, axis=0), rgb), indices)
    except RobobaristaError as error:
        raise ImportRejectedError(f"{obj.id}: {error}") from None


def _cloud(blobs: BlobStore, points_hash: str, colours_hash: str | None) -> PointCloud:
    xyz = decode_array(blobs.get(points_hash))
    rgb = None if colours_hash is None else decode_array(blobs.get(colours_hash))
    return PointCloud.make(xyz, rgb)


@dataclass(frozen=True)
class Exported:
    """A dataset read from the database, and the rows of its demonstrations."""

    dataset: Dataset
    crowd_ids: list[int]
    expert_ids: list[int]
    #: Demonstrations left out, with why: ``{"source", "demonstration" (id), "reason"}``.
    skipped: list[dict[str, Any]] = field(default_factory=list)


def export_selection(
    *,
    db: Session,
    blobs: BlobStore,
    include_rejected: bool = False,
    fold: int | None = None,
    crowd_ids: Collection[int] | None = None,
    experts: bool | Collection[int] = True,
    study_id: int | None = None,
    trainable_only: bool = False,
) -> Exported:
    """The database as a core :class:`Dataset`: every object with parts (a scene still
    being labelled has none yet), or only ``fold``'s, with their parts and manuals, and
    a selection of demonstrations (tutorial submissions are always left out).

    Crowd demonstrations: the accepted ones (and the rejected ones with
    ``include_rejected``), or exactly those of ``crowd_ids`` whatever their review.
    Expert demonstrations: all, none (``experts=False``) or those of the ids given.
    With ``study_id``: the objects of the study's tasks, the crowd demonstrations of its
    sessions and the expert ones of its tasks.

    A stored demonstration that the core cannot read back is left out and listed in
    ``skipped`` with the reason; with ``trainable_only``, so is one that a model cannot
    learn from (:func:`~robobarista_core.learning.features.training_problem`).
    """
    objects: dict[str, ObjectRecord] = {}
    fold_order: list[tuple[int, str, int]] = []
    query = select(models.Object).order_by(models.Object.position, models.Object.id)
    crowd_only: ColumnElement[bool] = true()
    experts_only: ColumnElement[bool] = true()
    if study_id is not None:
        steps = studies.study_steps(db=db, study_id=study_id)
        query = query.where(
            models.Object.id.in_(
                select(models.Manual.object_id)
                .join(models.ManualStep, models.ManualStep.manual_id == models.Manual.id)
                .where(models.ManualStep.id.in_(steps))
            )
        )
        crowd_only = studies.study_filter(db=db, study_id=study_id, source="crowd")
        experts_only = studies.study_filter(db=db, study_id=study_id, source="expert")
    if fold is not None:
        query = query.where(models.Object.fold_id == fold)
    steps_by_id: dict[int, tuple[str, int]] = {}
    parts_by_id: dict[int, str] = {}
    by_object_id: dict[int, ObjectRecord] = {}
    for row in db.scalars(query).all():
        if not row.parts:
            continue
        parts: dict[str, Part] = {}
        for part in row.parts:
            parts[part.name] = Part(
                part.name, _cloud(blobs, part.points_hash, part.colours_hash), part.label
            )
            parts_by_id[part.id] = part.name
        manuals: list[Manual] = []
        for manual in row.manuals:
            manuals.append(
                Manual(manual.name, [ManualStep(s.part.name, s.instruction) for s in manual.steps])
            )
            for s in manual.steps:
                steps_by_id[s.id] = (manual.name, s.position)
        info = dict(row.info)
        scene = None
        if info.pop(SCENE_KEY, None) is not None:
            indices = {p.name: decode_array(blobs.get(p.indices_hash)) for p in row.parts}
            cloud = _cloud(blobs, row.scene.points_hash, row.scene.colours_hash)
            scene = Scene.make(cloud, indices)
        record = ObjectRecord(id=row.name, parts=parts, manuals=manuals, info=info, scene=scene)
        objects[row.name] = record
        by_object_id[row.id] = record
        if row.fold_id is not None:
            position = row.fold_position if row.fold_position is not None else 1 << 30
            fold_order.append((position, row.name, row.fold_id))
    crowd = db.execute(
        select(models.CrowdDemonstration, models.Worker.public_name)
        .outerjoin(models.Worker, models.CrowdDemonstration.worker_id == models.Worker.id)
        .outerjoin(
            models.Assignment, models.CrowdDemonstration.assignment_id == models.Assignment.id
        )
        .where(not_practice(), models.CrowdDemonstration.object_id.in_(by_object_id))
        .where(
            true()
            if crowd_ids is not None or include_rejected
            else models.CrowdDemonstration.review == "accepted",
            crowd_only,
        )
        .order_by(models.CrowdDemonstration.position, models.CrowdDemonstration.id)
    ).all()
    skipped: list[dict[str, Any]] = []

    def usable(
        row: models.CrowdDemonstration | models.ExpertDemonstration,
        source: str,
        worker_name: str | None,
    ) -> Demonstration | None:
        try:
            demonstration = _demonstration(
                row, source, worker_name, parts_by_id, steps_by_id, by_object_id
            )
        except TrajectoryError as error:
            problem: str | None = unreadable(error)
        else:
            problem = training_problem(demonstration.trajectory) if trainable_only else None
        if problem is None:
            return demonstration
        skipped.append({"source": source, "demonstration": row.id, "reason": problem})
        return None

    wanted = None if crowd_ids is None else set(crowd_ids)
    chosen_crowd: list[int] = []
    for demo, worker_name in crowd:
        if wanted is not None and demo.id not in wanted:
            continue
        kept = usable(demo, "crowd", worker_name)
        if kept is None:
            continue
        chosen_crowd.append(demo.id)
        by_object_id[demo.object_id].crowd.append(kept)
    chosen_experts: list[int] = []
    if experts is not False:
        wanted = None if experts is True else set(experts)
        rows_experts = db.scalars(
            select(models.ExpertDemonstration)
            .where(models.ExpertDemonstration.object_id.in_(by_object_id), experts_only)
            .order_by(models.ExpertDemonstration.position, models.ExpertDemonstration.id)
        ).all()
        for expert in rows_experts:
            if wanted is not None and expert.id not in wanted:
                continue
            kept = usable(expert, "expert", expert.expert_name)
            if kept is None:
                continue
            chosen_experts.append(expert.id)
            by_object_id[expert.object_id].expert.append(kept)
    folds = {name: fold for _, name, fold in sorted(fold_order)}
    return Exported(Dataset(objects=objects, folds=folds), chosen_crowd, chosen_experts, skipped)


def export_dataset(
    *,
    db: Session,
    blobs: BlobStore,
    include_rejected: bool = False,
    fold: int | None = None,
    study_id: int | None = None,
) -> Dataset:
    """The database as a core :class:`Dataset`: tutorial submissions left out, rejected
    crowd demonstrations too unless ``include_rejected``; only ``fold``'s objects when
    given; with ``study_id`` the objects of the study's tasks, the crowd demonstrations
    of its sessions and the expert ones of its tasks; objects without parts yet (a scene
    still being labelled) are not in it."""
    return export_selection(
        db=db, blobs=blobs, include_rejected=include_rejected, fold=fold, study_id=study_id
    ).dataset


def _demonstration(
    demo: models.CrowdDemonstration | models.ExpertDemonstration,
    source: str,
    worker_name: str | None,
    parts_by_id: dict[int, str],
    steps_by_id: dict[int, tuple[str, int]],
    objects: dict[int, ObjectRecord],
) -> Demonstration:
    manual_id: str | None = None
    step: int | None = None
    if demo.names_step and demo.step_id is not None:
        manual_id, step = steps_by_id[demo.step_id]
    return Demonstration(
        uuid=demo.uuid,
        object_id=objects[demo.object_id].id,
        part_id=parts_by_id[demo.part_id],
        trajectory=trajectory_from_rows(demo.waypoints),
        source="crowd" if source == "crowd" else "expert",
        worker_id=worker_name,
        manual_id=manual_id,
        step=step,
        extra=dict(demo.extra),
    )
