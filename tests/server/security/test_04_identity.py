"""Finding 4: identity was a URL parameter — the public invite with
``participant=victim`` returned the victim's token and session; a made-up assignmentId
with a victim's workerId opened a session that used up the victim's tasks; Prolific
ids with another STUDY_ID returned the same session; invites never expired."""

from __future__ import annotations

import datetime as dt
from typing import Any

import sqlalchemy as sa
from fastapi.testclient import TestClient

from server import security
from server.config import Settings
from tests.server.helpers import invite_entry, mturk_entry, prolific_entry
from tests.server.security.conftest import app_client


def _enter(client: TestClient, entry: dict[str, Any]) -> dict[str, Any]:
    response = client.post("/api/v1/sessions", params={"bearer": "true"}, json=entry)
    assert response.status_code == 200, response.text
    return dict(response.json())


def _sign(settings: Settings, salt: str, data: dict[str, object]) -> str:
    return security._serializer(settings, salt).dumps(data)


def test_a_participant_named_in_the_url_is_refused(client: TestClient, settings: Settings) -> None:
    victim = _enter(client, invite_entry(settings, participant="victim"))
    plain = invite_entry(settings)
    borrowed = client.post("/api/v1/sessions", json={**plain, "participant": "victim"})
    assert borrowed.status_code == 422 and "participant is not accepted" in borrowed.text
    stranger = _enter(client, plain)  # the plain link: a worker of its own
    assert stranger["session"]["id"] != victim["session"]["id"]
    assert stranger["token"] != victim["token"]
    peek = client.get(
        f"/api/v1/sessions/{victim['session']['id']}",
        headers={"Authorization": f"Bearer {stranger['token']}"},
    )
    assert peek.status_code == 404


def test_mturk_ids_without_the_workers_cookie_open_a_separate_session(
    settings: Settings, engine: sa.Engine
) -> None:
    ids = mturk_entry(worker="A1VICTIM", assignment="ASSIGN-V1")
    with app_client(settings, https=True) as victim_browser:
        victim = _enter(victim_browser, ids)
        resumed = _enter(victim_browser, ids)  # the victim reloads: its cookie resumes
        assert resumed["session"]["id"] == victim["session"]["id"]
        with app_client(settings, https=True) as attacker_browser:
            copied = _enter(attacker_browser, ids)  # the victim's very ids, no cookie
            made_up = _enter(attacker_browser, {**ids, "assignmentId": "ASSIGN-MADE-UP"})
        assert copied["session"]["id"] != victim["session"]["id"]
        assert victim["token"] not in (copied["token"], made_up["token"])
        for stolen in (copied, made_up):
            peek = victim_browser.get(
                f"/api/v1/sessions/{victim['session']['id']}",
                headers={"Authorization": f"Bearer {stolen['token']}"},
            )
            assert peek.status_code == 404
        again = _enter(victim_browser, ids)
        assert again["session"]["id"] == victim["session"]["id"]
    with engine.connect() as connection:
        workers = connection.execute(
            sa.text(
                "SELECT DISTINCT a.worker_id FROM assignments a JOIN sessions s "
                "ON a.session_id = s.id WHERE s.id IN (:v, :c, :m)"
            ),
            {
                "v": victim["session"]["id"],
                "c": copied["session"]["id"],
                "m": made_up["session"]["id"],
            },
        ).all()
    assert len(workers) == 2  # the attacker's sessions used up none of the victim's tasks


def test_an_assignment_id_belongs_to_one_worker_and_one_hit(
    client: TestClient, settings: Settings
) -> None:
    _enter(client, mturk_entry(worker="A1OWNER", assignment="ASSIGN-OWNED"))
    other_worker = client.post(
        "/api/v1/sessions", json=mturk_entry(worker="A2OTHER", assignment="ASSIGN-OWNED")
    )
    assert other_worker.status_code == 409
    assert "assignmentId 'ASSIGN-OWNED' belongs to another workerId" in other_worker.text
    other_hit = client.post(
        "/api/v1/sessions",
        json={**mturk_entry(worker="A1OWNER", assignment="ASSIGN-OWNED"), "hitId": "HIT2"},
    )
    assert other_hit.status_code == 409 and "another hitId" in other_hit.text


def test_a_prolific_session_belongs_to_its_study(client: TestClient, settings: Settings) -> None:
    _enter(client, prolific_entry(pid="PIDVICTIM", session="SESS-V"))
    elsewhere = client.post(
        "/api/v1/sessions",
        json={**prolific_entry(pid="PIDVICTIM", session="SESS-V"), "STUDY_ID": "STUDY2"},
    )
    assert elsewhere.status_code == 409 and "belongs to another STUDY_ID" in elsewhere.text


def test_invites_expire(client: TestClient, settings: Settings) -> None:
    past = int((dt.datetime.now(dt.UTC) - dt.timedelta(minutes=1)).timestamp())
    expired = _sign(settings, "invite", {"s": "pilot", "e": past})
    refused = client.post("/api/v1/sessions", json={"marketplace": "invite", "invite": expired})
    assert refused.status_code == 422 and "expired" in refused.text
    timeless = _sign(settings, "invite", {"s": "pilot"})  # the old kind: never expired
    refused = client.post("/api/v1/sessions", json={"marketplace": "invite", "invite": timeless})
    assert refused.status_code == 422


def test_owners_issue_personal_invites(
    client: TestClient, settings: Settings, admin_headers: dict[str, str]
) -> None:
    made = client.post(
        "/api/v1/admin/invites",
        json={"study": "pilot", "participant": "p-42", "expires_in_days": 3},
        headers=admin_headers,
    )
    assert made.status_code == 201, made.text
    invite = made.json()
    assert invite["participant"] == "p-42" and invite["link"].startswith("/?invite=")
    first = _enter(client, {"marketplace": "invite", "invite": invite["code"]})
    again = _enter(client, {"marketplace": "invite", "invite": invite["code"]})
    assert first["session"]["id"] == again["session"]["id"]  # the code is the participant's
    audit = client.get("/api/v1/admin/audit", params={"action": "invite."}, headers=admin_headers)
    assert audit.json()["data"][0]["after"]["participant"] == "p-42"
