"""Skipping a task and reporting a problem (the worker's side), the checks stored with a
submission, and the admins' list of reports: on each backend, through HTTP."""

from __future__ import annotations

from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient

from server import models
from server.config import Settings
from server.services.payloads import object_ref
from server.services.trajectories import UNCHANGED_SEED_DEG, UNCHANGED_SEED_M
from tests.server.helpers import (
    checks_of,
    demonstration_body,
    enter,
    invite_entry,
    prolific_entry,
    reaching,
)
from tests.server.security.conftest import app_client

REASON = {"reason": "instruction_unclear", "comment": "Which knob? There are two."}


def _tutorial_done(client: TestClient, headers: dict[str, str], session: dict[str, Any]) -> None:
    tutorial = session["assignments"][0]
    assert tutorial["kind"] == "tutorial"
    done = client.post(
        f"/api/v1/assignments/{tutorial['id']}/demonstration",
        json=demonstration_body(f"tutorial-{tutorial['id']}-key"),
        headers=headers,
    )
    assert done.status_code == 201, done.text


def _demonstrations_of(engine: sa.Engine, step_id: int) -> int:
    with engine.connect() as connection:
        return int(
            connection.execute(
                sa.select(sa.func.count())
                .select_from(models.CrowdDemonstration)
                .where(models.CrowdDemonstration.step_id == step_id)
            ).scalar_one()
        )


def _step_of(engine: sa.Engine, assignment_id: int) -> int:
    with engine.connect() as connection:
        return int(
            connection.execute(
                sa.select(models.Assignment.step_id).where(models.Assignment.id == assignment_id)
            ).scalar_one()
        )


def test_a_skipped_task_moves_the_worker_on_and_is_no_demonstration(
    client: TestClient, settings: Settings, engine: sa.Engine
) -> None:
    headers, session = enter(client, prolific_entry())
    _tutorial_done(client, headers, session)
    task = session["assignments"][1]
    step = _step_of(engine, task["id"])
    before = _demonstrations_of(engine, step)
    skipped = client.post(f"/api/v1/assignments/{task['id']}/skip", json=REASON, headers=headers)
    assert skipped.status_code == 201, skipped.text
    body = skipped.json()
    assert body["kind"] == "skip" and body["assignment_status"] == "skipped"
    assert body["reason"] == "instruction_unclear" and body["comment"] == REASON["comment"]
    state = client.get(f"/api/v1/sessions/{session['id']}", headers=headers).json()
    assert state["assignments"][1]["status"] == "skipped"
    assert state["remaining"] == len(session["assignments"]) - 2  # tutorial done, one skipped
    # coverage counts stored demonstrations only, and the reservation is gone
    assert _demonstrations_of(engine, step) == before
    with engine.connect() as connection:
        open_for_step = connection.execute(
            sa.select(sa.func.count())
            .select_from(models.Assignment)
            .where(models.Assignment.step_id == step, models.Assignment.status == "open")
        ).scalar_one()
    assert open_for_step == 0
    # the same skip again (a retried request) answers the stored report
    again = client.post(f"/api/v1/assignments/{task['id']}/skip", json=REASON, headers=headers)
    assert again.status_code == 200 and again.json()["id"] == body["id"]
    # a skipped task takes no demonstration, and cannot be skipped otherwise
    late = client.post(
        f"/api/v1/assignments/{task['id']}/demonstration",
        json=demonstration_body("late-key-after-skip"),
        headers=headers,
    )
    assert late.status_code == 409 and "already skipped" in late.text
    other = client.post(
        f"/api/v1/assignments/{task['id']}/skip", json={"reason": "other"}, headers=headers
    )
    assert other.status_code == 409 and "already skipped" in other.text


def test_a_session_with_skipped_tasks_completes(
    client: TestClient, settings: Settings, engine: sa.Engine
) -> None:
    headers, session = enter(client, prolific_entry(session="S-SKIP"))
    _tutorial_done(client, headers, session)
    for i, item in enumerate(session["assignments"][1:]):
        if i in (1, 3):  # two of ten: as many as the default share (0.8) leaves
            response = client.post(
                f"/api/v1/assignments/{item['id']}/skip",
                json={"reason": "cannot_do"},
                headers=headers,
            )
        else:
            response = client.post(
                f"/api/v1/assignments/{item['id']}/demonstration",
                json=demonstration_body(f"mixed-{item['id']}-key"),
                headers=headers,
            )
        assert response.status_code == 201, response.text
    done = client.post(f"/api/v1/sessions/{session['id']}/complete", headers=headers)
    assert done.status_code == 200, done.text
    # skipped steps are never served to the same worker again
    _, second = enter(client, prolific_entry(session="S-SKIP-2"), headers=headers)
    had = {_step_of(engine, a["id"]) for a in session["assignments"]}
    assert not had & {_step_of(engine, a["id"]) for a in second["assignments"]}


def test_the_tutorial_cannot_be_skipped_nor_a_submitted_task(
    client: TestClient, settings: Settings
) -> None:
    headers, session = enter(client, prolific_entry(session="S-TUT"))
    tutorial = session["assignments"][0]
    refused = client.post(
        f"/api/v1/assignments/{tutorial['id']}/skip", json={"reason": "cannot_do"}, headers=headers
    )
    assert refused.status_code == 409 and "tutorial cannot be skipped" in refused.text
    _tutorial_done(client, headers, session)
    task = session["assignments"][1]
    stored = client.post(
        f"/api/v1/assignments/{task['id']}/demonstration",
        json=demonstration_body("submitted-then-skip"),
        headers=headers,
    )
    assert stored.status_code == 201
    late = client.post(
        f"/api/v1/assignments/{task['id']}/skip", json={"reason": "other"}, headers=headers
    )
    assert late.status_code == 409 and "already submitted" in late.text


def test_a_problem_report_keeps_the_task_open(client: TestClient, settings: Settings) -> None:
    headers, session = enter(client, prolific_entry(session="S-PROBLEM"))
    tutorial = session["assignments"][0]
    url = f"/api/v1/assignments/{tutorial['id']}/problems"
    report = {"reason": "scene_problem", "comment": "  the part is hidden  "}
    first = client.post(url, json=report, headers=headers)
    assert first.status_code == 201, first.text
    assert first.json()["assignment_status"] == "open"
    assert first.json()["comment"] == "the part is hidden"  # trimmed
    again = client.post(url, json=report, headers=headers)
    assert again.status_code == 200 and again.json()["id"] == first.json()["id"]
    bare = client.post(url, json={"reason": "editor_problem"}, headers=headers)
    assert bare.status_code == 201 and bare.json()["comment"] is None
    _tutorial_done(client, headers, session)  # still open: it can be submitted


@pytest.mark.parametrize(
    ("body", "where"),
    [
        ({}, ["body", "reason"]),
        ({"reason": "bored"}, ["body", "reason"]),
        ({"reason": "other", "comment": "x" * 501}, ["body", "comment"]),
        ({"reason": "other", "comment": 5}, ["body", "comment"]),
        ({"reason": "other", "extra": 1}, ["body", "extra"]),
    ],
)
def test_report_bodies_are_strict(
    client: TestClient, settings: Settings, body: dict[str, Any], where: list[str]
) -> None:
    headers, session = enter(client, invite_entry(settings))
    url = f"/api/v1/assignments/{session['assignments'][1]['id']}/skip"
    response = client.post(url, json=body, headers=headers)
    assert response.status_code == 422, response.text
    assert any(e["loc"] == where for e in response.json()["detail"]), response.text


def test_reports_are_the_workers_own_and_need_the_csrf_token(
    client: TestClient, settings: Settings
) -> None:
    _, session = enter(client, invite_entry(settings))
    theirs, _ = enter(client, invite_entry(settings))
    url = f"/api/v1/assignments/{session['assignments'][1]['id']}/skip"
    other = client.post(url, json={"reason": "other"}, headers=theirs)
    assert other.status_code == 404
    assert client.post(url, json={"reason": "other"}).status_code == 401
    with app_client(settings, https=True) as browser:
        entered = browser.post("/api/v1/sessions", json=invite_entry(settings)).json()
        task = entered["session"]["assignments"][1]["id"]
        forged = browser.post(f"/api/v1/assignments/{task}/problems", json={"reason": "other"})
        assert forged.status_code == 403 and "X-CSRF-Token" in forged.text
        genuine = browser.post(
            f"/api/v1/assignments/{task}/problems",
            json={"reason": "other"},
            headers={"X-CSRF-Token": entered["csrf_token"]},
        )
        assert genuine.status_code == 201


def test_admins_read_the_reports(
    client: TestClient, settings: Settings, admin_headers: dict[str, str]
) -> None:
    headers, session = enter(client, prolific_entry(session="S-ADMIN"))
    _tutorial_done(client, headers, session)
    task = session["assignments"][1]
    client.post(f"/api/v1/assignments/{task['id']}/problems", json=REASON, headers=headers)
    client.post(
        f"/api/v1/assignments/{task['id']}/skip", json={"reason": "cannot_do"}, headers=headers
    )
    every = client.get("/api/v1/admin/reports", headers=admin_headers)
    assert every.status_code == 200, every.text
    data = every.json()
    assert data["count"] == 2
    newest, oldest = data["data"]
    assert (newest["kind"], newest["reason"]) == ("skip", "cannot_do")
    assert (oldest["kind"], oldest["comment"]) == ("problem", REASON["comment"])
    assert newest["assignment_id"] == task["id"]
    assert newest["worker"].startswith("prolific-") and newest["instruction"]
    skips = client.get("/api/v1/admin/reports", params={"kind": "skip"}, headers=admin_headers)
    assert skips.json()["count"] == 1
    bad = client.get("/api/v1/admin/reports", params={"kind": "nope"}, headers=admin_headers)
    assert bad.status_code == 422


def test_the_payload_names_the_appliance_and_the_check_distance(
    client: TestClient, settings: Settings
) -> None:
    headers, session = enter(client, invite_entry(settings))
    payload = client.get(
        f"/api/v1/assignments/{session['assignments'][1]['id']}", headers=headers
    ).json()
    assert payload["checks"] == {
        "near_part_m": settings.near_part_m,
        "unchanged_seed_m": UNCHANGED_SEED_M,
        "unchanged_seed_deg": UNCHANGED_SEED_DEG,
    }
    appliance = payload["object"]
    assert appliance["name"].startswith("obj") and appliance["kind"]
    assert appliance["display_name"] == appliance["kind"][0].upper() + appliance["kind"][1:]
    nameless = models.Object(name="obj999", kind=None)
    assert object_ref(nameless).display_name == "Appliance"
    assert object_ref(models.Object(name="x", kind="fridge_door")).display_name == "Fridge door"


def test_submissions_keep_the_servers_checks_and_the_overridden_warnings(
    client: TestClient, settings: Settings, engine: sa.Engine
) -> None:
    headers, session = enter(client, prolific_entry(session="S-CHECKS"))
    _tutorial_done(client, headers, session)
    # 1. the seed sent back unchanged, the worker having overridden the warning
    task = session["assignments"][1]
    seed = client.get(f"/api/v1/assignments/{task['id']}", headers=headers).json()["seed"]
    body = demonstration_body(
        "unchanged-seed-key",
        waypoints=seed["waypoints"],
        overridden_warnings=["unchanged_seed"],
    )
    response = client.post(
        f"/api/v1/assignments/{task['id']}/demonstration", json=body, headers=headers
    )
    assert response.status_code == 201, response.text
    assert "unchanged_seed" in response.json()["warnings"]
    checks = checks_of(engine, task["id"])
    assert "unchanged_seed" in checks["warnings"] and checks["overridden"] == ["unchanged_seed"]
    # 2. a trajectory that stays 40 cm above the part, then one that reaches it
    far = [
        {"gripper": "open", "translation": [0.0, 0.0, 0.40], "rotation": [0, 0, 0, 1.0]},
        {"gripper": "closed", "translation": [0.0, 0.0, 0.40], "rotation": [0, 0, 0, 1.0]},
    ]
    task = session["assignments"][2]
    response = client.post(
        f"/api/v1/assignments/{task['id']}/demonstration",
        json=demonstration_body("far-from-part-key", waypoints=far),
        headers=headers,
    )
    assert response.json()["warnings"] == ["far_from_part"]
    checks = checks_of(engine, task["id"])
    assert checks["overridden"] == [] and checks["min_distance_to_part_m"] > settings.near_part_m
    task = session["assignments"][3]
    points = client.get(f"/api/v1/assignments/{task['id']}", headers=headers).json()["part"][
        "points"
    ]
    response = client.post(
        f"/api/v1/assignments/{task['id']}/demonstration",
        json=demonstration_body("near-the-part-key", waypoints=reaching(points[0])),
        headers=headers,
    )
    assert response.json()["warnings"] == []
    assert checks_of(engine, task["id"])["min_distance_to_part_m"] < 1e-3


@pytest.mark.parametrize(
    "warnings", [["unchanged_seed", "unchanged_seed"], ["too_late"], "unchanged_seed"]
)
def test_overridden_warnings_are_strict(
    client: TestClient, settings: Settings, warnings: Any
) -> None:
    headers, session = enter(client, invite_entry(settings))
    tutorial = session["assignments"][0]
    response = client.post(
        f"/api/v1/assignments/{tutorial['id']}/demonstration",
        json=demonstration_body("strict-warnings-key", overridden_warnings=warnings),
        headers=headers,
    )
    assert response.status_code == 422, response.text
    assert response.json()["detail"][0]["loc"][:2] == ["body", "overridden_warnings"]
