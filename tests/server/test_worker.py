"""The worker's claim loop, in this process: handlers by kind, progress written by the
heartbeat, failures with their reason, cancellation, release on stop, a lost claim."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from sqlalchemy.orm import Session

from robobarista_core.learning.progress import report
from server import models
from server.config import Settings
from server.db import make_session_factory
from server.services.jobs import cancel_job, enqueue_job, get_job
from server.worker import JobContext, Worker, job_handler, job_handlers
from tests.server.conftest import make_settings

#: Set by a test to let the "test.wait" handler finish.
release = threading.Event()


@job_handler("test.echo")
def _echo(ctx: JobContext) -> dict[str, Any]:
    ctx.progress.update(phase="echoing", percent=50, message="half way")
    return {"echo": ctx.payload.get("value"), "attempt": ctx.claim.attempt}


@job_handler("test.fail")
def _fail(_ctx: JobContext) -> dict[str, Any]:
    raise ValueError("the data is broken")


@job_handler("test.wait")
def _wait(ctx: JobContext) -> dict[str, Any]:
    """Reports core progress events until ``release`` is set (or it is stopped)."""
    with ctx.progress.listen(10, 90):
        for step in range(10_000):
            report("epoch", step % 10 + 1, 10, model="waiting")
            if release.wait(0.02):
                break
    return {"steps": step}


@pytest.fixture
def worker_settings(tmp_path: Path, db_url: str, blob_dir: Path) -> Settings:
    return make_settings(
        tmp_path, db_url, blob_dir, job_lease_s=1.0, job_heartbeat_s=0.1, worker_poll_s=0.05
    )


def _worker(settings: Settings, engine: sa.Engine, name: str = "w1") -> Worker:
    lines: list[str] = []
    worker = Worker(settings, name, sessions=make_session_factory(engine), log=lines.append)
    worker.lines = lines  # type: ignore[attr-defined]
    return worker


@contextmanager
def _running(worker: Worker, *, once: bool = True) -> Iterator[threading.Thread]:
    """The worker's loop in a thread; on leaving, ``release`` is set and it is joined."""
    release.clear()
    thread = threading.Thread(target=worker.run, kwargs={"once": once})
    thread.start()
    try:
        yield thread
    finally:
        release.set()
        thread.join(timeout=30)
    assert not thread.is_alive()


def _wait_for(condition: Any, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError("timed out")
        time.sleep(0.02)


def test_retrain_and_evaluate_are_registered() -> None:
    assert {"retrain", "evaluate"} <= set(job_handlers())


def test_worker_runs_jobs_by_kind_and_records_results(
    db: Session, engine: sa.Engine, worker_settings: Settings
) -> None:
    echo = enqueue_job(db=db, kind="test.echo", payload={"value": 7})
    fail = enqueue_job(db=db, kind="test.fail")
    worker = _worker(worker_settings, engine)
    assert worker.run(once=True) == 0
    done = get_job(db=db, job_id=echo.id)
    assert done.status == "succeeded" and done.result == {"echo": 7, "attempt": 1}
    failed = get_job(db=db, job_id=fail.id)
    assert failed.status == "failed" and failed.error == "ValueError: the data is broken"
    assert any("ValueError: the data is broken" in line for line in worker.lines)  # type: ignore[attr-defined]


def test_progress_is_written_while_the_job_runs_and_cancel_stops_it(
    db: Session, engine: sa.Engine, worker_settings: Settings
) -> None:
    job = enqueue_job(db=db, kind="test.wait")
    with _running(_worker(worker_settings, engine)) as thread:
        _wait_for(lambda: get_job(db=db, job_id=job.id).progress.get("epoch") is not None)
        progress = get_job(db=db, job_id=job.id).progress
        assert 10 <= progress["percent"] <= 90 and progress["epochs"] == 10
        cancel_job(db=db, job_id=job.id, admin=None)
        thread.join(timeout=20)
        assert not thread.is_alive()  # stopped by the cancel, not by the release
    cancelled = get_job(db=db, job_id=job.id)
    assert cancelled.status == "cancelled" and cancelled.finished_at is not None


def test_stop_releases_the_running_job_to_the_queue(
    db: Session, engine: sa.Engine, worker_settings: Settings
) -> None:
    job = enqueue_job(db=db, kind="test.wait")
    worker = _worker(worker_settings, engine)
    with _running(worker, once=False) as thread:
        _wait_for(lambda: get_job(db=db, job_id=job.id).status == "running")
        worker.stop()
        thread.join(timeout=20)
        assert not thread.is_alive()  # stopped by stop(), not by the release
    released = get_job(db=db, job_id=job.id)
    assert released.status == "queued" and released.attempts == 0
    assert "released by w1" in released.progress["message"]
    release.set()
    _worker(worker_settings, engine, "w2").run(once=True)
    finished = get_job(db=db, job_id=job.id)
    assert finished.status == "succeeded" and finished.claimed_by == "w2"


def test_a_worker_that_lost_its_claim_drops_its_result(
    db: Session, engine: sa.Engine, worker_settings: Settings
) -> None:
    job = enqueue_job(db=db, kind="test.wait")
    worker = _worker(worker_settings, engine)
    with _running(worker) as thread:
        _wait_for(lambda: get_job(db=db, job_id=job.id).status == "running")
        # Another worker took the job over (as after an expired lease).
        db.execute(
            sa.update(models.Job)
            .where(models.Job.id == job.id)
            .values(claim_token="0" * 32, claimed_by="other")
        )
        db.commit()
        thread.join(timeout=20)
        assert not thread.is_alive()  # stopped as the claim was lost
    taken = get_job(db=db, job_id=job.id)
    assert taken.status == "running" and taken.claimed_by == "other" and taken.result is None
    assert any("lost its lease" in line for line in worker.lines)  # type: ignore[attr-defined]


def test_a_worker_closes_the_connections_it_opened_when_it_stops(
    db: Session, worker_settings: Settings
) -> None:
    # `robobarista worker` makes its own engine; left to the garbage collector, its
    # pooled connections would be dropped open (PostgreSQL logs them as lost).
    enqueue_job(db=db, kind="test.echo", payload={"value": 1})
    worker = Worker(worker_settings, "own-engine", log=lambda _line: None)
    assert worker.run(once=True) == 0
    assert get_job(db=db, job_id=1).status == "succeeded"
    assert worker._own_engine is not None
    pool = worker._own_engine.pool
    assert isinstance(pool, sa.pool.QueuePool) and pool.checkedin() == 0
