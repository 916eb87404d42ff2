"""Concurrent requests for the same thing never fail with anything but a clear 409."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import sqlalchemy as sa
from sqlalchemy.orm import Session

from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import ConflictError
from server.schemas import DemonstrationStats, WaypointIn
from server.services.demonstrations import submit_demonstration
from server.services.sessions import Entry, start_session
from tests.server.helpers import good_waypoints


def test_same_entry_at_once_gives_one_session(engine: sa.Engine, settings: Settings) -> None:
    entry = Entry("mturk", "A9RACE", "ASSIGN-RACE", "HIT", "https://www.mturk.com")

    def enter(_: int) -> int | str:
        with Session(engine, expire_on_commit=False) as db:
            try:
                return start_session(db=db, settings=settings, entry=entry).id
            except ConflictError as error:
                return error.message

    with ThreadPoolExecutor(max_workers=6) as pool:
        results = list(pool.map(enter, range(6)))
    ids = {r for r in results if isinstance(r, int)}
    assert len(ids) == 1, results
    assert all(isinstance(r, int) or "concurrent request" in r for r in results)
    with engine.connect() as connection:
        workers = connection.execute(
            sa.select(sa.func.count())
            .select_from(models.Worker)
            .where(models.Worker.external_id == "A9RACE")
        ).scalar_one()
    assert workers == 1


def test_same_submission_at_once_is_stored_once(
    engine: sa.Engine, settings: Settings, blobs: BlobStore
) -> None:
    with Session(engine, expire_on_commit=False) as db:
        session = start_session(db=db, settings=settings, entry=Entry("invite", "x:1", None, "s"))
        tutorial, worker = session.assignments[0].id, session.worker_id
    waypoints = [WaypointIn.model_validate(w) for w in good_waypoints()]

    def submit(_: int) -> int:
        with Session(engine, expire_on_commit=False) as db:
            done = submit_demonstration(
                db=db,
                blobs=blobs,
                settings=settings,
                worker_id=worker,
                assignment_id=tutorial,
                idempotency_key="race-key-0001",
                waypoints=waypoints,
                stats=DemonstrationStats(duration_s=1.0, edit_count=0),
            )
            return done.demonstration.id

    with ThreadPoolExecutor(max_workers=6) as pool:
        ids = set(pool.map(submit, range(6)))
    assert len(ids) == 1
