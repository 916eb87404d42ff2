"""Expert demonstrations from the dashboard: the expert mode's task (from the consensus or
a neutral approach), its submission (a labeller may), retries, bad input, the export
under ``expert/`` and the gold task in the quality view."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from typing import Any

import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import read_dataset
from server import models
from server.services.admins import create_admin
from server.services.seeding import DEFAULT_SEED
from server.services.trajectories import trajectory_rows
from tests.server.helpers import good_waypoints, login

TASKS = "/api/v1/admin/expert/tasks"


def a_task_with_crowd_and_no_expert(db: Session) -> models.ManualStep:
    with_expert = sa.select(models.ExpertDemonstration.step_id).where(
        models.ExpertDemonstration.step_id.is_not(None)
    )
    step = db.scalar(
        sa.select(models.ManualStep)
        .where(models.ManualStep.id.in_(sa.select(models.CrowdDemonstration.step_id)))
        .where(models.ManualStep.id.not_in(with_expert))
        .order_by(models.ManualStep.id)
    )
    if step is None:  # the synthetic set has an expert per instruction: remove one
        step = db.scalar(
            sa.select(models.ManualStep)
            .where(models.ManualStep.id.in_(sa.select(models.CrowdDemonstration.step_id)))
            .order_by(models.ManualStep.id)
        )
        assert step is not None
        db.execute(
            sa.delete(models.ExpertDemonstration).where(
                models.ExpertDemonstration.step_id == step.id
            )
        )
        db.commit()
    return step


def test_expert_mode_starts_from_the_consensus_or_a_neutral_approach(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    step = a_task_with_crowd_and_no_expert(db)
    quality = client.get(f"/api/v1/admin/quality/tasks/{step.id}", headers=admin_headers).json()
    consensus = next(d for d in quality["demonstrations"] if d["consensus"])
    task = client.get(f"{TASKS}/{step.id}", headers=admin_headers).json()
    assert task["start"] == "consensus" and task["start_demonstration_id"] == consensus["id"]
    assert task["seed"]["waypoints"] == consensus["waypoints"]
    assert task["instruction"] == step.instruction and task["experts"] == []
    assert task["scene"]["url"] == f"/api/v1/admin/scenes/{task['scene_id']}/scene.ply"
    neutral = client.get(
        f"{TASKS}/{step.id}", params={"start": "neutral"}, headers=admin_headers
    ).json()
    assert neutral["start"] == "neutral" and len(neutral["seed"]["waypoints"]) == len(DEFAULT_SEED)
    bad = client.get(f"{TASKS}/{step.id}", params={"start": "expert"}, headers=admin_headers)
    assert bad.status_code == 422
    missing = client.get(f"{TASKS}/424242", headers=admin_headers)
    assert missing.status_code == 404 and "no task (manual step) 424242" in missing.text


def test_a_labeller_records_an_expert_demonstration_exported_under_expert(
    client: TestClient,
    admin_headers: dict[str, str],
    db: Session,
    tmp_path: Path,
) -> None:
    step = a_task_with_crowd_and_no_expert(db)
    create_admin(db=db, username="lab", password="labeller-password", role="labeller")
    labeller = login(client, "lab", "labeller-password")
    body = {"idempotency_key": "expert-key-1", "waypoints": good_waypoints(), "start": "consensus"}
    made = client.post(f"{TASKS}/{step.id}/demonstrations", json=body, headers=labeller)
    assert made.status_code == 201, made.text
    again = client.post(f"{TASKS}/{step.id}/demonstrations", json=body, headers=labeller)
    assert again.status_code == 200 and again.json() == made.json()
    other = {**body, "waypoints": good_waypoints()[:3]}
    clash = client.post(f"{TASKS}/{step.id}/demonstrations", json=other, headers=labeller)
    assert clash.status_code == 409 and "expert-key-1" in clash.text
    stored = db.scalars(
        sa.select(models.ExpertDemonstration).where(models.ExpertDemonstration.step_id == step.id)
    ).all()
    assert len(stored) == 1 and stored[0].expert_name == "lab"
    audit = db.scalars(
        sa.select(models.AuditEntry).where(models.AuditEntry.action == "expert.create")
    ).all()
    assert len(audit) == 1 and audit[0].actor == "lab" and audit[0].after is not None
    assert audit[0].after["step_id"] == step.id
    # the task is now gold, and the export carries it under expert/ with its step
    task = client.get(f"/api/v1/admin/quality/tasks/{step.id}", headers=admin_headers).json()
    assert task["task"]["gold"] and task["task"]["median_dtw_mt_to_expert"] is not None
    zipped = client.get("/api/v1/admin/export/robobarista.zip", headers=admin_headers)
    with zipfile.ZipFile(io.BytesIO(zipped.content)) as archive:
        archive.extractall(tmp_path)
    exported = read_dataset(tmp_path / "robobarista")
    (expert,) = [d for d in exported.demonstrations("expert") if d.uuid == made.json()["uuid"]]
    obj = exported.objects[expert.object_id]
    manual = next(m for m in obj.manuals if m.id == step.manual.name)
    assert expert.manual_id == step.manual.name and expert.step == step.position
    assert manual.steps[step.position].instruction == step.instruction
    assert expert.part_id == step.part.name and expert.worker_id == "lab"
    assert trajectory_rows(expert.trajectory) == stored[0].waypoints  # exactly as recorded


def test_bad_expert_demonstrations_are_refused_naming_the_waypoint(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    url = f"{TASKS}/1/demonstrations"
    waypoints = good_waypoints()
    waypoints[2]["rotation"] = [0.0, 0.0, 0.0, 2.0]
    cases: list[tuple[dict[str, Any], list[Any], str]] = [
        ({"waypoints": waypoints}, ["body", "waypoints", 2, "rotation"], "norm"),
        ({"waypoints": good_waypoints()[:1]}, ["body", "waypoints"], "at least 2"),
        ({"start": "seed"}, ["body", "start"], "consensus"),
        ({"idempotency_key": "short"}, ["body", "idempotency_key"], "at least 8"),
        ({"session": 3}, ["body", "session"], "Extra inputs"),
    ]
    for change, where, message in cases:
        body = {"idempotency_key": "bad-expert-1", "waypoints": good_waypoints(),
                "start": "neutral", **change}  # fmt: skip
        response = client.post(url, json=body, headers=admin_headers)
        assert response.status_code == 422, (change, response.text)
        assert any(
            e["loc"][: len(where)] == where and message in e["msg"]
            for e in response.json()["detail"]
        ), (change, response.json())
    far = good_waypoints()
    far[0]["translation"] = [5.0, 0.0, 0.0]
    response = client.post(
        url, json={"idempotency_key": "bad-expert-2", "waypoints": far, "start": "neutral"},
        headers=admin_headers,
    )  # fmt: skip
    assert response.status_code == 422 and "outside the workspace" in response.text
    before = db.scalar(sa.select(sa.func.count()).select_from(models.ExpertDemonstration))
    missing = client.post(
        f"{TASKS}/424242/demonstrations",
        json={"idempotency_key": "bad-expert-3", "waypoints": good_waypoints(), "start": "neutral"},
        headers=admin_headers,
    )
    assert missing.status_code == 404
    after = db.scalar(sa.select(sa.func.count()).select_from(models.ExpertDemonstration))
    assert after == before  # nothing stored
