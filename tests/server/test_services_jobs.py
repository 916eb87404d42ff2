"""Jobs: claimed once each (also by concurrent claimers), under a lease that a heartbeat
renews; an expired lease is claimed again until the attempts run out; cancel, release,
dedupe keys."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import pytest
import sqlalchemy as sa
from sqlalchemy.orm import Session

from server import models
from server.errors import ConflictError
from server.services.admins import create_admin
from server.services.jobs import (
    cancel_job,
    claim_next_job,
    enqueue_job,
    finish_job,
    get_job,
    heartbeat,
    release_job,
)

LEASE = 60.0


def test_jobs_claimed_in_order_then_finished(db: Session) -> None:
    first = enqueue_job(db=db, kind="retrain")
    enqueue_job(db=db, kind="retrain")
    claim = claim_next_job(db=db, worker_name="host-a", lease_s=LEASE)
    assert claim is not None and claim.job_id == first.id and claim.attempt == 1
    job = get_job(db=db, job_id=first.id)
    assert job.status == "running" and job.claimed_by == "host-a" and job.lease_until is not None
    done = finish_job(db=db, claim=claim, result={"dtw_mt": 12.0})
    assert done.status == "succeeded" and done.finished_at is not None
    assert done.result == {"dtw_mt": 12.0} and done.lease_until is None
    with pytest.raises(ConflictError, match="no longer held"):
        finish_job(db=db, claim=claim, error="again")


def test_claims_only_the_kinds_asked_for(db: Session) -> None:
    enqueue_job(db=db, kind="segment")
    assert claim_next_job(db=db, worker_name="a", lease_s=LEASE, kinds={"retrain"}) is None
    assert claim_next_job(db=db, worker_name="a", lease_s=LEASE, kinds={"segment"}) is not None


def test_concurrent_claimers_never_share_a_job(db: Session, engine: sa.Engine) -> None:
    for _ in range(6):
        enqueue_job(db=db, kind="retrain")

    def claim(name: str) -> list[int]:
        got = []
        with Session(engine) as session:
            while (job := claim_next_job(db=session, worker_name=name, lease_s=LEASE)) is not None:
                got.append(job.job_id)
        return got

    with ThreadPoolExecutor(max_workers=3) as pool:
        results = list(pool.map(claim, ["a", "b", "c"]))
    claimed = [job for got in results for job in got]
    assert sorted(claimed) == sorted(set(claimed)) and len(claimed) == 6


def test_expired_lease_is_claimed_again_and_the_old_claim_is_void(db: Session) -> None:
    job = enqueue_job(db=db, kind="retrain")
    old = claim_next_job(db=db, worker_name="killed", lease_s=0.05)
    assert old is not None
    assert claim_next_job(db=db, worker_name="other", lease_s=LEASE) is None  # still leased
    time.sleep(0.1)
    new = claim_next_job(db=db, worker_name="other", lease_s=LEASE)
    assert new is not None and new.job_id == job.id and new.attempt == 2
    assert new.token != old.token
    assert heartbeat(db=db, claim=old, lease_s=LEASE) == "lost"
    with pytest.raises(ConflictError, match="no longer held"):
        finish_job(db=db, claim=old, result={})
    assert heartbeat(db=db, claim=new, lease_s=LEASE, progress={"percent": 50.0}) == "running"
    assert get_job(db=db, job_id=job.id).progress == {"percent": 50.0}
    assert finish_job(db=db, claim=new, result={"ok": True}).claimed_by == "other"


def test_heartbeat_renews_the_lease(db: Session) -> None:
    enqueue_job(db=db, kind="retrain")
    claim = claim_next_job(db=db, worker_name="a", lease_s=0.3)
    assert claim is not None
    for _ in range(4):
        time.sleep(0.15)
        assert heartbeat(db=db, claim=claim, lease_s=0.3) == "running"
        assert claim_next_job(db=db, worker_name="b", lease_s=LEASE) is None


def test_job_fails_with_the_reason_when_its_attempts_run_out(db: Session) -> None:
    job = enqueue_job(db=db, kind="retrain", max_attempts=2)
    for name in ("first", "second"):
        assert claim_next_job(db=db, worker_name=name, lease_s=0.05) is not None
        time.sleep(0.1)
    assert claim_next_job(db=db, worker_name="third", lease_s=LEASE) is None
    failed = get_job(db=db, job_id=job.id)
    assert failed.status == "failed" and failed.finished_at is not None
    assert "lease expired on each of 2 attempts" in (failed.error or "")
    assert "last claimed by second" in (failed.error or "")


def test_cancel_queued_running_and_finished_jobs(db: Session) -> None:
    owner = create_admin(db=db, username="owner", password="owner-password-1")
    queued = enqueue_job(db=db, kind="retrain")
    assert cancel_job(db=db, job_id=queued.id, admin=owner).status == "cancelled"
    running = enqueue_job(db=db, kind="retrain")
    claim = claim_next_job(db=db, worker_name="a", lease_s=LEASE)
    assert claim is not None and claim.job_id == running.id
    still = cancel_job(db=db, job_id=running.id, admin=owner)
    assert still.status == "running" and still.cancel_requested
    assert heartbeat(db=db, claim=claim, lease_s=LEASE) == "cancel"
    finish_job(db=db, claim=claim, status="cancelled", error="cancelled")
    with pytest.raises(ConflictError, match="already cancelled"):
        cancel_job(db=db, job_id=running.id, admin=owner)
    actions = db.scalars(sa.select(models.AuditEntry.action)).all()
    assert actions.count("job.cancel") == 2


def test_a_cancelled_job_whose_worker_died_is_not_claimed_again(db: Session) -> None:
    job = enqueue_job(db=db, kind="retrain")
    assert claim_next_job(db=db, worker_name="dead", lease_s=0.05) is not None
    cancel_job(db=db, job_id=job.id, admin=None)
    time.sleep(0.1)
    assert claim_next_job(db=db, worker_name="b", lease_s=LEASE) is None
    assert get_job(db=db, job_id=job.id).status == "cancelled"


def test_release_gives_the_job_back_without_counting_the_attempt(db: Session) -> None:
    job = enqueue_job(db=db, kind="retrain")
    claim = claim_next_job(db=db, worker_name="stopping", lease_s=LEASE)
    assert claim is not None
    assert release_job(db=db, claim=claim, reason="released by stopping")
    released = get_job(db=db, job_id=job.id)
    assert released.status == "queued" and released.attempts == 0
    assert released.progress == {"message": "released by stopping"}
    assert not release_job(db=db, claim=claim, reason="twice")
    again = claim_next_job(db=db, worker_name="b", lease_s=LEASE)
    assert again is not None and again.attempt == 1


def test_dedupe_key_keeps_a_second_job_out_and_the_transaction_usable(db: Session) -> None:
    enqueue_job(db=db, kind="retrain", dedupe_key="retrain-after-7")
    owner = create_admin(db=db, username="owner", password="owner-password-1")
    owner.active = True  # a pending change of the caller's transaction
    with pytest.raises(ConflictError, match="exists already"):
        enqueue_job(db=db, kind="retrain", dedupe_key="retrain-after-7", commit=False)
    db.commit()
    kinds = db.scalars(sa.select(models.Job.dedupe_key)).all()
    assert kinds == ["retrain-after-7"]
