"""Finding 24.6: retrain jobs piled up and starved the others. 660 submissions in two
minutes queued 12 retrains of 50-60 s each, and a scene's segmentation waited behind
them. Now one retrain runs at a time and at most one waits: a request while one is
queued joins it (it takes the newest data), whether it comes from submissions, from an
owner or from many of both at once (a partial unique index holds it on SQLite and
PostgreSQL); and a segmentation is claimed before any retrain."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server import models
from server.config import Settings
from server.services import retraining, scenes
from server.services.jobs import claim_next_job, release_job
from tests.server.conftest import make_settings
from tests.server.helpers import submit_session

API = "/api/v1/admin/jobs"
LEASE = 60.0


def _retrains(db: Session, status: str | None = None) -> list[models.Job]:
    query = sa.select(models.Job).where(models.Job.kind == "retrain").order_by(models.Job.id)
    if status is not None:
        query = query.where(models.Job.status == status)
    db.expire_all()
    return list(db.scalars(query).all())


@pytest.fixture
def often(tmp_path: Path, db_url: str, blob_dir: Path) -> Settings:
    """A retrain due every 5 new accepted demonstrations (a session brings 10)."""
    return make_settings(tmp_path, db_url, blob_dir, retrain_every=5)


def test_submissions_while_a_retrain_runs_queue_one_retrain_that_takes_the_newest_data(
    db: Session, often: Settings
) -> None:
    submit_session(db, often, "first")  # due at once: the imported data is all new
    assert len(_retrains(db, "queued")) == 1
    assert claim_next_job(db=db, worker_name="w", lease_s=LEASE) is not None  # it runs
    for k in range(4):  # 40 demonstrations: due 8 times over
        submit_session(db, often, f"crowd-{k}")
    queued = _retrains(db, "queued")
    assert len(queued) == 1, [j.payload for j in queued]
    # Each time another retrain fell due it joined the waiting one, which moved on to
    # the newest demonstration then (it reads all of today's data when it starts).
    assert queued[0].payload["joined"] == 7
    newest = db.scalar(sa.select(sa.func.max(models.CrowdDemonstration.id)))
    assert 0 <= newest - queued[0].payload["through_crowd_id"] < often.retrain_every
    assert len(_retrains(db)) == 2  # the one running and the one waiting, no pile


def test_a_segmentation_is_claimed_before_the_waiting_retrains(
    db: Session, often: Settings
) -> None:
    for k in range(3):
        submit_session(db, often, f"crowd-{k}")
    scenes.queue_segmentation(db=db, scene_id=1, admin=None)
    claim = claim_next_job(db=db, worker_name="w", lease_s=LEASE)
    assert claim is not None and claim.kind == "scene.segment"


def test_a_second_worker_does_not_start_a_second_retrain(db: Session, often: Settings) -> None:
    submit_session(db, often, "first")
    first = claim_next_job(db=db, worker_name="a", lease_s=LEASE)
    assert first is not None and first.kind == "retrain"
    submit_session(db, often, "second")  # the next retrain waits
    assert len(_retrains(db, "queued")) == 1
    assert claim_next_job(db=db, worker_name="b", lease_s=LEASE) is None
    scenes.queue_segmentation(db=db, scene_id=1, admin=None)
    other = claim_next_job(db=db, worker_name="b", lease_s=LEASE)
    assert other is not None and other.kind == "scene.segment"  # other kinds go on
    # A worker that stops gives its retrain up to the one waiting (asked later, newer data).
    assert release_job(db=db, claim=first, reason="released by a")
    jobs = _retrains(db)
    assert [j.status for j in jobs] == ["cancelled", "queued"]
    assert f"job {jobs[1].id}, queued, takes its place" in (jobs[0].progress["message"] or "")
    follower = claim_next_job(db=db, worker_name="b", lease_s=LEASE)
    assert follower is not None and follower.job_id == jobs[1].id


def test_an_owner_asking_twice_joins_the_queued_retrain(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    first = client.post(API, json={"kind": "retrain"}, headers=admin_headers)
    assert first.status_code == 201, first.text
    again = client.post(
        API, json={"kind": "retrain", "model": "ours", "preset": "quick"}, headers=admin_headers
    )
    assert again.status_code == 200, again.text
    assert again.json()["id"] == first.json()["id"]
    assert again.json()["payload"]["model"] == "ours"  # the default recipe took the named one
    other = client.post(
        API, json={"kind": "retrain", "model": "similarity-weights"}, headers=admin_headers
    )
    assert other.status_code == 409 and "cancel it" in other.json()["detail"]
    assert len(_retrains(db)) == 1
    actions = db.scalars(
        sa.select(models.AuditEntry.action).where(models.AuditEntry.action.like("job.%"))
    ).all()
    assert sorted(actions) == ["job.create", "job.join"]


def test_concurrent_requests_leave_one_queued_retrain(
    engine: sa.Engine, settings: Settings, db: Session
) -> None:
    """Eight requests at the same instant (threads on their own connections): one
    queued job, which the other seven joined."""
    start = threading.Barrier(8)

    def ask(k: int) -> None:
        with Session(engine, expire_on_commit=False) as own:
            start.wait()
            retraining.enqueue_retrain(db=own, settings=settings, trigger=f"request {k}")

    with ThreadPoolExecutor(max_workers=8) as pool:
        list(pool.map(ask, range(8)))
    (queued,) = _retrains(db)
    assert queued.status == "queued" and queued.payload["joined"] == 7


def test_the_database_refuses_a_second_waiting_retrain(db: Session, settings: Settings) -> None:
    retraining.enqueue_retrain(db=db, settings=settings, trigger="first")
    db.add(models.Job(kind="retrain", status="queued", payload={}, one_at_a_time=True))
    with pytest.raises(IntegrityError):
        db.commit()
    db.rollback()
    assert len(_retrains(db)) == 1
