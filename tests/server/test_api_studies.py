"""Studies through the API: a study's tasks, targets, session size and tutorial decide
what its entry links serve; plain invite, MTurk and Prolific links; pause, resume and
revoke refuse new sessions (open ones go on); progress; export by study; bad input."""

from __future__ import annotations

import io
import statistics
import zipfile
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import read_dataset
from server import models
from server.config import Settings
from server.services.sessions import tutorial_step
from tests.server.helpers import demonstration_body, enter

STUDIES = "/api/v1/admin/studies"


def served_steps(db: Session, count: int) -> list[models.ManualStep]:
    """``count`` served steps, the platform's default tutorial left out."""
    tutorial = tutorial_step(db=db)
    return list(
        db.scalars(
            sa.select(models.ManualStep)
            .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
            .where(models.Manual.retired.is_(False))
            .where(models.ManualStep.id != (tutorial.id if tutorial else 0))
            .order_by(models.ManualStep.id)
            .limit(count)
        )
    )


def make_study(
    client: TestClient, headers: dict[str, str], steps: list[int], **fields: Any
) -> dict[str, Any]:
    body = {"name": "pilot-2026", "tasks": [{"step_id": s} for s in steps], **fields}
    response = client.post(STUDIES, json=body, headers=headers)
    assert response.status_code == 201, response.text
    return dict(response.json())


def make_link(
    client: TestClient, headers: dict[str, str], study: int, kind: str, **fields: Any
) -> dict[str, Any]:
    response = client.post(
        f"{STUDIES}/{study}/links", json={"kind": kind, **fields}, headers=headers
    )
    assert response.status_code == 201, response.text
    return dict(response.json())


def query_of(link: dict[str, Any]) -> dict[str, str]:
    return {k: v[0] for k, v in parse_qs(urlsplit(link["url"]).query).items()}


def submit_all(client: TestClient, headers: dict[str, str], session: dict[str, Any]) -> None:
    for a in session["assignments"]:
        response = client.post(
            f"/api/v1/assignments/{a['id']}/demonstration",
            json=demonstration_body(f"study-key-{a['id']}"),
            headers=headers,
        )
        assert response.status_code == 201, response.text


def test_a_study_serves_its_tasks_to_its_target_with_its_size_and_tutorial(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    steps = [s.id for s in served_steps(db, 4)]
    tutorial = served_steps(db, 10)[-1].id
    study = make_study(
        client,
        admin_headers,
        steps[:3],
        session_size=2,
        target_per_task=2,
        tutorial_step_id=tutorial,
        title="Pilot",
    )
    assert study["session_size"] == 2 and study["tasks"] == 3 and study["target"] == 6
    assert study["tutorial"] is not None and not study["every_task"]
    link = make_link(client, admin_headers, study["id"], "invite")
    invite = query_of(link)["invite"]
    served: list[int] = []
    for k in range(3):  # 3 workers × 2 tasks = the 6 demonstrations wanted
        headers, session = enter(client, {"marketplace": "invite", "invite": invite})
        kinds = [a["kind"] for a in session["assignments"]]
        assert kinds == ["tutorial", "task", "task"], kinds
        rows = db.scalars(
            sa.select(models.Assignment).where(models.Assignment.session_id == session["id"])
        ).all()
        assert rows[0].step_id == tutorial
        served += [a.step_id for a in rows[1:]]
        submit_all(client, headers, session)
        stored = db.get(models.WorkSession, session["id"])
        assert stored is not None and stored.study_id == study["id"]
        assert stored.link_id == link["id"], k
    assert sorted(served) == sorted(steps[:3] * 2)  # its tasks only, each to its target
    refused = client.post("/api/v1/sessions", json={"marketplace": "invite", "invite": invite})
    assert refused.status_code == 409 and "no task is left" in refused.text
    detail = client.get(f"{STUDIES}/{study['id']}", headers=admin_headers).json()
    assert detail["demonstrations"] == 6 and detail["sessions_started"] == 3
    assert [t["demonstrations"] for t in detail["task_list"]] == [2, 2, 2]
    assert detail["links"][0]["sessions"] == 3


def test_rejecting_a_demonstration_reopens_its_place(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    step = served_steps(db, 1)[0].id
    study = make_study(client, admin_headers, [step], target_per_task=1)
    invite = query_of(make_link(client, admin_headers, study["id"], "invite"))["invite"]
    headers, session = enter(client, {"marketplace": "invite", "invite": invite})
    submit_all(client, headers, session)
    full = client.post("/api/v1/sessions", json={"marketplace": "invite", "invite": invite})
    assert full.status_code == 409
    demo = db.scalar(
        sa.select(models.CrowdDemonstration.id).where(
            models.CrowdDemonstration.assignment_id == session["assignments"][-1]["id"]
        )
    )
    reviewed = client.post(
        f"/api/v1/admin/demonstrations/{demo}/review",
        json={"review": "rejected", "reason": "wrong part"},
        headers=admin_headers,
    )
    assert reviewed.status_code == 200
    again = client.post("/api/v1/sessions", json={"marketplace": "invite", "invite": invite})
    assert again.status_code == 200, again.text


def test_pause_and_revoke_refuse_new_sessions_open_ones_go_on(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    study = make_study(client, admin_headers, [s.id for s in served_steps(db, 5)])
    first = query_of(make_link(client, admin_headers, study["id"], "invite"))["invite"]
    other = make_link(client, admin_headers, study["id"], "invite", label="second wave")
    headers, session = enter(client, {"marketplace": "invite", "invite": first})
    paused = client.put(
        f"{STUDIES}/{study['id']}/status", json={"status": "paused"}, headers=admin_headers
    )
    assert paused.status_code == 200 and paused.json()["status"] == "paused"
    refused = client.post("/api/v1/sessions", json={"marketplace": "invite", "invite": first})
    assert refused.status_code == 403 and "is paused" in refused.json()["detail"]
    resumed_session = client.post(
        "/api/v1/sessions", json={"marketplace": "invite", "invite": first}, headers=headers
    )
    assert resumed_session.status_code == 200  # the open session goes on
    assert resumed_session.json()["session"]["id"] == session["id"]
    client.put(f"{STUDIES}/{study['id']}/status", json={"status": "active"}, headers=admin_headers)
    assert (
        client.post("/api/v1/sessions", json={"marketplace": "invite", "invite": first})
    ).status_code == 200
    revoked = client.delete(f"{STUDIES}/{study['id']}/links/{other['id']}", headers=admin_headers)
    assert revoked.status_code == 200 and not revoked.json()["active"]
    code = query_of(other)["invite"]
    gone = client.post("/api/v1/sessions", json={"marketplace": "invite", "invite": code})
    assert gone.status_code == 403 and "withdrawn" in gone.json()["detail"]
    actions = db.scalars(
        sa.select(models.AuditEntry.action).where(
            models.AuditEntry.target == f"study:{study['id']}"
        )
    ).all()
    for action in ("study.create", "study.link.create", "study.pause", "study.resume"):
        assert action in actions, actions
    assert actions.count("study.link.revoke") == 1


def test_mturk_and_prolific_links_enter_the_study(
    client: TestClient, admin_headers: dict[str, str], db: Session, settings: Settings
) -> None:
    study = make_study(
        client, admin_headers, [s.id for s in served_steps(db, 3)], completion_code="C0DE42XY"
    )
    mturk = make_link(client, admin_headers, study["id"], "mturk")
    prolific = make_link(client, admin_headers, study["id"], "prolific")
    assert "{{%PROLIFIC_PID%}}" in prolific["url"] and prolific["completion_code"] == "C0DE42XY"
    assert prolific["completion_url"] == f"{settings.prolific_completion_url}?cc=C0DE42XY"
    turk = {
        "marketplace": "mturk",
        "assignmentId": "ASSIGN9",
        "hitId": "HIT9",
        "workerId": "A9",
        "turkSubmitTo": "https://workersandbox.mturk.com",
        "link": query_of(mturk)["link"],
    }
    _, session = enter(client, turk)
    assert db.get(models.WorkSession, session["id"]).study_id == study["id"]  # type: ignore[union-attr]
    pro = {
        "marketplace": "prolific",
        "PROLIFIC_PID": "pid9",
        "STUDY_ID": "PSTUDY9",
        "SESSION_ID": "PS9",
        "link": query_of(prolific)["link"],
    }
    headers, session = enter(client, pro)
    submit_all(client, headers, session)
    done = client.post(f"/api/v1/sessions/{session['id']}/complete", headers=headers).json()
    assert done["completion_code"] == "C0DE42XY"
    assert done["redirect_url"] == prolific["completion_url"]
    crossed = client.post("/api/v1/sessions", json={**pro, "link": query_of(mturk)["link"]})
    assert crossed.status_code == 422 and "no such study link" in crossed.text
    made_up = client.post("/api/v1/sessions", json={**turk, "link": "notALinkToken"})
    assert made_up.status_code == 422 and "no such study link" in made_up.text


def test_progress_per_task_fold_and_day(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    steps = [s.id for s in served_steps(db, 3)]
    study = make_study(client, admin_headers, steps, session_size=3, target_per_task=4)
    invite = query_of(make_link(client, admin_headers, study["id"], "invite"))["invite"]
    for _ in range(2):
        headers, session = enter(client, {"marketplace": "invite", "invite": invite})
        submit_all(client, headers, session)
        client.post(f"/api/v1/sessions/{session['id']}/complete", headers=headers)
    enter(client, {"marketplace": "invite", "invite": invite})  # started, not completed
    progress = client.get(f"{STUDIES}/{study['id']}/progress", headers=admin_headers).json()
    assert progress["sessions_started"] == 3 and progress["sessions_completed"] == 2
    assert progress["demonstrations"] == 6 and progress["target"] == 12
    assert [t["demonstrations"] for t in progress["tasks"]] == [2, 2, 2]
    assert sum(f["demonstrations"] for f in progress["folds"]) == 6
    assert sum(f["target"] for f in progress["folds"]) == 12
    (day,) = progress["days"]
    assert (day["demonstrations"], day["sessions_started"], day["sessions_completed"]) == (6, 3, 2)
    assert progress["median_duration_s"] == statistics.median([42.5] * 6)


def test_export_by_study_carries_the_study_the_seed_and_the_instruction(
    client: TestClient, admin_headers: dict[str, str], db: Session, tmp_path: Path
) -> None:
    steps = served_steps(db, 2)
    study = make_study(client, admin_headers, [s.id for s in steps])
    invite = query_of(make_link(client, admin_headers, study["id"], "invite"))["invite"]
    headers, session = enter(client, {"marketplace": "invite", "invite": invite})
    submit_all(client, headers, session)
    url = "/api/v1/admin/export/demonstrations"
    data = client.get(url, params={"study": study["id"]}, headers=admin_headers).json()
    assert data["count"] == 2  # the tutorial is practice
    by_step = {s.instruction for s in steps}
    for record in data["data"]:
        assert record["study"] == "pilot-2026" and record["study_id"] == study["id"]
        assert record["instruction"] in by_step
        assert record["seed"]["case"] in {"other_object_same_fold", "expert_same_object",
                                          "crowd_same_object", "default"}  # fmt: skip
        assert (
            record["object"]
            == client.get(
                f"/api/v1/admin/objects/{record['object_id']}", headers=admin_headers
            ).json()["name"]
        )  # the same ids in the API and the export
    experts = client.get(
        url, params={"study": study["id"], "source": "expert"}, headers=admin_headers
    ).json()
    assert {r["instruction"] for r in experts["data"]} <= by_step
    zipped = client.get(
        "/api/v1/admin/export/robobarista.zip", params={"study": study["id"]}, headers=admin_headers
    )
    assert zipped.status_code == 200
    with zipfile.ZipFile(io.BytesIO(zipped.content)) as archive:
        archive.extractall(tmp_path)
    exported = read_dataset(tmp_path / "robobarista")
    assert {d.uuid for d in exported.demonstrations("crowd")} == {r["uuid"] for r in data["data"]}
    assert set(exported.objects) == {r["object"] for r in data["data"]} | {
        r["object"] for r in experts["data"]
    }
    missing = client.get(url, params={"study": 424242}, headers=admin_headers)
    assert missing.status_code == 404 and "no study 424242" in missing.text


@pytest.mark.parametrize(
    ("body", "where", "message"),
    [
        ({"tasks": [{"step_id": 999999}]}, ["body", "tasks", 0, "step_id"], "no served task"),
        ({"tasks": [{"step_id": 1}, {"step_id": 1}]}, ["body", "tasks", 1, "step_id"], "twice"),
        (
            {"tasks": [{"step_id": 1}], "tutorial_step_id": 1},
            ["body", "tasks", 0, "step_id"],
            "tutorial is practice",
        ),
        ({"tasks": []}, ["body", "tasks"], "at least 1"),
        ({"tasks": [{"step_id": 1}], "session_size": 0}, ["body", "session_size"], "greater"),
        ({"tasks": [{"step_id": 1, "target": "3"}]}, ["body", "tasks", 0, "target"], "integer"),
        ({"tasks": [{"step_id": 1}], "colour": "red"}, ["body", "colour"], "Extra inputs"),
        ({"tasks": [{"step_id": 1}], "name": "a b"}, ["body", "name"], "pattern"),
    ],
)
def test_bad_studies_are_refused_naming_the_field(
    client: TestClient,
    admin_headers: dict[str, str],
    body: dict[str, Any],
    where: list[Any],
    message: str,
) -> None:
    response = client.post(STUDIES, json={"name": "bad", **body}, headers=admin_headers)
    assert response.status_code == 422, response.text
    errors = response.json()["detail"]
    assert any(e["loc"] == where and message in e["msg"] for e in errors), errors
    assert client.get(STUDIES, headers=admin_headers).json()["count"] == 0  # nothing stored


def test_bad_links_and_study_changes_are_refused(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    study = make_study(client, admin_headers, [served_steps(db, 1)[0].id])
    again = client.post(STUDIES, json={"name": "pilot-2026", "tasks": [{"step_id": 1}]},
                        headers=admin_headers)  # fmt: skip
    assert again.status_code == 409 and "exists already" in again.text
    expiring = client.post(
        f"{STUDIES}/{study['id']}/links",
        json={"kind": "mturk", "expires_in_days": 3},
        headers=admin_headers,
    )
    assert expiring.status_code == 422 and "only invite links expire" in expiring.text
    kind = client.post(f"{STUDIES}/{study['id']}/links", json={"kind": "email"},
                       headers=admin_headers)  # fmt: skip
    assert kind.status_code == 422
    other = make_study(client, admin_headers, [served_steps(db, 1)[0].id], name="other")
    link = make_link(client, admin_headers, other["id"], "invite")
    wrong = client.delete(f"{STUDIES}/{study['id']}/links/{link['id']}", headers=admin_headers)
    assert wrong.status_code == 404 and f"no link {link['id']} of study" in wrong.text
    cleared = client.patch(f"{STUDIES}/{study['id']}", json={"tasks": None}, headers=admin_headers)
    assert cleared.status_code == 422 and "needs its tasks" in cleared.text
    status = client.put(f"{STUDIES}/{study['id']}/status", json={"status": "stopped"},
                        headers=admin_headers)  # fmt: skip
    assert status.status_code == 422
    assert client.get(f"{STUDIES}/424242", headers=admin_headers).status_code == 404


def test_a_manual_that_a_study_uses_is_versioned_not_edited_in_place(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    step = served_steps(db, 1)[0]
    make_study(client, admin_headers, [step.id])
    manual_id, part_id = step.manual_id, step.part_id
    saved = client.put(
        f"/api/v1/admin/manuals/{manual_id}",
        json={"steps": [{"part_id": part_id, "instruction": "Turn it the other way"}]},
        headers=admin_headers,
    )
    assert saved.status_code == 200 and saved.json()["versioned"] is True
    db.expire_all()
    assert db.get(models.ManualStep, step.id) is not None  # the study's task stays


def test_an_invite_names_a_study_row(
    client: TestClient, admin_headers: dict[str, str], settings: Settings, db: Session
) -> None:
    """Personal invites (POST /admin/invites) and the first entry through a signed invite
    of a new study name make the study's row (it serves every task)."""
    made = client.post(
        "/api/v1/admin/invites", json={"study": "wave-3", "participant": "p-7"},
        headers=admin_headers,
    )  # fmt: skip
    assert made.status_code == 201
    listed = client.get(STUDIES, headers=admin_headers).json()["data"]
    assert [s["name"] for s in listed] == ["wave-3"] and listed[0]["every_task"]
    _, session = enter(client, {"marketplace": "invite", "invite": made.json()["code"]})
    assert db.get(models.WorkSession, session["id"]).study_id == listed[0]["id"]  # type: ignore[union-attr]
