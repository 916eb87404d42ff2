"""Finding 11: a 50 MB chunked body answered 400 "error parsing the body" instead of
413; and 403 against 404 told which assignment and session ids exist."""

from __future__ import annotations

from collections.abc import Iterator

import sqlalchemy as sa
from fastapi.testclient import TestClient

from server.config import Settings
from tests.server.helpers import demonstration_body, enter, invite_entry, row_counts


def _chunks(total: int, size: int = 1 << 20) -> Iterator[bytes]:
    sent = 0
    while sent < total:
        yield b" " * min(size, total - sent)
        sent += size


def test_a_chunked_body_over_the_limit_is_413(
    client: TestClient, settings: Settings, engine: sa.Engine
) -> None:
    headers, session = enter(client, invite_entry(settings, participant="chunky"))
    before = row_counts(engine)
    response = client.post(
        f"/api/v1/assignments/{session['assignments'][0]['id']}/demonstration",
        content=_chunks(50 << 20),  # no Content-Length: sent chunked
        headers={**headers, "Content-Type": "application/json"},
    )
    assert response.status_code == 413, response.text
    assert f"over {settings.max_request_bytes} bytes" in response.text
    assert row_counts(engine) == before
    small = client.post(
        "/api/v1/sessions",
        content=iter([b'{"marketplace": "invite", ', b'"invite": "x"}']),
        headers={"Content-Type": "application/json"},
    )
    assert small.status_code == 422 and "tampered" in small.text  # read whole, then parsed


def test_another_workers_ids_look_exactly_like_missing_ones(
    client: TestClient, settings: Settings
) -> None:
    mine, session = enter(client, invite_entry(settings, participant="owner"))
    theirs, _ = enter(client, invite_entry(settings, participant="prober"))
    assignment = session["assignments"][1]["id"]
    probes = [
        ("GET", "/api/v1/assignments/{}", None),
        ("GET", "/api/v1/assignments/{}/scene.ply", None),
        ("POST", "/api/v1/assignments/{}/demonstration", demonstration_body("probe-key-001")),
        ("POST", "/api/v1/assignments/{}/heartbeat", None),
    ]
    for method, template, body in probes:
        existing = client.request(method, template.format(assignment), json=body, headers=theirs)
        missing = client.request(method, template.format(999_999), json=body, headers=theirs)
        assert existing.status_code == missing.status_code == 404, template
        assert existing.json()["detail"].replace(str(assignment), "N") == missing.json()[
            "detail"
        ].replace("999999", "N")
    for path in ("/api/v1/sessions/{}", "/api/v1/sessions/{}/complete"):
        method = "GET" if path.endswith("}") else "POST"
        existing = client.request(method, path.format(session["id"]), headers=theirs)
        missing = client.request(method, path.format(999_999), headers=theirs)
        assert existing.status_code == missing.status_code == 404
    assert client.get(f"/api/v1/assignments/{assignment}", headers=mine).status_code == 200
