"""Labelling without HTTP: parts from supervoxels (points in the part frame, as imported
datasets keep them), versioned manuals (no demonstration orphaned or re-paired), folds
(balanced, and never across a stored seed — a property over random histories)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sqlalchemy as sa
from hypothesis import HealthCheck, given
from hypothesis import settings as hypothesis_settings
from hypothesis import strategies as st
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import read_dataset, write_dataset
from robobarista_core.part_frame import part_frame_from_points
from server import models, schemas
from server.blobstore import BlobStore
from server.config import Settings
from server.db import make_engine
from server.errors import ConflictError, InvalidInputError
from server.pointcloud import decode_array
from server.services import catalog, folds, manuals, parts
from server.services.datasets import export_dataset
from server.services.sessions import select_steps, utcnow
from tests.server.conftest import EmptyDatabases
from tests.server.helpers import submit_session
from tests.server.scans import segmented_object


@pytest.fixture
def scanned(db: Session, blobs: BlobStore, settings: Settings) -> models.Object:
    return segmented_object(db, blobs, settings, "obj900")


def _labels(blobs: BlobStore, obj: models.Object) -> np.ndarray:
    assert obj.scene.supervoxels_hash is not None
    return np.asarray(decode_array(blobs.get(obj.scene.supervoxels_hash)))


def _new_part(
    db: Session, blobs: BlobStore, obj: models.Object, *ids: int, **kw: Any
) -> models.Part:
    return parts.create_part(
        db=db,
        blobs=blobs,
        object_id=obj.id,
        body=schemas.PartCreate(supervoxels=list(ids), **kw),
        admin=None,
    )


# -- parts ----------------------------------------------------------------------------------------
def test_a_part_holds_its_supervoxels_points_in_its_part_frame(
    db: Session, blobs: BlobStore, scanned: models.Object
) -> None:
    labels = _labels(blobs, scanned)
    part = _new_part(db, blobs, scanned, 4, 5, label="lever")
    indices = np.flatnonzero(np.isin(labels, [4, 5]))
    np.testing.assert_array_equal(decode_array(blobs.get(part.indices_hash)), indices)
    world = np.asarray(decode_array(blobs.get(scanned.scene.points_hash)))[indices]
    viewpoint = np.asarray(scanned.scene.world_from_sensor)[:3, 3]
    frame = part_frame_from_points(world, viewpoint=viewpoint)
    assert part.frame_origin == list(frame.origin) and part.name == "part_1"
    local = np.asarray(decode_array(blobs.get(part.points_hash)))
    np.testing.assert_allclose(local, frame.points_to_part(world), atol=1e-12)
    np.testing.assert_allclose(local.mean(axis=0), 0, atol=1e-9)  # origin at the centroid
    assert part.n_points == len(indices) and part.supervoxels == [4, 5]
    assert scanned.info["part_poses"]["part_1"]["origin"] == part.frame_origin
    second = _new_part(db, blobs, scanned, 9)
    assert second.name == "part_2" and second.label is None


def test_an_exported_part_reads_back_as_it_was_picked(
    db: Session, blobs: BlobStore, scanned: models.Object, tmp_path: Path
) -> None:
    joint = schemas.JointIn(type="revolute", axis=[0, 0, 2], origin=[0, 0.01, 0], range=[0.5, -0.2])
    part = _new_part(db, blobs, scanned, 7, 8, label="knob", joint=joint)
    assert part.joint == {
        "type": "revolute",
        "axis": [0.0, 0.0, 1.0],
        "origin": [0.0, 0.01, 0.0],
        "range": [-0.2, 0.5],
    }
    manuals.create_manual(
        db=db,
        object_id=scanned.id,
        body=schemas.ManualWrite(
            steps=[schemas.ManualStepIn(part_id=part.id, instruction="Turn the knob")]
        ),
        admin=None,
    )
    write_dataset(export_dataset(db=db, blobs=blobs), tmp_path / "out")
    back = read_dataset(tmp_path / "out").objects["obj900"]
    local = np.asarray(decode_array(blobs.get(part.points_hash)))
    np.testing.assert_allclose(back.parts["part_1"].points.xyz, local, atol=1e-6)
    assert back.parts["part_1"].label == "knob"
    assert back.info["part_poses"]["part_1"]["rotation"] == part.frame_rotation
    assert back.info["joints"]["part_1"] == part.joint
    assert back.manuals[0].steps[0].instruction == "Turn the knob"
    # the whole scan goes with it (the format's scene extension), the part marked in it
    assert back.scene is not None and len(back.scene.points) == scanned.scene.n_points
    np.testing.assert_array_equal(
        back.scene.part_indices["part_1"], decode_array(blobs.get(part.indices_hash))
    )


def test_part_mistakes_are_refused(db: Session, blobs: BlobStore, scanned: models.Object) -> None:
    _new_part(db, blobs, scanned, 3)
    with pytest.raises(ConflictError, match=r"supervoxel\(s\) 3 belong to obj900/part_1"):
        _new_part(db, blobs, scanned, 2, 3)
    n = scanned.scene.n_supervoxels
    assert n is not None
    with pytest.raises(InvalidInputError, match=f"no supervoxel {n + 5}: the scene has {n}"):
        _new_part(db, blobs, scanned, n + 5)
    with pytest.raises(InvalidInputError, match="needs its travel"):
        _new_part(db, blobs, scanned, 11, joint=schemas.JointIn(type="press", axis=[0, 0, -1]))
    with pytest.raises(InvalidInputError, match="must not be zero"):
        _new_part(
            db,
            blobs,
            scanned,
            11,
            joint=schemas.JointIn(type="prismatic", axis=[0, 0, 0], travel=0.1),
        )
    with pytest.raises(InvalidInputError, match="blank"):
        _new_part(db, blobs, scanned, 11, label="   ")
    imported = db.get(models.Object, 1)
    assert imported is not None
    with pytest.raises(ConflictError, match="no supervoxels yet; segment it first"):
        _new_part(db, blobs, imported, 0)


def test_a_used_part_keeps_its_points_and_cannot_be_deleted(
    db: Session, blobs: BlobStore, settings: Settings
) -> None:
    part = db.scalars(sa.select(models.Part).order_by(models.Part.id)).first()
    assert part is not None
    changed = parts.update_part(
        db=db, blobs=blobs, part_id=part.id, body=schemas.PartUpdate(label="dial"), admin=None
    )
    assert changed.label == "dial"
    with pytest.raises(ConflictError, match="are trajectories in its frame"):
        parts.update_part(
            db=db,
            blobs=blobs,
            part_id=part.id,
            body=schemas.PartUpdate(supervoxels=[0]),
            admin=None,
        )
    with pytest.raises(ConflictError, match="is in use"):
        parts.delete_part(db=db, part_id=part.id, admin=None)


def test_an_unused_part_is_repicked_or_deleted(
    db: Session, blobs: BlobStore, scanned: models.Object
) -> None:
    part = _new_part(
        db, blobs, scanned, 1, joint=schemas.JointIn(type="press", axis=[0, 0, -1], travel=0.01)
    )
    before = part.frame_origin
    part = parts.update_part(
        db=db, blobs=blobs, part_id=part.id, body=schemas.PartUpdate(supervoxels=[1, 2]), admin=None
    )
    assert part.supervoxels == [1, 2] and part.frame_origin != before
    assert scanned.info["part_poses"]["part_1"]["origin"] == part.frame_origin
    part = parts.update_part(
        db=db, blobs=blobs, part_id=part.id, body=schemas.PartUpdate(joint=None), admin=None
    )
    assert part.joint is None and "joints" not in scanned.info
    parts.delete_part(db=db, part_id=part.id, admin=None)
    assert db.get(models.Part, part.id) is None and "part_poses" not in scanned.info
    actions = db.scalars(sa.select(models.AuditEntry.action).order_by(models.AuditEntry.id)).all()
    assert actions[-4:] == ["part.create", "part.update", "part.update", "part.delete"]


# -- manuals --------------------------------------------------------------------------------------
def _steps(*pairs: tuple[int, str]) -> schemas.ManualWrite:
    return schemas.ManualWrite(
        steps=[schemas.ManualStepIn(part_id=p, instruction=t) for p, t in pairs]
    )


def test_an_unused_manual_is_edited_in_place(
    db: Session, blobs: BlobStore, scanned: models.Object
) -> None:
    a, b = _new_part(db, blobs, scanned, 1), _new_part(db, blobs, scanned, 2)
    manual = manuals.create_manual(
        db=db,
        object_id=scanned.id,
        body=_steps((a.id, "Lift the lid"), (b.id, "Press it")),
        admin=None,
    )
    assert manual.name == "manual_001" and [s.part_id for s in manual.steps] == [a.id, b.id]
    # reorder, edit, add, delete: one write of the whole list
    saved, versioned = manuals.update_manual(
        db=db,
        manual_id=manual.id,
        body=_steps((b.id, "Press  the button"), (a.id, "Lift the lid"), (a.id, "Close it")),
        admin=None,
    )
    assert not versioned and saved.id == manual.id and saved.version == 1
    assert [(s.position, s.part_id, s.instruction) for s in saved.steps] == [
        (0, b.id, "Press the button"),
        (1, a.id, "Lift the lid"),
        (2, a.id, "Close it"),
    ]
    with pytest.raises(InvalidInputError, match="has no part 424242"):
        manuals.update_manual(db=db, manual_id=manual.id, body=_steps((424242, "x")), admin=None)
    other = db.get(models.Part, 1)
    assert other is not None
    with pytest.raises(InvalidInputError, match="obj900 has no part"):
        manuals.create_manual(db=db, object_id=scanned.id, body=_steps((other.id, "x")), admin=None)
    assert manuals.delete_manual(db=db, manual_id=manual.id, admin=None) == "manual_001 deleted"


def test_editing_a_demonstrated_manual_makes_a_new_version(
    db: Session, blobs: BlobStore, settings: Settings, tmp_path: Path
) -> None:
    old = db.scalars(sa.select(models.Manual).order_by(models.Manual.id)).first()
    assert old is not None
    obj = old.object
    demos_before = {
        d.id: (d.step_id, d.part_id)
        for d in db.scalars(
            sa.select(models.CrowdDemonstration).where(
                models.CrowdDemonstration.object_id == obj.id
            )
        )
    }
    assert demos_before
    steps = [(s.part_id, s.instruction + " Then let go.") for s in old.steps]
    new, versioned = manuals.update_manual(db=db, manual_id=old.id, body=_steps(*steps), admin=None)
    assert versioned and new.id != old.id and new.replaces_id == old.id and new.version == 2
    db.refresh(old)
    assert old.retired and len(old.steps) == len(steps)
    after = {
        d.id: (d.step_id, d.part_id)
        for d in db.scalars(
            sa.select(models.CrowdDemonstration).where(
                models.CrowdDemonstration.object_id == obj.id
            )
        )
    }
    assert after == demos_before  # every demonstration still pairs with the step it was made for
    served = select_steps(db=db, worker_id=10**6, count=1000, target=1000, now=utcnow())
    served_ids = {s.id for s in served}
    assert {s.id for s in new.steps} <= served_ids and not {s.id for s in old.steps} & served_ids
    with pytest.raises(ConflictError, match=f"replaced by {new.name}"):
        manuals.update_manual(db=db, manual_id=old.id, body=_steps(*steps), admin=None)
    # the export keeps both versions; each old demonstration names its manual and step
    write_dataset(export_dataset(db=db, blobs=blobs), tmp_path / "out")
    back = read_dataset(tmp_path / "out").objects[obj.name]
    assert [m.id for m in back.manuals] == [m.name for m in obj.manuals]
    old_steps = {s.id for s in old.steps}
    old_uuids = {
        d.uuid
        for d in db.scalars(
            sa.select(models.CrowdDemonstration).where(
                models.CrowdDemonstration.step_id.in_(old_steps)
            )
        )
    }
    paired = [back.task_of(d).manual_id for d in back.crowd if d.uuid in old_uuids]
    assert paired and set(paired) == {old.name}  # never re-paired with the new version
    assert new.name not in {back.task_of(d).manual_id for d in back.crowd}
    message = manuals.delete_manual(db=db, manual_id=new.id, admin=None)
    assert message == f"{new.name} deleted"


def test_deleting_a_used_manual_retires_it(db: Session) -> None:
    used = db.scalars(sa.select(models.Manual).order_by(models.Manual.id)).first()
    assert used is not None
    message = manuals.delete_manual(db=db, manual_id=used.id, admin=None)
    assert "retired" in message and db.get(models.Manual, used.id) is not None
    with pytest.raises(ConflictError, match="retired already"):
        manuals.delete_manual(db=db, manual_id=used.id, admin=None)


# -- folds ----------------------------------------------------------------------------------------
def crossing_seeds(db: Session) -> list[tuple[int, int, Any, Any]]:
    """Stored seeds whose two objects are not in one fold (must always be empty)."""
    bad = []
    for a in db.scalars(
        sa.select(models.Assignment).where(models.Assignment.seed_source.is_not(None))
    ):
        seed: models.CrowdDemonstration | models.ExpertDemonstration | None = (
            db.get(models.CrowdDemonstration, a.seed_demonstration_id)
            if a.seed_source == "crowd"
            else db.get(models.ExpertDemonstration, a.seed_demonstration_id)
        )
        assert seed is not None
        mine = a.step.manual.object
        if seed.object_id != mine.id and (
            mine.fold_id is None or seed.object.fold_id != mine.fold_id
        ):
            bad.append((a.id, seed.object_id, mine.fold_id, seed.object.fold_id))
    return bad


def test_a_fold_change_is_refused_once_seeds_crossed(db: Session, settings: Settings) -> None:
    submit_session(db, settings, "alice", study="folds")
    pinned = folds.pinned_objects(db=db)
    assert pinned, "the session was seeded from other objects of each fold"
    obj_id = next(iter(pinned))
    obj = db.get(models.Object, obj_id)
    assert obj is not None
    with pytest.raises(
        ConflictError, match=f"{obj.name} stays in fold {obj.fold_id}: seeds already crossed"
    ):
        folds.set_fold(db=db, object_id=obj_id, fold=(obj.fold_id or 0) % 5 + 1, admin=None)
    free = db.scalars(sa.select(models.Object.id).where(models.Object.id.not_in(pinned))).first()
    if free is not None:
        moved = folds.set_fold(db=db, object_id=free, fold=5, admin=None)
        assert moved.fold_id == 5
    assert crossing_seeds(db) == []


def test_balancing_places_new_objects_where_demonstrations_are_fewest(
    db: Session, blobs: BlobStore, settings: Settings
) -> None:
    fresh = [segmented_object(db, blobs, settings, f"obj90{k}") for k in range(2)]
    loads = {f.id: f.demonstrations for f in catalog.list_folds(db=db)}
    moves = folds.balance_folds(db=db, only_unassigned=True, admin=None)
    assert {m.object_id for m in moves} == {o.id for o in fresh}  # the others stay
    assert all(m.before is None for m in moves)
    assert loads[moves[0].after] == min(loads.values())  # the lightest fold
    assert all(o.fold_id is not None for o in fresh)
    # rebalancing everything keeps every fold within one object's demonstrations of another
    folds.balance_folds(db=db, only_unassigned=False, admin=None)
    weights = folds.crowd_counts(db=db)
    per_fold: dict[int, int] = {}
    for obj in db.scalars(sa.select(models.Object)):
        assert obj.fold_id is not None
        per_fold[obj.fold_id] = per_fold.get(obj.fold_id, 0) + weights.get(obj.id, 0)
    assert max(per_fold.values()) - min(per_fold.values()) <= max(weights.values())


OPERATIONS = st.lists(
    st.one_of(
        st.tuples(st.just("session"), st.integers(0, 5)),
        st.tuples(st.just("move"), st.integers(0, 7), st.one_of(st.none(), st.integers(1, 5))),
        st.tuples(st.just("balance"), st.booleans()),
    ),
    min_size=1,
    max_size=8,
)


@pytest.fixture
def fresh_database(databases: EmptyDatabases, template_url: str) -> Iterator[Any]:
    made: list[str] = []

    def new() -> str:
        made.append(databases.new(template=template_url))
        return made[-1]

    yield new
    for url in made:
        databases.drop(url)


@hypothesis_settings(
    max_examples=15, deadline=None, database=None, suppress_health_check=list(HealthCheck)
)
@given(operations=OPERATIONS)
def test_no_stored_seed_ever_crosses_folds(
    operations: list[tuple[Any, ...]], fresh_database: Any, settings: Settings
) -> None:
    """Whatever happens — sessions seeded and submitted, objects moved by hand, folds
    balanced — every seed that came from another object came from the same fold."""
    engine = make_engine(fresh_database())
    try:
        with Session(engine, expire_on_commit=False) as db:
            object_ids = list(db.scalars(sa.select(models.Object.id).order_by(models.Object.id)))
            for k, op in enumerate(operations):
                try:
                    if op[0] == "session":
                        submit_session(db, settings, f"w{op[1]}-{k}", study="folds")
                    elif op[0] == "move":
                        folds.set_fold(db=db, object_id=object_ids[op[1]], fold=op[2], admin=None)
                    else:
                        folds.balance_folds(db=db, only_unassigned=op[1], admin=None)
                except ConflictError:
                    db.rollback()  # refused: a pinned object, or no task left
                assert crossing_seeds(db) == [], op
    finally:
        engine.dispose()
