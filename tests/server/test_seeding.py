"""Seeding never crosses folds: the pure rule, and whole sessions over random datasets."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import hypothesis.strategies as st
import numpy as np
import pytest
import sqlalchemy as sa
from hypothesis import HealthCheck, given, settings
from sqlalchemy.orm import Session

from robobarista_core.dataset.model import (
    Dataset,
    Demonstration,
    Manual,
    ManualStep,
    ObjectRecord,
    Part,
    PointCloud,
)
from robobarista_core.trajectory import Trajectory
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.db import make_engine
from server.errors import ConflictError
from server.services.datasets import import_dataset
from server.services.seeding import SeedCandidate, seed_trajectory_for
from server.services.sessions import Entry, start_session
from tests.server.conftest import EmptyDatabases, make_settings

FOLDS = st.one_of(st.none(), st.integers(1, 3))
LABELS = st.sampled_from([None, "knob", "lever", "button"])

candidates_strategy = st.lists(
    st.builds(
        SeedCandidate,
        source=st.sampled_from(["crowd", "expert"]),
        demonstration_id=st.integers(1, 50),
        object_id=st.integers(1, 6),
        fold=FOLDS,
        step_id=st.integers(1, 10),
        part_label=LABELS,
    ),
    max_size=20,
)


@given(
    candidates=candidates_strategy,
    object_id=st.integers(1, 6),
    fold=FOLDS,
    step_id=st.integers(1, 10),
    label=LABELS,
    key=st.text(max_size=10),
)
def test_seed_trajectory_for_never_crosses_folds(
    candidates: list[SeedCandidate],
    object_id: int,
    fold: int | None,
    step_id: int,
    label: str | None,
    key: str,
) -> None:
    # The candidates' folds must agree with their objects, as in a database.
    fold_of = {c.object_id: c.fold for c in candidates}
    fold_of[object_id] = fold
    pool = [
        SeedCandidate(
            c.source, c.demonstration_id, c.object_id, fold_of[c.object_id], c.step_id, c.part_label
        )
        for c in candidates
    ]
    choice = seed_trajectory_for(
        object_id=object_id,
        fold=fold,
        step_id=step_id,
        part_label=label,
        candidates=pool,
        key=key,
    )
    again = seed_trajectory_for(
        object_id=object_id,
        fold=fold,
        step_id=step_id,
        part_label=label,
        candidates=pool,
        key=key,
    )
    assert again == choice
    others = [c for c in pool if fold is not None and c.fold == fold and c.object_id != object_id]
    own = [c for c in pool if c.object_id == object_id]
    if choice.candidate is None:
        assert choice.case == "default" and not others and not own
        return
    assert choice.candidate.fold == fold
    assert choice.candidate in pool
    if choice.case == "other_object_same_fold":
        assert choice.candidate.object_id != object_id
        alike = [c for c in others if label is not None and c.part_label == label]
        assert not alike or choice.candidate.part_label == label
    else:
        assert not others and choice.candidate.object_id == object_id
        if choice.case == "crowd_same_object":
            assert not [c for c in own if c.source == "expert"]
        else:
            assert choice.case == "expert_same_object" and choice.candidate.source == "expert"


def _trajectory(draw: st.DrawFn) -> Trajectory:
    xyz = draw(st.lists(st.floats(-0.2, 0.2), min_size=6, max_size=6))
    return Trajectory([0, 0], np.reshape(xyz, (2, 3)), [[0, 0, 0, 1], [0, 0, 0, 1]])


@st.composite
def datasets(draw: st.DrawFn) -> Dataset:
    objects: dict[str, ObjectRecord] = {}
    folds: dict[str, int] = {}
    for k in range(draw(st.integers(1, 6))):
        oid = f"obj{k + 1:03d}"
        parts = {
            f"part_{j + 1}": Part(
                f"part_{j + 1}", PointCloud.make(np.full((2, 3), 0.01 * j)), draw(LABELS)
            )
            for j in range(draw(st.integers(1, 2)))
        }
        steps = [ManualStep(pid, f"operate {pid}") for pid in parts]
        obj = ObjectRecord(oid, parts, [Manual("manual_001", steps)])
        for pid in parts:
            for n in range(draw(st.integers(0, 2))):
                obj.crowd.append(Demonstration(f"c{pid}{n}", oid, pid, _trajectory(draw)))
            if draw(st.booleans()):
                obj.expert.append(
                    Demonstration(f"e{pid}", oid, pid, _trajectory(draw), source="expert")
                )
        objects[oid] = obj
        fold = draw(FOLDS)
        if fold is not None:
            folds[oid] = fold
    return Dataset(objects, folds)


@pytest.fixture
def property_db(databases: EmptyDatabases, empty_template_url: str) -> Iterator[sa.Engine]:
    url = databases.new(template=empty_template_url)
    engine = make_engine(url)
    yield engine
    engine.dispose()
    databases.drop(url)


def _reset(engine: sa.Engine) -> None:
    with engine.begin() as connection:
        for table in reversed(models.Base.metadata.sorted_tables):
            connection.execute(table.delete())


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(dataset=datasets(), workers=st.integers(1, 4))
def test_sessions_never_seed_across_folds(
    property_db: sa.Engine, tmp_path: Path, blob_dir: Path, dataset: Dataset, workers: int
) -> None:
    _reset(property_db)
    config: Settings = make_settings(
        tmp_path,
        "sqlite://",
        blob_dir,
        assignments_per_session=3,
        target_demonstrations_per_task=3,
    )
    with Session(property_db, expire_on_commit=False) as db:
        import_dataset(db=db, blobs=BlobStore(blob_dir), dataset=dataset)
        db.commit()
        for w in range(workers):
            # ConflictError: every step is at its target already
            with contextlib.suppress(ConflictError):
                start_session(db=db, settings=config, entry=Entry("invite", f"w{w}", None, "s"))
        fold_of = {o.id: o.fold_id for o in db.scalars(sa.select(models.Object))}
        for a in db.scalars(sa.select(models.Assignment)):
            obj = a.step.manual.object
            if a.seed_demonstration_id is None:
                assert a.seed_case == "default"
                continue
            seed: models.CrowdDemonstration | models.ExpertDemonstration | None
            if a.seed_source == "crowd":
                seed = db.get(models.CrowdDemonstration, a.seed_demonstration_id)
            else:
                seed = db.get(models.ExpertDemonstration, a.seed_demonstration_id)
            assert seed is not None
            assert fold_of[seed.object_id] == obj.fold_id, "seeding crossed folds"
            if obj.fold_id is None or a.seed_case != "other_object_same_fold":
                assert seed.object_id == obj.id
            else:
                assert seed.object_id != obj.id
            assert a.seed_trajectory == seed.waypoints
