"""The owner's side of the learning loop over HTTP: jobs, the model registry, API keys;
every write in the audit log. (Who may call which route: test_api_admin's matrix.)"""

from __future__ import annotations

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
from server.services import registry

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
