"""Jobs are claimed once each, also by concurrent claimers (row locks on PostgreSQL)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import pytest
import sqlalchemy as sa
from sqlalchemy.orm import Session

from server.errors import ConflictError
from server.services.jobs import claim_next_job, enqueue_job, finish_job


def test_jobs_claimed_in_order_then_finished(db: Session) -> None:
    first = enqueue_job(db=db, kind="retrain")
    enqueue_job(db=db, kind="retrain")
    claimed = claim_next_job(db=db, worker_name="host-a")
    assert claimed is not None and claimed.id == first.id and claimed.status == "running"
    done = finish_job(db=db, job_id=first.id, result={"dtw_mt": 12.0})
    assert done.status == "succeeded" and done.finished_at is not None
    with pytest.raises(ConflictError, match="not running"):
        finish_job(db=db, job_id=first.id, error="again")


def test_concurrent_claimers_never_share_a_job(db: Session, engine: sa.Engine) -> None:
    for _ in range(6):
        enqueue_job(db=db, kind="retrain")

    def claim(name: str) -> list[int]:
        got = []
        with Session(engine) as session:
            while (job := claim_next_job(db=session, worker_name=name)) is not None:
                got.append(job.id)
        return got

    with ThreadPoolExecutor(max_workers=3) as pool:
        results = list(pool.map(claim, ["a", "b", "c"]))
    claimed = [job for got in results for job in got]
    assert sorted(claimed) == sorted(set(claimed)) and len(claimed) == 6
