"""The owner's side of the learning loop over HTTP: jobs, the model registry, API keys;
every write in the audit log. (Who may call which route: test_api_admin's matrix.)"""

from __future__ import annotations

import datetime as dt
import io
import zipfile
from pathlib import Path

import numpy as np
import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from robobarista_core.dataset.model import PointCloud
from robobarista_core.learning import TransferModel, load
from server import models
from server.blobstore import BlobStore
from server.services import api_keys, jobs, registry
from server.services.admins import create_admin
from tests.server.helpers import login

API = "/api/v1/admin"


def _audit(db: Session, action: str) -> list[models.AuditEntry]:
    return list(
        db.scalars(sa.select(models.AuditEntry).where(models.AuditEntry.action == action)).all()
    )


def test_owner_enqueues_lists_and_cancels_jobs(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    created = client.post(
        f"{API}/jobs",
        json={"kind": "retrain", "model": "ours", "preset": "quick", "config": {"epochs": 2}},
        headers=admin_headers,
    )
    assert created.status_code == 201, created.text
    job = created.json()
    assert job["kind"] == "retrain" and job["status"] == "queued" and job["attempts"] == 0
    assert job["payload"]["trigger"] == "asked by admin" and job["payload"]["config"] == {
        "epochs": 2
    }
    assert job["progress"] == {k: None for k in job["progress"]}
    listed = client.get(f"{API}/jobs", params={"status": "queued"}, headers=admin_headers).json()
    assert listed["count"] == 1 and listed["data"][0]["id"] == job["id"]
    assert (
        client.get(f"{API}/jobs", params={"kind": "segment"}, headers=admin_headers).json()["count"]
        == 0
    )
    cancelled = client.post(f"{API}/jobs/{job['id']}/cancel", headers=admin_headers)
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
    again = client.post(f"{API}/jobs/{job['id']}/cancel", headers=admin_headers)
    assert again.status_code == 409 and "already cancelled" in again.text
    assert client.get(f"{API}/jobs/424242", headers=admin_headers).status_code == 404
    assert [e.target for e in _audit(db, "job.create")] == [f"job:{job['id']}"]
    assert len(_audit(db, "job.cancel")) == 1


def test_bad_job_requests_are_refused_with_the_field_named(
    client: TestClient, admin_headers: dict[str, str]
) -> None:
    cases = [
        ({"kind": "retrain", "model": "nope"}, 422, ["body", "model"]),
        ({"kind": "retrain", "config": {"epochs": "many"}}, 422, ["body", "config"]),
        ({"kind": "retrain", "preset": "huge"}, 422, ["body", "retrain", "preset"]),
        ({"kind": "segment"}, 422, ["body"]),
        ({"kind": "evaluate"}, 422, ["body", "evaluate", "version"]),
    ]
    for body, status, loc in cases:
        response = client.post(f"{API}/jobs", json=body, headers=admin_headers)
        assert response.status_code == status, (body, response.text)
        assert response.json()["detail"][0]["loc"] == loc, (body, response.text)
    missing = client.post(
        f"{API}/jobs", json={"kind": "evaluate", "version": 99}, headers=admin_headers
    )
    assert missing.status_code == 404 and "no model version 99" in missing.text


def test_registry_lists_versions_and_serves_their_artefacts(
    client: TestClient,
    admin_headers: dict[str, str],
    served: tuple[models.ModelVersion, TransferModel],
    synth_dataset: object,
    tmp_path: Path,
) -> None:
    version, model = served
    listed = client.get(f"{API}/models", headers=admin_headers).json()
    assert listed["count"] == 1
    public = listed["data"][0]
    assert public["status"] == "serving" and public["model_name"] == "similarity-weights"
    assert "crowd_ids" not in public["training"] and public["training"]["crowd_demonstrations"] > 0
    detail = client.get(f"{API}/models/{version.id}", headers=admin_headers).json()
    assert detail["training"]["crowd_ids"] == version.training["crowd_ids"]
    assert detail["artifact_url"] == f"{API}/models/{version.id}/artifact.zip"
    assert detail["plots"] == {} and detail["evaluation"] is None
    plot = client.get(f"{API}/models/{version.id}/plots/accuracy_curves.png", headers=admin_headers)
    assert plot.status_code == 404 and "not evaluated yet" in plot.text
    assert (
        client.get(f"{API}/models/{version.id}/plots/x.png", headers=admin_headers).status_code
        == 422
    )
    artefact = client.get(detail["artifact_url"], headers=admin_headers)
    assert artefact.headers["content-type"] == "application/zip"
    with zipfile.ZipFile(io.BytesIO(artefact.content)) as archive:
        archive.extractall(tmp_path / "model")
    loaded = load(tmp_path / "model")
    cloud = PointCloud.make(np.random.default_rng(1).normal(scale=0.04, size=(300, 3)))
    assert loaded.predict(cloud, "turn the knob") == model.predict(cloud, "turn the knob")
    assert client.get(f"{API}/models/9", headers=admin_headers).status_code == 404


def test_owner_promotes_and_rolls_back_by_hand(
    client: TestClient,
    admin_headers: dict[str, str],
    db: Session,
    blobs: BlobStore,
    served: tuple[models.ModelVersion, TransferModel],
) -> None:
    first, model = served
    nothing = client.post(f"{API}/models/rollback", headers=admin_headers)
    assert nothing.status_code == 409 and "no earlier serving version" in nothing.text
    second = registry.add_candidate(
        db=db, blobs=blobs, model=model, training=first.training, job_id=None, parent_id=first.id
    )
    promoted = client.post(f"{API}/models/{second.id}/promote", headers=admin_headers)
    assert promoted.status_code == 200 and promoted.json()["status"] == "serving"
    assert promoted.json()["previous_id"] == first.id
    twice = client.post(f"{API}/models/{second.id}/promote", headers=admin_headers)
    assert twice.status_code == 409 and "serving already" in twice.text
    back = client.post(f"{API}/models/rollback", headers=admin_headers)
    assert back.status_code == 200 and back.json()["id"] == first.id
    statuses = {
        v["id"]: v["status"]
        for v in client.get(f"{API}/models", headers=admin_headers).json()["data"]
    }
    assert statuses == {first.id: "serving", second.id: "retired"}
    (promotion,) = _audit(db, "model.promote")
    assert promotion.before == {"serving": first.id} and promotion.after == {"serving": second.id}
    (rollback,) = _audit(db, "model.rollback")
    assert rollback.before == {"serving": second.id} and rollback.after == {"serving": first.id}


def test_api_keys_are_shown_once_work_and_are_revoked(
    client: TestClient, admin_headers: dict[str, str], db: Session, serving: models.ModelVersion
) -> None:
    created = client.post(f"{API}/api-keys", json={"name": "arm 1"}, headers=admin_headers)
    assert created.status_code == 201, created.text
    key = created.json()
    assert key["key"].startswith("rbk_") and key["prefix"] == key["key"][:10]
    listed = client.get(f"{API}/api-keys", headers=admin_headers).json()
    assert listed["count"] == 1 and "key" not in listed["data"][0]
    stored = db.scalar(sa.select(models.ApiKey.key_hash))
    assert stored is not None and key["key"] not in stored and len(stored) == 64
    client.app.state.serving.refresh()  # type: ignore[attr-defined]
    body = {"points": [[0.0, 0.0, 0.01]] * 5, "instruction": "push the button"}
    robot = {"X-API-Key": key["key"]}
    assert client.post("/api/v1/predict", json=body, headers=robot).status_code == 200
    revoked = client.post(f"{API}/api-keys/{key['id']}/revoke", headers=admin_headers)
    assert revoked.status_code == 200 and revoked.json()["revoked_at"] is not None
    assert client.post("/api/v1/predict", json=body, headers=robot).status_code == 401
    again = client.post(f"{API}/api-keys/{key['id']}/revoke", headers=admin_headers)
    assert again.status_code == 409
    bad = client.post(f"{API}/api-keys", json={"name": "a/b"}, headers=admin_headers)
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "name"]
    assert len(_audit(db, "api_key.create")) == 1 and len(_audit(db, "api_key.revoke")) == 1


def test_owner_retries_a_failed_or_cancelled_job_as_a_new_one(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    failed = jobs.enqueue_job(db=db, kind="evaluate", payload={"version": 7}, max_attempts=2)
    claim = jobs.claim_next_job(db=db, worker_name="w1", lease_s=60)
    assert claim is not None and claim.job_id == failed.id
    jobs.finish_job(db=db, claim=claim, error="TrajectoryError: waypoint 5")
    retried = client.post(f"{API}/jobs/{failed.id}/retry", headers=admin_headers)
    assert retried.status_code == 201, retried.text
    copy = retried.json()
    assert copy["id"] != failed.id and copy["status"] == "queued" and copy["attempts"] == 0
    assert copy["kind"] == "evaluate" and copy["max_attempts"] == 2 and copy["error"] is None
    assert copy["payload"] == {"version": 7, "retry_of": failed.id}
    old = client.get(f"{API}/jobs/{failed.id}", headers=admin_headers).json()
    assert old["status"] == "failed" and old["error"] == "TrajectoryError: waypoint 5"
    (entry,) = _audit(db, "job.retry")
    assert entry.target == f"job:{failed.id}" and entry.actor == "admin"
    assert entry.before == {"status": "failed"} and entry.after == {
        "job": copy["id"],
        "kind": "evaluate",
    }
    cancelled = client.post(f"{API}/jobs/{copy['id']}/cancel", headers=admin_headers).json()
    assert cancelled["status"] == "cancelled"
    again = client.post(f"{API}/jobs/{copy['id']}/retry", headers=admin_headers)
    assert again.status_code == 201 and again.json()["payload"]["retry_of"] == copy["id"]


def test_a_queued_running_or_succeeded_job_is_not_retried(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    running = jobs.enqueue_job(db=db, kind="evaluate", payload={"version": 1})
    assert jobs.claim_next_job(db=db, worker_name="w1", lease_s=60) is not None
    queued = jobs.enqueue_job(db=db, kind="evaluate", payload={"version": 2})
    done = jobs.enqueue_job(db=db, kind="evaluate", payload={"version": 3})
    db.execute(sa.update(models.Job).where(models.Job.id == done.id).values(status="succeeded"))
    db.commit()
    for job, state in ((running, "running"), (queued, "queued"), (done, "succeeded")):
        refused = client.post(f"{API}/jobs/{job.id}/retry", headers=admin_headers)
        assert refused.status_code == 409, refused.text
        assert f"job {job.id} is {state}: only a failed or cancelled job" in refused.text
    missing = client.post(f"{API}/jobs/424242/retry", headers=admin_headers)
    assert missing.status_code == 404
    assert jobs.list_jobs(db=db)[1] == 3 and _audit(db, "job.retry") == []


def test_a_labeller_may_not_retry_promote_or_roll_back(
    client: TestClient,
    admin_headers: dict[str, str],
    db: Session,
    serving: models.ModelVersion,
) -> None:
    job = jobs.enqueue_job(db=db, kind="evaluate", payload={"version": 1})
    jobs.cancel_job(db=db, job_id=job.id, admin=None)
    create_admin(db=db, username="lab", password="labeller-password", role="labeller")
    labeller = login(client, "lab", "labeller-password")
    for path, body in (
        (f"jobs/{job.id}/retry", None),
        (f"models/{serving.id}/promote", {"reason": "mine is better"}),
        ("models/rollback", {"reason": "mine is better"}),
    ):
        refused = client.post(f"{API}/{path}", json=body, headers=labeller)
        assert refused.status_code == 403 and "owners only" in refused.text, path
    assert jobs.list_jobs(db=db)[1] == 1 and _audit(db, "job.retry") == []


def test_promotion_and_rollback_keep_their_reason_in_the_audit_log(
    client: TestClient,
    admin_headers: dict[str, str],
    db: Session,
    blobs: BlobStore,
    served: tuple[models.ModelVersion, TransferModel],
) -> None:
    first, model = served
    second = registry.add_candidate(
        db=db, blobs=blobs, model=model, training=first.training, job_id=None, parent_id=first.id
    )
    too_long = client.post(
        f"{API}/models/{second.id}/promote", json={"reason": "x" * 501}, headers=admin_headers
    )
    assert too_long.status_code == 422 and too_long.json()["detail"][0]["loc"] == [
        "body",
        "reason",
    ]
    for bad in ({"reason": ""}, {"reason": 3}, {"why": "a"}):
        refused = client.post(f"{API}/models/{second.id}/promote", json=bad, headers=admin_headers)
        assert refused.status_code == 422, (bad, refused.text)
    assert registry.serving_version(db=db).id == first.id  # type: ignore[union-attr]
    why = "the guard refused on noise: fold spread ± 7.6 points"
    promoted = client.post(
        f"{API}/models/{second.id}/promote", json={"reason": why}, headers=admin_headers
    )
    assert promoted.status_code == 200 and promoted.json()["status"] == "serving"
    back = client.post(
        f"{API}/models/rollback", json={"reason": "robots drop cups"}, headers=admin_headers
    )
    assert back.status_code == 200 and back.json()["id"] == first.id
    (promotion,) = _audit(db, "model.promote")
    assert promotion.after == {"serving": second.id, "reason": why}
    (rollback,) = _audit(db, "model.rollback")
    assert rollback.after == {"serving": first.id, "reason": "robots drop cups"}
    too_long_back = client.post(
        f"{API}/models/rollback", json={"reason": "y" * 501}, headers=admin_headers
    )
    assert too_long_back.status_code == 422 and len(_audit(db, "model.rollback")) == 1


def test_an_api_key_records_when_a_robot_last_used_it_once_a_minute(
    client: TestClient, admin_headers: dict[str, str], db: Session, serving: models.ModelVersion
) -> None:
    created = client.post(f"{API}/api-keys", json={"name": "arm 2"}, headers=admin_headers).json()
    assert created["last_used_at"] is None
    client.app.state.serving.refresh()  # type: ignore[attr-defined]
    body = {"points": [[0.0, 0.0, 0.01]] * 5, "instruction": "push the button"}
    robot = {"X-API-Key": created["key"]}
    before = dt.datetime.now(dt.UTC)
    assert client.post("/api/v1/predict", json=body, headers=robot).status_code == 200

    def last_used() -> dt.datetime | None:
        (row,) = client.get(f"{API}/api-keys", headers=admin_headers).json()["data"]
        value = row["last_used_at"]
        return None if value is None else dt.datetime.fromisoformat(value)

    first = last_used()
    assert first is not None
    first_utc = first if first.tzinfo else first.replace(tzinfo=dt.UTC)
    assert before - dt.timedelta(seconds=1) <= first_utc <= dt.datetime.now(dt.UTC)
    assert client.post("/api/v1/predict", json=body, headers=robot).status_code == 200
    assert last_used() == first  # within the minute: not written again
    older = dt.datetime.now(dt.UTC) - api_keys.LAST_USED_EVERY - dt.timedelta(seconds=5)
    db.execute(sa.update(models.ApiKey).values(last_used_at=older))
    db.commit()
    assert client.post("/api/v1/predict", json=body, headers=robot).status_code == 200
    renewed = last_used()
    assert renewed is not None and renewed > first
    revoked = client.post(f"{API}/api-keys/{created['id']}/revoke", headers=admin_headers)
    assert revoked.status_code == 200
    assert client.post("/api/v1/predict", json=body, headers=robot).status_code == 401
    assert last_used() == renewed  # a refused key is not "used"


def test_a_job_names_the_demonstrations_it_skipped_with_their_tasks(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    demo = db.scalars(sa.select(models.CrowdDemonstration).limit(1)).one()
    running = jobs.enqueue_job(db=db, kind="retrain")
    claim = jobs.claim_next_job(db=db, worker_name="w1", lease_s=60)
    assert claim is not None
    why = "waypoint 5: the gripper changes from open to holding while the pose moves"
    skipped = [{"demonstration": demo.id, "reason": why}, {"demonstration": 999999, "reason": "x"}]
    jobs.heartbeat(db=db, claim=claim, lease_s=60, progress={"phase": "data", "skipped": skipped})
    shown = client.get(f"{API}/jobs/{running.id}", headers=admin_headers).json()
    assert shown["skipped"] == [
        {"demonstration": demo.id, "source": "crowd", "reason": why, "step_id": demo.step_id},
        {"demonstration": 999999, "source": "crowd", "reason": "x", "step_id": None},
    ]
    expert = db.scalars(sa.select(models.ExpertDemonstration).limit(1)).one()
    odd = [
        {"demonstration": "7"},
        "8",
        {"demonstration": True},
        {"demonstration": 3, "source": "robot"},
        {"demonstration": demo.id},
        {"demonstration": expert.id, "source": "expert", "reason": "y"},
    ]
    jobs.finish_job(db=db, claim=claim, result={"skipped": odd})
    listed = client.get(f"{API}/jobs", headers=admin_headers).json()["data"]
    assert [j["skipped"] for j in listed] == [
        [
            {"demonstration": demo.id, "source": "crowd", "reason": "", "step_id": demo.step_id},
            {
                "demonstration": expert.id,
                "source": "expert",
                "reason": "y",
                "step_id": expert.step_id,
            },
        ]
    ]
