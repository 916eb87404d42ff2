"""Finding 9: the same idempotency key with a different body answered 200 with the old
record: the client could not tell that its new trajectory was dropped."""

from __future__ import annotations

import sqlalchemy as sa
from fastapi.testclient import TestClient

from server.config import Settings
from tests.server.helpers import demonstration_body, enter, good_waypoints, invite_entry


def test_a_reused_key_with_another_body_is_409_naming_the_key(
    client: TestClient, settings: Settings, engine: sa.Engine
) -> None:
    headers, session = enter(client, invite_entry(settings, participant="idem"))
    path = f"/api/v1/assignments/{session['assignments'][0]['id']}/demonstration"
    first = client.post(path, json=demonstration_body("reused-key-001"), headers=headers)
    assert first.status_code == 201
    same = client.post(path, json=demonstration_body("reused-key-001"), headers=headers)
    assert same.status_code == 200 and same.json()["id"] == first.json()["id"]
    moved = good_waypoints()
    moved[0]["translation"] = [0.05, 0.0, 0.1]
    changed = client.post(
        path, json=demonstration_body("reused-key-001", waypoints=moved), headers=headers
    )
    assert changed.status_code == 409
    assert "'reused-key-001'" in changed.json()["detail"]
    assert "different body" in changed.json()["detail"]
    other_stats = client.post(
        path,
        json=demonstration_body("reused-key-001", stats={"duration_s": 1.0, "edit_count": 0}),
        headers=headers,
    )
    assert other_stats.status_code == 409
    with engine.connect() as connection:
        stored = connection.execute(
            sa.text("SELECT waypoints FROM crowd_demonstrations WHERE idempotency_key = :k"),
            {"k": "reused-key-001"},
        ).scalar_one()
    assert "0.05" not in str(stored)  # the first body stays
