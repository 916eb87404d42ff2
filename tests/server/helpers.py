"""Shared test helpers: counting rows, walking a session through HTTP."""

from __future__ import annotations

import uuid
from typing import Any

import numpy as np
import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from server import models
from server.config import Settings
from server.security import make_invite
from server.services.payloads import GRIPPER_NAMES
from server.services.trajectories import trajectory_rows
from tests.core.examples import random_trajectory

COUNTED = (
    models.Worker,
    models.WorkSession,
    models.Assignment,
    models.CrowdDemonstration,
)


def row_counts(engine: sa.Engine) -> dict[str, int]:
    with engine.connect() as connection:
        return {
            m.__tablename__: connection.execute(
                sa.select(sa.func.count()).select_from(m)
            ).scalar_one()
            for m in COUNTED
        }


def good_waypoints() -> list[dict[str, Any]]:
    """A valid part-frame demonstration: approach, grasp (pose held), push, release."""
    q = [0.0, 0.0, 0.0, 1.0]
    return [
        {"gripper": "open", "translation": [0.0, 0.0, 0.10], "rotation": q},
        {"gripper": "open", "translation": [0.0, 0.0, 0.02], "rotation": q},
        {"gripper": "closed", "translation": [0.0, 0.0, 0.02], "rotation": q},
        {"gripper": "closed", "translation": [0.02, 0.0, 0.0], "rotation": q},
        {"gripper": "open", "translation": [0.02, 0.0, 0.0], "rotation": q},
    ]


def demonstration_body(key: str, **changes: Any) -> dict[str, Any]:
    body: dict[str, Any] = {
        "idempotency_key": key,
        "waypoints": good_waypoints(),
        "stats": {"duration_s": 42.5, "edit_count": 7},
    }
    body.update(changes)
    return body


def invite_entry(settings: Settings, participant: str | None = None) -> dict[str, Any]:
    """A plain invite's entry (a new anonymous worker each time, without a cookie), or a
    personal invite's for ``participant``."""
    code = make_invite(settings=settings, study="pilot", participant=participant)
    return {"marketplace": "invite", "invite": code}


def mturk_entry(worker: str = "A1WORKER", assignment: str = "ASSIGN1") -> dict[str, Any]:
    return {
        "marketplace": "mturk",
        "assignmentId": assignment,
        "hitId": "HIT1",
        "workerId": worker,
        "turkSubmitTo": "https://workersandbox.mturk.com",
    }


def prolific_entry(pid: str = "5f0prolific", session: str = "SESS1") -> dict[str, Any]:
    return {
        "marketplace": "prolific",
        "PROLIFIC_PID": pid,
        "STUDY_ID": "STUDY1",
        "SESSION_ID": session,
    }


def enter(
    client: TestClient, entry: dict[str, Any], headers: dict[str, str] | None = None
) -> tuple[dict[str, str], dict[str, Any]]:
    """(bearer auth headers, session) after opening the entry link, as a client without
    cookies (the test client keeps no Secure cookie over http://testserver): a new
    browser, unless ``headers`` carry the bearer token of an earlier entry."""
    response = client.post(
        "/api/v1/sessions", params={"bearer": "true"}, json=entry, headers=headers
    )
    assert response.status_code == 200, response.text
    data = response.json()
    assert data["mode"] == "session"
    return {"Authorization": f"Bearer {data['token']}"}, data["session"]


def submit_session(
    db: Session,
    settings: Settings,
    participant: str,
    *,
    study: str = "pilot",
    keep_seed: frozenset[int] = frozenset(),
) -> models.WorkSession:
    """A worker's session through the services, every assignment submitted: the seed as
    it was at the positions in ``keep_seed``, else :func:`good_waypoints`; each taking
    30 s + its position."""
    from server.blobstore import BlobStore
    from server.schemas import DemonstrationStats, WaypointIn
    from server.services.demonstrations import submit_demonstration
    from server.services.payloads import GRIPPER_NAMES
    from server.services.sessions import invite_entry as entry_of
    from server.services.sessions import start_session, utcnow

    code = make_invite(settings=settings, study=study, participant=participant)
    entry = entry_of(settings=settings, invite=code, browser=participant, now=utcnow())
    session = start_session(db=db, settings=settings, entry=entry)
    for a in session.assignments:
        rows = a.seed_trajectory if a.position in keep_seed else None
        waypoints = (
            [WaypointIn(**w) for w in good_waypoints()]
            if rows is None
            else [
                WaypointIn(gripper=GRIPPER_NAMES[int(r[0])], translation=r[1:4], rotation=r[4:8])
                for r in rows
            ]
        )
        submit_demonstration(
            db=db,
            blobs=BlobStore(settings.blob_path),
            settings=settings,
            worker_id=session.worker_id,
            assignment_id=a.id,
            idempotency_key=f"{participant}-{a.id:06d}",
            waypoints=waypoints,
            stats=DemonstrationStats(duration_s=30.0 + a.position, edit_count=3),
        )
    return session


def login(client: TestClient, username: str, password: str) -> dict[str, str]:
    """Bearer auth headers of an admin."""
    response = client.post("/api/v1/admin/login", json={"username": username, "password": password})
    assert response.status_code == 200, response.text
    return {"Authorization": f"Bearer {response.json()['access_token']}"}


def replace_crowd_with_random_trajectories(db: Session) -> int:
    """Every accepted crowd demonstration rejected, and replaced by an accepted random
    trajectory of the same task (as if the crowd had submitted nonsense); how many."""
    rng = np.random.default_rng(11)
    originals = db.scalars(
        sa.select(models.CrowdDemonstration).where(models.CrowdDemonstration.review == "accepted")
    ).all()
    for demo in originals:
        demo.review = "rejected"
        db.add(
            models.CrowdDemonstration(
                uuid=uuid.uuid4().hex,
                object_id=demo.object_id,
                part_id=demo.part_id,
                step_id=demo.step_id,
                names_step=demo.names_step,
                position=demo.position,
                waypoints=trajectory_rows(random_trajectory(rng)),
            )
        )
    db.commit()
    return len(originals)


def waypoint_rows(waypoints: list[dict[str, Any]]) -> list[list[Any]]:
    """Wire waypoints (``WaypointPublic``) as stored rows ``[g, tx, ty, tz, qx, qy, qz, qw]``."""
    return [
        [GRIPPER_NAMES.index(w["gripper"]), *w["translation"], *w["rotation"]] for w in waypoints
    ]
