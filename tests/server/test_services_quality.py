"""Quality without HTTP: the consensus and DTW-MT are the core's, rejected demonstrations
never shape the consensus, the cache recomputes exactly the tasks that changed; workers'
medians, unchanged seeds and gold scores; reviews and flags."""

from __future__ import annotations

import statistics

import pytest
import sqlalchemy as sa
from sqlalchemy.orm import Session

from robobarista_core.dtw import consensus_trajectory, dtw_mt
from server import models, schemas
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import InvalidInputError, NotFoundError
from server.services import quality
from server.services.datasets import export_dataset
from server.services.trajectories import trajectory_from_rows
from tests.server.helpers import submit_session


def _owner(db: Session) -> models.Admin:
    admin = models.Admin(username="reviewer", password_hash="x", role="owner")
    db.add(admin)
    db.commit()
    return admin


def _trajectories(db: Session, step_id: int, review: str | None = "accepted") -> dict[int, object]:
    query = sa.select(models.CrowdDemonstration).where(models.CrowdDemonstration.step_id == step_id)
    if review is not None:
        query = query.where(models.CrowdDemonstration.review == review)
    return {d.id: trajectory_from_rows(d.waypoints) for d in db.scalars(query)}


def test_consensus_and_distances_are_the_cores(db: Session) -> None:
    cache = quality.QualityCache()
    tasks = quality.tasks_quality(db=db, cache=cache)
    assert tasks and all(t.consensus_id is not None for t in tasks if t.demonstrations)
    for task in tasks[:6]:
        demos = _trajectories(db, task.step_id)
        ids = sorted(demos)
        expected = consensus_trajectory([demos[i] for i in ids])  # type: ignore[misc]
        assert demos[task.consensus_id] == expected  # type: ignore[index]
        others = [i for i in ids if i != task.consensus_id]
        if not others:
            assert task.median_dtw_mt is None
            continue
        distances = [dtw_mt(demos[task.consensus_id], demos[i]) for i in others]  # type: ignore[index,arg-type]
        assert task.median_dtw_mt == pytest.approx(statistics.median(distances), rel=1e-9)


def test_gold_tasks_score_against_the_expert(
    db: Session, blobs: BlobStore, settings: Settings
) -> None:
    cache = quality.QualityCache()
    task = next(t for t in quality.tasks_quality(db=db, cache=cache) if t.gold)
    detail = quality.task_quality(
        db=db, blobs=blobs, settings=settings, cache=cache, step_id=task.step_id
    )
    expert = trajectory_from_rows(
        db.get(models.ExpertDemonstration, detail.experts[0].id).waypoints  # type: ignore[union-attr]
    )
    for demo in detail.demonstrations:
        mine = trajectory_from_rows(db.get(models.CrowdDemonstration, demo.id).waypoints)  # type: ignore[union-attr]
        assert demo.dtw_mt_to_expert == pytest.approx(dtw_mt(expert, mine), rel=1e-9)
    assert sum(d.consensus for d in detail.demonstrations) == 1
    assert len(detail.part.points) > 0 and detail.scene_id >= 1
    with pytest.raises(NotFoundError, match="no task"):
        quality.task_quality(db=db, blobs=blobs, settings=settings, cache=cache, step_id=424242)


def test_a_rejected_demonstration_leaves_the_consensus_but_keeps_its_distance(db: Session) -> None:
    owner = _owner(db)
    cache = quality.QualityCache()
    task = max(quality.tasks_quality(db=db, cache=cache), key=lambda t: t.demonstrations)
    assert task.consensus_id is not None and task.demonstrations >= 3
    quality.review_demonstration(
        db=db,
        demonstration_id=task.consensus_id,
        body=schemas.ReviewIn(review="rejected", reason="the wrong part"),
        admin=owner,
    )
    after = next(t for t in quality.tasks_quality(db=db, cache=cache) if t.step_id == task.step_id)
    assert after.consensus_id != task.consensus_id and after.rejected == 1
    assert after.demonstrations == task.demonstrations - 1
    rest = _trajectories(db, task.step_id)
    ids = sorted(rest)
    assert rest[after.consensus_id] == consensus_trajectory([rest[i] for i in ids])  # type: ignore[index,misc]
    distances = quality.snapshot(db=db, cache=cache).tasks[task.step_id].to_consensus
    assert task.consensus_id in distances and distances[task.consensus_id] > 0
    demo = db.get(models.CrowdDemonstration, task.consensus_id)
    assert demo is not None and demo.review_reason == "the wrong part"
    assert demo.reviewed_by == owner.id and demo.reviewed_at is not None


def test_the_cache_recomputes_exactly_the_tasks_that_changed(
    db: Session, settings: Settings
) -> None:
    cache = quality.QualityCache()
    n = len(quality.snapshot(db=db, cache=cache).tasks)
    assert cache.computed == n
    quality.workers_quality(db=db, cache=cache)
    quality.tasks_quality(db=db, cache=cache)
    assert cache.computed == n  # nothing changed: nothing computed
    session = submit_session(db, settings, "cache-worker", study="quality")
    tasks = {a.step_id for a in session.assignments if a.kind == "task"}
    quality.tasks_quality(db=db, cache=cache)
    assert cache.computed == n + len(tasks)  # the tutorial is practice: not a change
    owner = _owner(db)
    one = next(iter(session.assignments[1:]))
    demo = db.scalar(
        sa.select(models.CrowdDemonstration).where(
            models.CrowdDemonstration.assignment_id == one.id
        )
    )
    assert demo is not None
    quality.review_demonstration(
        db=db,
        demonstration_id=demo.id,
        body=schemas.ReviewIn(review="rejected", reason="lazy"),
        admin=owner,
    )
    quality.tasks_quality(db=db, cache=cache)
    assert cache.computed == n + len(tasks) + 1


def test_a_workers_row(db: Session, settings: Settings) -> None:
    session = submit_session(
        db, settings, "half-lazy", study="quality", keep_seed=frozenset({1, 2})
    )
    cache = quality.QualityCache()
    row = next(w for w in quality.workers_quality(db=db, cache=cache) if w.id == session.worker_id)
    tasks = [a for a in session.assignments if a.kind == "task"]
    assert row.demonstrations == len(tasks) and row.rejected == 0
    assert row.unchanged_seed_share == pytest.approx(2 / len(tasks))
    assert row.median_duration_s == statistics.median(30.0 + a.position for a in tasks)
    snap = quality.snapshot(db=db, cache=cache)
    mine = [d for d in snap.demos if d.worker_id == session.worker_id]
    expected = statistics.median(snap.tasks[d.step_id].to_consensus[d.id] for d in mine)
    assert row.median_dtw_mt == pytest.approx(expected)
    gold = [
        snap.tasks[d.step_id].to_expert[d.id]
        for d in mine
        if d.id in snap.tasks[d.step_id].to_expert
    ]
    assert row.gold_demonstrations == len(gold)
    imported = next(
        w for w in quality.workers_quality(db=db, cache=cache) if w.marketplace == "dataset"
    )
    assert imported.unchanged_seed_share is None  # no seeds: imported demonstrations


def test_rejecting_all_of_a_worker_keeps_them_out_of_the_export(
    db: Session, blobs: BlobStore
) -> None:
    owner = _owner(db)
    worker = db.scalars(sa.select(models.Worker).order_by(models.Worker.id)).first()
    assert worker is not None
    theirs = db.scalars(
        sa.select(models.CrowdDemonstration.uuid).where(
            models.CrowdDemonstration.worker_id == worker.id
        )
    ).all()
    with pytest.raises(InvalidInputError, match="needs its reason"):
        quality.review_worker(
            db=db, worker_id=worker.id, body=schemas.ReviewIn(review="rejected"), admin=owner
        )
    done = quality.review_worker(
        db=db,
        worker_id=worker.id,
        body=schemas.ReviewIn(review="rejected", reason="spam"),
        admin=owner,
    )
    assert done.changed == len(theirs) > 0
    exported = {d.uuid for d in export_dataset(db=db, blobs=blobs).demonstrations("crowd")}
    assert not exported & set(theirs)
    everything = {
        d.uuid
        for d in export_dataset(db=db, blobs=blobs, include_rejected=True).demonstrations("crowd")
    }
    assert set(theirs) <= everything
    again = quality.review_worker(
        db=db,
        worker_id=worker.id,
        body=schemas.ReviewIn(review="rejected", reason="spam"),
        admin=owner,
    )
    assert again.changed == 0
    flagged = quality.flag_worker(
        db=db,
        worker_id=worker.id,
        body=schemas.FlagIn(flagged=True, reason="  all   spam "),
        admin=owner,
    )
    assert flagged.flagged and flagged.flag_reason == "all spam"
    actions = db.scalars(sa.select(models.AuditEntry.action).order_by(models.AuditEntry.id)).all()
    assert actions[-3:] == ["worker.review", "worker.review", "worker.flag"]
