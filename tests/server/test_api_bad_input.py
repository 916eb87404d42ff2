"""The bad-input matrix: each case answers 4xx with a clear message, nothing stored."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient

from server.config import Settings
from server.main import create_app
from tests.server.conftest import make_settings
from tests.server.helpers import (
    demonstration_body,
    enter,
    good_waypoints,
    invite_entry,
    mturk_entry,
    row_counts,
)


@dataclass
class World:
    """A worker with an open session; another worker; ids to aim at."""

    headers: dict[str, str]
    other_headers: dict[str, str]
    tutorial: int
    task: int
    other_task: int
    session: int


def _waypoints(index: int, **change: Any) -> list[dict[str, Any]]:
    points = good_waypoints()
    points[index] = {**points[index], **change}
    return points


@dataclass(frozen=True)
class Case:
    name: str
    method: str
    path: Callable[[World], str]
    status: int
    message: str
    body: Any = None
    raw: bytes | None = None
    auth: str = "worker"  # worker | other | none | garbage
    headers: dict[str, str] = field(default_factory=dict)


def _demo(**changes: Any) -> dict[str, Any]:
    return demonstration_body("bad-input-key-1", **changes)


def _tutorial(w: World) -> str:
    return f"/api/v1/assignments/{w.tutorial}/demonstration"


CASES = [
    # -- entry links ----------------------------------------------------------------------
    Case(
        "entry: unknown marketplace",
        "POST",
        lambda w: "/api/v1/sessions",
        422,
        "marketplace",
        body={"marketplace": "ebay"},
    ),
    Case(
        "entry: tampered invite",
        "POST",
        lambda w: "/api/v1/sessions",
        422,
        "unknown or tampered invite code",
        body={"marketplace": "invite", "invite": "abc.def"},
        auth="none",
    ),
    Case(
        "entry: mturk without workerId",
        "POST",
        lambda w: "/api/v1/sessions",
        422,
        "workerId",
        body={**mturk_entry(), "workerId": None},
        auth="none",
    ),
    Case(
        "entry: mturk turkSubmitTo elsewhere",
        "POST",
        lambda w: "/api/v1/sessions",
        422,
        "turkSubmitTo",
        body={**mturk_entry(), "turkSubmitTo": "https://evil.example"},
        auth="none",
    ),
    Case(
        "entry: path in worker id",
        "POST",
        lambda w: "/api/v1/sessions",
        422,
        "workerId",
        body={**mturk_entry(), "workerId": "../../etc/passwd"},
        auth="none",
    ),
    Case(
        "entry: prolific missing SESSION_ID",
        "POST",
        lambda w: "/api/v1/sessions",
        422,
        "SESSION_ID",
        body={"marketplace": "prolific", "PROLIFIC_PID": "p", "STUDY_ID": "s"},
        auth="none",
    ),
    Case(
        "entry: not JSON",
        "POST",
        lambda w: "/api/v1/sessions",
        422,
        "JSON",
        raw=b"{not json",
        auth="none",
        headers={"Content-Type": "application/json"},
    ),
    Case(
        "entry: body too large",
        "POST",
        lambda w: "/api/v1/sessions",
        413,
        "bytes",
        raw=b"x" * 2_000_000,
        auth="none",
        headers={"Content-Type": "application/json"},
    ),
    # -- auth --------------------------------------------------------------------------------
    Case(
        "payload: no token",
        "GET",
        lambda w: f"/api/v1/assignments/{w.task}",
        401,
        "missing worker token",
        auth="none",
    ),
    Case(
        "payload: forged token",
        "GET",
        lambda w: f"/api/v1/assignments/{w.task}",
        401,
        "invalid or expired worker token",
        auth="garbage",
    ),
    Case(
        "payload: another worker's",
        "GET",
        lambda w: f"/api/v1/assignments/{w.task}",
        404,
        "no assignment",
        auth="other",
    ),
    Case(
        "payload: no such assignment",
        "GET",
        lambda w: "/api/v1/assignments/999999",
        404,
        "no assignment 999999",
    ),
    Case(
        "payload: id not a number",
        "GET",
        lambda w: "/api/v1/assignments/..%2f..%2fetc",
        404,
        "Not Found",
    ),
    Case(
        "payload: id overflows the database",
        "GET",
        lambda w: "/api/v1/assignments/99999999999999999999",
        422,
        "less than or equal",
    ),
    Case(
        "submit: id overflows the database",
        "POST",
        lambda w: "/api/v1/assignments/9223372036854775808/demonstration",
        422,
        "less than or equal",
        body=_demo(),
    ),
    Case("session: negative id", "GET", lambda w: "/api/v1/sessions/-1", 422, "greater than"),
    Case(
        "session: another worker's",
        "GET",
        lambda w: f"/api/v1/sessions/{w.session}",
        404,
        "no session",
        auth="other",
    ),
    Case(
        "admin login: NUL in the user name",
        "POST",
        lambda w: "/api/v1/admin/login",
        422,
        "NUL",
        body={"username": "\u0000", "password": "x"},
        auth="none",
    ),
    Case(
        "admin: worker token refused", "GET", lambda w: "/api/v1/admin/progress", 403, "admins only"
    ),
    Case(
        "admin: anonymous refused",
        "GET",
        lambda w: "/api/v1/admin/progress",
        401,
        "missing admin token",
        auth="none",
    ),
    # -- submissions -----------------------------------------------------------------------------
    Case(
        "submit: another worker",
        "POST",
        _tutorial,
        404,
        "no assignment",
        body=_demo(),
        auth="other",
    ),
    Case(
        "submit: before the tutorial",
        "POST",
        lambda w: f"/api/v1/assignments/{w.task}/demonstration",
        409,
        "submit the tutorial",
        body=_demo(),
    ),
    Case(
        "submit: NaN",
        "POST",
        _tutorial,
        422,
        "finite",
        raw=b'{"idempotency_key": "bad-input-key-1", "stats": {"duration_s": 1, '
        b'"edit_count": 1}, "waypoints": [{"gripper": "open", "translation": '
        b'[NaN, 0, 0], "rotation": [0, 0, 0, 1]}]}',
        headers={"Content-Type": "application/json"},
    ),
    Case(
        "submit: quaternion norm",
        "POST",
        _tutorial,
        422,
        "quaternion norm is 2.0000",
        body=_demo(waypoints=_waypoints(3, rotation=[0, 0, 0, 2])),
    ),
    Case(
        "submit: unknown gripper state",
        "POST",
        _tutorial,
        422,
        "gripper",
        body=_demo(waypoints=_waypoints(1, gripper="ajar")),
    ),
    Case(
        "submit: translation of 2 numbers",
        "POST",
        _tutorial,
        422,
        "translation",
        body=_demo(waypoints=_waypoints(2, translation=[0, 0])),
    ),
    Case(
        "submit: outside the workspace",
        "POST",
        _tutorial,
        422,
        "outside the workspace",
        body=_demo(waypoints=_waypoints(4, translation=[0, 9.0, 0])),
    ),
    Case(
        "submit: too many waypoints",
        "POST",
        _tutorial,
        422,
        "at most 200",
        body=_demo(waypoints=good_waypoints() * 50),
    ),
    Case("submit: no waypoints", "POST", _tutorial, 422, "waypoints", body=_demo(waypoints=[])),
    Case(
        "submit: string for a number",
        "POST",
        _tutorial,
        422,
        "translation",
        body=_demo(waypoints=_waypoints(0, translation=["a", 0, 0])),
    ),
    Case(
        "submit: negative duration",
        "POST",
        _tutorial,
        422,
        "duration_s",
        body=_demo(stats={"duration_s": -1, "edit_count": 0}),
    ),
    Case(
        "submit: absurd duration",
        "POST",
        _tutorial,
        422,
        "duration_s",
        body=_demo(stats={"duration_s": 1e9, "edit_count": 0}),
    ),
    Case(
        "submit: short idempotency key",
        "POST",
        _tutorial,
        422,
        "idempotency_key",
        body=demonstration_body("k"),
    ),
    Case("submit: unknown field", "POST", _tutorial, 422, "extra", body=_demo(colour="red")),
    Case(
        "submit: no such assignment",
        "POST",
        lambda w: "/api/v1/assignments/424242/demonstration",
        404,
        "no assignment 424242",
        body=_demo(),
    ),
    Case(
        "complete: not finished",
        "POST",
        lambda w: f"/api/v1/sessions/{w.session}/complete",
        409,
        "not submitted yet",
    ),
]


@pytest.fixture
def world(client: TestClient, settings: Settings) -> World:
    headers, session = enter(client, invite_entry(settings, participant="alice"))
    other_headers, other = enter(client, invite_entry(settings, participant="bob"))
    items = session["assignments"]
    return World(
        headers=headers,
        other_headers=other_headers,
        tutorial=items[0]["id"],
        task=items[1]["id"],
        other_task=other["assignments"][1]["id"],
        session=session["id"],
    )


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_bad_input_answers_4xx_and_stores_nothing(
    case: Case, client: TestClient, world: World, engine: sa.Engine
) -> None:
    headers = {
        "worker": world.headers,
        "other": world.other_headers,
        "none": {},
        "garbage": {"Authorization": "Bearer not-a-token"},
    }[case.auth] | case.headers
    before = row_counts(engine)
    response = client.request(
        case.method,
        case.path(world),
        headers=headers,
        json=case.body if case.raw is None else None,
        content=case.raw,
    )
    assert response.status_code == case.status, response.text
    assert case.message in response.text, response.text
    assert row_counts(engine) == before


def test_submit_twice_with_new_key_is_409(client: TestClient, world: World) -> None:
    path = f"/api/v1/assignments/{world.tutorial}/demonstration"
    first = client.post(path, json=demonstration_body("first-key-123"), headers=world.headers)
    assert first.status_code == 201
    second = client.post(path, json=demonstration_body("second-key-12"), headers=world.headers)
    assert second.status_code == 409 and "already submitted" in second.json()["detail"]


def test_idempotency_key_reused_on_another_assignment_is_409(
    client: TestClient, world: World, engine: sa.Engine
) -> None:
    body = demonstration_body("shared-key-123")
    path = f"/api/v1/assignments/{world.tutorial}/demonstration"
    assert client.post(path, json=body, headers=world.headers).status_code == 201
    before = row_counts(engine)
    other = client.post(
        f"/api/v1/assignments/{world.task}/demonstration", json=body, headers=world.headers
    )
    assert other.status_code == 409 and "idempotency key" in other.json()["detail"]
    assert row_counts(engine) == before


def test_validation_error_names_waypoint_and_field(client: TestClient, world: World) -> None:
    body = _demo(waypoints=_waypoints(3, rotation=[0, 0, 0, 2]))
    response = client.post(
        f"/api/v1/assignments/{world.tutorial}/demonstration", json=body, headers=world.headers
    )
    assert response.json()["detail"][0]["loc"] == ["body", "waypoints", 3, "rotation"]


def test_rate_limit_answers_429_per_address(tmp_path: Path, db_url: str, blob_dir: Path) -> None:
    app = create_app(make_settings(tmp_path, db_url, blob_dir, rate_limit_per_minute=5))
    with TestClient(app) as limited:
        codes = [limited.get("/api/v1/utils/health").status_code for _ in range(7)]
        other = limited.get("/api/v1/utils/health", headers={"Authorization": "Bearer x"})
    app.state.engine.dispose()
    assert codes == [200] * 5 + [429] * 2
    assert other.status_code == 429  # a header of the client's choosing changes nothing
    assert int(other.headers["retry-after"]) >= 1
