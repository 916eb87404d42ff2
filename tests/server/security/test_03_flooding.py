"""Finding 3: anyone could lock all work without logging in — entries with the public
invite reserved every task (open assignments counted against the target for hours),
then the next real worker got 409 "no task is left"; MTurk-style entries need no
secret at all, and re-entering renewed the reservations."""

from __future__ import annotations

import uuid
from typing import Any

import sqlalchemy as sa
from fastapi.testclient import TestClient

from server.config import Settings
from server.security import make_invite
from tests.server.helpers import demonstration_body, enter, invite_entry, mturk_entry
from tests.server.security.conftest import app_client


def _progress(engine: sa.Engine, target: int) -> list[tuple[int, int]]:
    """(stored crowd demonstrations, open assignments) of every task step (not the
    tutorial's) below the target."""
    with engine.connect() as connection:
        rows = connection.execute(
            sa.text(
                "SELECT s.id, "
                "(SELECT count(*) FROM crowd_demonstrations d LEFT JOIN assignments a "
                " ON d.assignment_id = a.id WHERE d.step_id = s.id "
                " AND (a.kind IS NULL OR a.kind != 'tutorial')), "
                "(SELECT count(*) FROM assignments a WHERE a.step_id = s.id "
                " AND a.status = 'open' AND a.kind = 'task') "
                "FROM manual_steps s WHERE s.id NOT IN "
                "(SELECT step_id FROM assignments WHERE kind = 'tutorial')"
            )
        ).all()
    return [(int(stored), int(open_)) for _, stored, open_ in rows if stored < target]


def test_a_flood_of_entries_never_leaves_a_real_worker_without_work(
    settings: Settings, engine: sa.Engine
) -> None:
    flood_entry = {"marketplace": "invite", "invite": make_invite(settings=settings, study="x")}
    with app_client(settings, new_sessions_per_address_per_hour=0) as client:
        for _ in range(25):  # each without a cookie: a new anonymous worker
            response = client.post("/api/v1/sessions", json=flood_entry)
            if response.status_code != 200:
                break
        target = settings.target_demonstrations_per_task
        # every slot of every task below its target is reserved ...
        assert all(stored + reserved >= target for stored, reserved in _progress(engine, target))
        # ... and a real worker still gets a whole session
        headers, session = enter(client, invite_entry(settings, participant="real-worker"))
        tasks = [a for a in session["assignments"] if a["kind"] == "task"]
        assert len(tasks) == settings.assignments_per_session
        first = session["assignments"][0]["id"]
        done = client.post(
            f"/api/v1/assignments/{first}/demonstration",
            json=demonstration_body("real-worker-key-1"),
            headers=headers,
        )
        assert done.status_code == 201


def test_new_sessions_per_client_address_are_bounded(settings: Settings) -> None:
    limited: dict[str, Any] = {
        "new_sessions_per_address_per_hour": 3,
        "forwarded_header": "X-Forwarded-For",
    }
    flooder = {"X-Forwarded-For": "203.0.113.7"}
    with app_client(settings, **limited) as client:
        plain = invite_entry(settings)
        codes = [
            client.post("/api/v1/sessions", json=plain, headers=flooder).status_code
            for _ in range(4)
        ]
        assert codes == [200, 200, 200, 429]
        # MTurk-style ids need no secret: they count the same
        made_up = mturk_entry(worker=f"W{uuid.uuid4().hex[:8]}", assignment="A-made-up")
        refused = client.post("/api/v1/sessions", json=made_up, headers=flooder)
        assert refused.status_code == 429 and "new sessions" in refused.json()["detail"]
        assert 1 <= int(refused.headers["retry-after"]) <= 3600
        # another address is not held back by the flood
        other = client.post(
            "/api/v1/sessions", json=plain, headers={"X-Forwarded-For": "198.51.100.9"}
        )
        assert other.status_code == 200


def test_an_address_named_by_an_untrusted_peer_is_not_believed(settings: Settings) -> None:
    changes: dict[str, Any] = {
        "new_sessions_per_address_per_hour": 2,
        "forwarded_header": "X-Forwarded-For",
        "trusted_proxies": ["192.0.2.1"],  # not the test client's 127.0.0.1
    }
    with app_client(settings, **changes) as client:
        codes = [
            client.post(
                "/api/v1/sessions",
                json=invite_entry(settings),
                headers={"X-Forwarded-For": f"198.51.100.{i}"},
            ).status_code
            for i in range(3)
        ]
    assert codes == [200, 200, 429]


def test_reentry_does_not_renew_abandoned_reservations(
    client: TestClient, settings: Settings, engine: sa.Engine
) -> None:
    headers, session = enter(client, invite_entry(settings, participant="comes-back"))
    ids = [a["id"] for a in session["assignments"]]
    with engine.begin() as connection:
        connection.execute(
            sa.text("UPDATE assignments SET reserved_until = :past WHERE session_id = :s"),
            {"past": "2000-01-01 00:00:00", "s": session["id"]},
        )
    _, again = enter(client, invite_entry(settings, participant="comes-back"))
    assert again["id"] == session["id"]
    with engine.connect() as connection:
        renewed = connection.execute(
            sa.text(
                "SELECT count(*) FROM assignments WHERE session_id = :s AND reserved_until > :now"
            ),
            {"s": session["id"], "now": "2001-01-01 00:00:00"},
        ).scalar_one()
    assert renewed == 0
    # the worker who came back can still submit; the editor's heartbeat renews a lease
    tutorial = ids[0]
    done = client.post(
        f"/api/v1/assignments/{tutorial}/demonstration",
        json=demonstration_body("came-back-key-01"),
        headers=headers,
    )
    assert done.status_code == 201, done.text
    beat = client.post(f"/api/v1/assignments/{ids[1]}/heartbeat", headers=headers)
    assert beat.status_code == 200 and beat.json()["status"] == "open"
    assert beat.json()["reserved_until"] > "2001"
