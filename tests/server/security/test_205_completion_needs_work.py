"""Finding 24.5: a completion code for no work. Submit the tutorial, skip all ten tasks,
``POST /sessions/{id}/complete``: 200 with the code. Now a session completes only when
a share of its tasks (the study's setting, else ``COMPLETION_MIN_DEMONSTRATED_SHARE``,
0.8) has a stored demonstration: skips count up to the rest, a skip beyond them is
refused with the reason, and a refused completion says how many more tasks need a
demonstration. A session keeps the terms it was opened with."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from server.config import Settings
from tests.server.helpers import demonstration_body, enter, invite_entry
from tests.server.test_api_studies import STUDIES, make_link, make_study, query_of, served_steps

SKIP = {"reason": "cannot_do"}


def _skip(client: TestClient, headers: dict[str, str], assignment: dict[str, Any]) -> Any:
    return client.post(f"/api/v1/assignments/{assignment['id']}/skip", json=SKIP, headers=headers)


def _submit(client: TestClient, headers: dict[str, str], assignment: dict[str, Any]) -> Any:
    return client.post(
        f"/api/v1/assignments/{assignment['id']}/demonstration",
        json=demonstration_body(f"completion-work-{assignment['id']:06d}"),
        headers=headers,
    )


def _complete(client: TestClient, headers: dict[str, str], session: dict[str, Any]) -> Any:
    return client.post(f"/api/v1/sessions/{session['id']}/complete", headers=headers)


def _started(
    client: TestClient, entry: dict[str, Any]
) -> tuple[dict[str, str], dict[str, Any], list[dict[str, Any]]]:
    """(headers, session, its tasks) with the tutorial submitted."""
    headers, session = enter(client, entry)
    tutorial, *tasks = session["assignments"]
    assert tutorial["kind"] == "tutorial" and _submit(client, headers, tutorial).status_code == 201
    return headers, session, tasks


def test_skipping_every_task_gives_no_completion_code(
    client: TestClient, settings: Settings
) -> None:
    headers, session, tasks = _started(client, invite_entry(settings))
    assert len(tasks) == 10 and session["demonstrations_needed"] == 8
    assert session["skips_left"] == 2
    answers = [_skip(client, headers, t) for t in tasks]
    assert [a.status_code for a in answers] == [201, 201] + [409] * 8
    refused = answers[2].json()["detail"]
    assert "at least 8 of the 10 tasks" in refused and "at most 2 may be skipped" in refused
    done = _complete(client, headers, session)
    assert done.status_code == 409
    assert "8 more tasks need a demonstration" in done.json()["detail"]
    assert "completion_code" not in done.text
    state = client.get(f"/api/v1/sessions/{session['id']}", headers=headers).json()
    assert state["status"] == "open" and state["skips_left"] == 0 and state["remaining"] == 8


def test_a_session_completes_with_enough_demonstrations_and_says_how_many_are_missing(
    client: TestClient, settings: Settings
) -> None:
    headers, session, tasks = _started(client, invite_entry(settings))
    assert all(_skip(client, headers, t).status_code == 201 for t in tasks[:2])
    for task in tasks[2:9]:
        assert _submit(client, headers, task).status_code == 201
    early = _complete(client, headers, session)
    assert early.status_code == 409
    assert "1 more task needs a demonstration" in early.json()["detail"]
    assert _submit(client, headers, tasks[9]).status_code == 201
    done = _complete(client, headers, session)
    assert done.status_code == 200 and done.json()["completion_code"]
    assert _complete(client, headers, session).json() == done.json()  # idempotent


def test_a_study_sets_its_share_and_its_sessions_keep_their_terms(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    steps = [s.id for s in served_steps(db, 12)]
    study = make_study(client, admin_headers, steps, session_size=4, min_demonstrated_share=0.5)
    assert study["min_demonstrated_share"] == 0.5 and study["min_demonstrations"] == 2
    link = make_link(client, admin_headers, study["id"], "invite")
    entry = {"marketplace": "invite", "invite": query_of(link)["invite"]}
    headers, session, tasks = _started(client, entry)
    assert session["demonstrations_needed"] == 2 and session["skips_left"] == 2
    # The owner asks for every task from now on: the open session keeps its terms.
    changed = client.patch(
        f"{STUDIES}/{study['id']}", json={"min_demonstrated_share": 1.0}, headers=admin_headers
    )
    assert changed.status_code == 200 and changed.json()["min_demonstrations"] == 4
    assert [_skip(client, headers, t).status_code for t in tasks[:3]] == [201, 201, 409]
    for task in tasks[2:]:
        assert _submit(client, headers, task).status_code == 201
    assert _complete(client, headers, session).status_code == 200
    _, newer, _ = _started(client, entry | {})  # a new browser: a new session
    assert newer["demonstrations_needed"] == 4 and newer["skips_left"] == 0
    # null restores the settings' default
    default = client.patch(
        f"{STUDIES}/{study['id']}", json={"min_demonstrated_share": None}, headers=admin_headers
    )
    assert default.json()["min_demonstrated_share"] == 0.8


@pytest.mark.parametrize(
    ("share", "why"),
    [
        (1.5, "less than or equal to 1"),
        (-0.1, "greater than or equal to 0"),
        ("0.5", "valid number"),
        (True, "valid number"),
    ],
)
def test_a_share_outside_0_to_1_is_refused_naming_the_field(
    client: TestClient, admin_headers: dict[str, str], db: Session, share: Any, why: str
) -> None:
    steps = [s.id for s in served_steps(db, 2)]
    body = {"name": "bad-share", "tasks": [{"step_id": s} for s in steps]}
    answer = client.post(
        STUDIES, json=body | {"min_demonstrated_share": share}, headers=admin_headers
    )
    assert answer.status_code == 422
    (error,) = answer.json()["detail"]
    assert error["loc"][:2] == ["body", "min_demonstrated_share"] and why in error["msg"]


def test_skips_at_once_cannot_pass_the_bound_together(
    client: TestClient, settings: Settings
) -> None:
    """Six skips sent at the same time (threads): two are let through, four refused."""
    headers, session, tasks = _started(client, invite_entry(settings))
    with ThreadPoolExecutor(max_workers=6) as pool:
        codes = sorted(pool.map(lambda t: _skip(client, headers, t).status_code, tasks[:6]))
    assert codes == [201, 201, 409, 409, 409, 409]
    state = client.get(f"/api/v1/sessions/{session['id']}", headers=headers).json()
    assert [a["status"] for a in state["assignments"]].count("skipped") == 2
