"""The whole crowd flow through HTTP, for each marketplace style, on each backend."""

from __future__ import annotations

import gzip
from typing import Any

import numpy as np
import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient

from server import models
from server.config import Settings
from server.security import prolific_completion_code
from tests.server.helpers import (
    demonstration_body,
    enter,
    invite_entry,
    mturk_entry,
    prolific_entry,
)


def _parse_ply(data: bytes) -> tuple[np.ndarray, list[str]]:
    header_end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:header_end].decode("ascii").splitlines()
    assert header[:2] == ["ply", "format binary_little_endian 1.0"]
    n = int(header[2].split()[-1])
    props = [line.split()[-1] for line in header if line.startswith("property")]
    dtype = [(p, "<f4") for p in props[:3]] + [(p, "u1") for p in props[3:]]
    vertices = np.frombuffer(data[header_end:], dtype=dtype)
    assert len(vertices) == n
    return vertices, props


def _walk_session(
    client: TestClient, headers: dict[str, str], session: dict[str, Any], engine: sa.Engine
) -> None:
    kinds = [a["kind"] for a in session["assignments"]]
    assert kinds == ["tutorial"] + ["task"] * 10
    for item in session["assignments"]:
        payload = client.get(f"/api/v1/assignments/{item['id']}", headers=headers)
        assert payload.status_code == 200, payload.text
        data = payload.json()
        assert data["seed"]["case"] in {"other_object_same_fold", "expert_same_object"}
        assert data["seed"]["waypoints"]
        assert data["part"]["frame"]["rotation"] and data["part"]["points"]
        assert data["part"]["joint"]["type"] in {"revolute", "prismatic", "press"}
        assert data["manual"]["steps"][data["manual"]["step"]]["instruction"] == data["instruction"]
        body = demonstration_body(f"key-{item['id']}-abcdef")
        response = client.post(
            f"/api/v1/assignments/{item['id']}/demonstration", json=body, headers=headers
        )
        assert response.status_code == 201, response.text
        retry = client.post(
            f"/api/v1/assignments/{item['id']}/demonstration", json=body, headers=headers
        )
        assert retry.status_code == 200
        assert retry.json()["id"] == response.json()["id"]
    with engine.connect() as connection:
        stored = connection.execute(
            sa.select(sa.func.count())
            .select_from(models.CrowdDemonstration)
            .where(models.CrowdDemonstration.assignment_id.is_not(None))
        ).scalar_one()
    assert stored == 11


def test_crowd_flow_invite(client: TestClient, settings: Settings, engine: sa.Engine) -> None:
    headers, session = enter(client, invite_entry(settings, participant="p-001"))
    early = client.post(f"/api/v1/sessions/{session['id']}/complete", headers=headers)
    assert early.status_code == 409 and "not submitted" in early.json()["detail"]
    _walk_session(client, headers, session, engine)
    done = client.post(f"/api/v1/sessions/{session['id']}/complete", headers=headers)
    assert done.status_code == 200, done.text
    code = done.json()["completion_code"]
    assert len(code) == 10 and done.json()["redirect_url"] is None
    again = client.post(f"/api/v1/sessions/{session['id']}/complete", headers=headers)
    assert again.json()["completion_code"] == code
    status = client.get(f"/api/v1/sessions/{session['id']}", headers=headers).json()
    assert status["status"] == "completed" and status["remaining"] == 0


def test_an_invite_reopened_after_completion_gives_the_same_code(
    client: TestClient, settings: Settings, engine: sa.Engine
) -> None:
    entry = invite_entry(settings)  # a plain invite: the worker is this browser
    headers, session = enter(client, entry)
    _walk_session(client, headers, session, engine)
    code = client.post(f"/api/v1/sessions/{session['id']}/complete", headers=headers).json()
    _, again = enter(client, entry, headers=headers)  # a new tab, the browser reopened
    assert again["id"] == session["id"] and again["status"] == "completed"
    assert again["remaining"] == 0
    done = client.post(f"/api/v1/sessions/{again['id']}/complete", headers=headers).json()
    assert done["completion_code"] == code["completion_code"]
    _, stranger = enter(client, entry)  # the link in another browser: another worker
    assert stranger["id"] != session["id"] and stranger["status"] == "open"


def test_crowd_flow_mturk(client: TestClient, engine: sa.Engine) -> None:
    preview = client.post(
        "/api/v1/sessions",
        json={
            "marketplace": "mturk",
            "assignmentId": "ASSIGNMENT_ID_NOT_AVAILABLE",
            "hitId": "HIT1",
        },
    )
    assert preview.status_code == 200 and preview.json()["mode"] == "preview"
    assert preview.json()["token"] is None
    with engine.connect() as connection:
        assert (
            connection.execute(
                sa.select(sa.func.count()).select_from(models.WorkSession)
            ).scalar_one()
            == 0
        )
    headers, session = enter(client, mturk_entry())
    reload_headers, reloaded = enter(client, mturk_entry(), headers=headers)  # a reload
    assert reloaded["id"] == session["id"]
    _walk_session(client, reload_headers, session, engine)
    done = client.post(f"/api/v1/sessions/{session['id']}/complete", headers=headers).json()
    form = done["submit_form"]
    assert form["action"] == "https://workersandbox.mturk.com/mturk/externalSubmit"
    assert form["fields"] == {"assignmentId": "ASSIGN1", "completion_code": done["completion_code"]}


def test_crowd_flow_prolific(client: TestClient, settings: Settings, engine: sa.Engine) -> None:
    headers, session = enter(client, prolific_entry())
    _walk_session(client, headers, session, engine)
    done = client.post(f"/api/v1/sessions/{session['id']}/complete", headers=headers).json()
    code = prolific_completion_code(settings=settings, study="STUDY1")
    assert done["completion_code"] == code
    assert done["redirect_url"] == f"https://app.prolific.com/submissions/complete?cc={code}"


def test_second_session_has_no_tutorial_and_no_repeats(
    client: TestClient, settings: Settings
) -> None:
    headers, first = enter(client, prolific_entry(session="S1"))
    for item in first["assignments"]:
        response = client.post(
            f"/api/v1/assignments/{item['id']}/demonstration",
            json=demonstration_body(f"k1-{item['id']}-xxxxxx"),
            headers=headers,
        )
        assert response.status_code == 201
    _, second = enter(client, prolific_entry(session="S2"), headers=headers)
    # 17 steps: tutorial + 10 in the first session, the 6 others now.
    assert [a["kind"] for a in second["assignments"]] == ["task"] * 6
    blocked = client.post("/api/v1/sessions", json=prolific_entry(session="S3"), headers=headers)
    assert blocked.status_code == 409 and "no task is left" in blocked.json()["detail"]


def test_scene_ply_is_gzip_binary_little_endian(client: TestClient, settings: Settings) -> None:
    headers, session = enter(client, invite_entry(settings))
    first = session["assignments"][0]["id"]
    scene_url = client.get(f"/api/v1/assignments/{first}", headers=headers).json()["scene"]
    response = client.get(scene_url["url"], params={"lod": 0}, headers=headers)
    assert response.status_code == 200
    assert response.headers["content-encoding"] == "gzip"
    raw = (
        gzip.decompress(response.read())
        if response.content[:2] == b"\x1f\x8b"
        else (response.content)
    )
    vertices, props = _parse_ply(raw)
    assert props == ["x", "y", "z", "red", "green", "blue"]
    assert len(vertices) == min(scene_url["n_points"], settings.scene_lod_points[0])
    assert np.all(np.isfinite(vertices["x"]))


@pytest.mark.parametrize("lod", [-1, 3, "fine"])
def test_scene_ply_bad_lod_is_422(client: TestClient, settings: Settings, lod: Any) -> None:
    headers, session = enter(client, invite_entry(settings))
    first = session["assignments"][0]["id"]
    response = client.get(
        f"/api/v1/assignments/{first}/scene.ply", params={"lod": lod}, headers=headers
    )
    assert response.status_code == 422
    assert "lod" in response.text
