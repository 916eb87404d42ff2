"""Admin API: every admin route refuses anonymous callers and worker tokens, and
labellers where it is the owner's (route by route, from the app's routes); login;
dashboard views; exports."""

from __future__ import annotations

import io
import tempfile
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi import APIRouter
from fastapi.dependencies.models import Dependant
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import read_dataset
from robobarista_core.dataset.model import Dataset
from robobarista_core.learning import TransferModel
from server import models
from server.api.deps import get_owner
from server.api.main import api_router
from server.blobstore import BlobStore
from server.config import Settings
from server.main import API_PREFIX, create_app
from server.services import registry
from server.services.admins import create_admin, ensure_first_admin
from server.services.api_keys import create_api_key
from server.services.jobs import enqueue_job
from tests.server.helpers import demonstration_body, enter, invite_entry, login


def _api_routes(router: APIRouter) -> Iterator[APIRoute]:
    """Every APIRoute under ``router``, through the routers it includes."""
    for route in router.routes:
        included = getattr(route, "original_router", None)
        if isinstance(included, APIRouter):
            yield from _api_routes(included)
        elif isinstance(route, APIRoute):
            yield route


def _needs(dependant: Dependant, call: Callable[..., Any]) -> bool:
    """Whether ``call`` is among a route's dependencies, however deep."""
    return any(d.call is call or _needs(d, call) for d in dependant.dependencies)


def _admin_routes() -> list[tuple[str, str, bool]]:
    """(method, path, owners only) of every admin operation of the app."""
    routes = sorted(
        (method, API_PREFIX + route.path, _needs(route.dependant, get_owner))
        for route in _api_routes(api_router)
        if route.path.startswith("/admin") and route.path != "/admin/login"
        for method in route.methods or ()
    )
    with tempfile.TemporaryDirectory() as tmp:
        schema = create_app(Settings(environment="development", data_dir=Path(tmp))).openapi()
    documented = {
        (method.upper(), path)
        for path, operations in schema["paths"].items()
        if path.startswith(f"{API_PREFIX}/admin") and path != f"{API_PREFIX}/admin/login"
        for method in operations
    }
    assert {(m, p) for m, p, _ in routes} == documented, "the route walk missed some routes"
    return routes


ADMIN_ROUTES = _admin_routes()


#: A request that an allowed admin can make successfully, for every admin route that a
#: bare GET of ``_concrete(path)`` would not satisfy: (method, path) → (url, JSON body).
#: A new write route must add its sample here (the matrix test fails without one).
SAMPLES: dict[tuple[str, str], tuple[str, Any]] = {
    # The learning loop (rows from ``learning_rows``): v1 retired, v2 serving, job 1, key 1.
    ("GET", f"{API_PREFIX}/admin/models/{{version_id}}"): (f"{API_PREFIX}/admin/models/1", None),
    ("GET", f"{API_PREFIX}/admin/models/{{version_id}}/artifact.zip"): (
        f"{API_PREFIX}/admin/models/1/artifact.zip",
        None,
    ),
    ("GET", f"{API_PREFIX}/admin/models/{{version_id}}/plots/{{name}}"): (
        f"{API_PREFIX}/admin/models/1/plots/accuracy_curves.png",
        None,
    ),
    ("POST", f"{API_PREFIX}/admin/models/{{version_id}}/promote"): (
        f"{API_PREFIX}/admin/models/1/promote",
        None,
    ),
    ("POST", f"{API_PREFIX}/admin/models/rollback"): (f"{API_PREFIX}/admin/models/rollback", None),
    ("GET", f"{API_PREFIX}/admin/jobs/{{job_id}}"): (f"{API_PREFIX}/admin/jobs/1", None),
    ("POST", f"{API_PREFIX}/admin/jobs"): (
        f"{API_PREFIX}/admin/jobs",
        {"kind": "evaluate", "version": 1},
    ),
    ("POST", f"{API_PREFIX}/admin/jobs/{{job_id}}/cancel"): (
        f"{API_PREFIX}/admin/jobs/1/cancel",
        None,
    ),
    ("POST", f"{API_PREFIX}/admin/api-keys"): (f"{API_PREFIX}/admin/api-keys", {"name": "arm-1"}),
    ("POST", f"{API_PREFIX}/admin/api-keys/{{key_id}}/revoke"): (
        f"{API_PREFIX}/admin/api-keys/1/revoke",
        None,
    ),
}


def _concrete(path: str) -> str:
    return path.replace("{object_id}", "1").replace("{scene_id}", "1")


def _sample(method: str, path: str) -> tuple[str, Any]:
    if (method, path) in SAMPLES:
        return SAMPLES[method, path]
    assert method == "GET", f"{method} {path} needs a sample request in SAMPLES"
    return _concrete(path), None


@pytest.fixture
def learning_rows(
    db: Session, blobs: BlobStore, served: tuple[models.ModelVersion, TransferModel]
) -> None:
    """Model version 1 (retired, with a plot), 2 (serving, after 1), job 1, API key 1."""
    first, model = served
    first.report = {"markdown": "", "plots": {"accuracy_curves.png": blobs.put(b"\x89PNG")}}
    db.commit()
    second = registry.add_candidate(
        db=db, blobs=blobs, model=model, training=first.training, job_id=None, parent_id=1
    )
    registry.promote(db=db, version_id=second.id)
    enqueue_job(db=db, kind="evaluate", payload={"version": 1})
    create_api_key(db=db, name="arm-0", admin=None)


@pytest.fixture
def labeller_headers(client: TestClient, db: Session) -> dict[str, str]:
    create_admin(db=db, username="lab", password="labeller-password", role="labeller")
    return login(client, "lab", "labeller-password")


def test_admin_routes_are_listed() -> None:
    assert len(ADMIN_ROUTES) >= 8
    owners_only = {path for _, path, owner in ADMIN_ROUTES if owner}
    # Exports, accounts and the audit log are the owner's (issue 11's role table).
    assert {
        "/api/v1/admin/export/robobarista.zip",
        "/api/v1/admin/export/demonstrations",
        "/api/v1/admin/admins",
        "/api/v1/admin/audit",
    } <= owners_only
    assert "/api/v1/admin/objects" not in owners_only
    # The learning loop: writes, and the API keys, are the owner's; its reads any admin's.
    assert {
        "/api/v1/admin/jobs/{job_id}/cancel",
        "/api/v1/admin/models/{version_id}/promote",
        "/api/v1/admin/models/rollback",
        "/api/v1/admin/api-keys",
        "/api/v1/admin/api-keys/{key_id}/revoke",
    } <= owners_only
    assert ("POST", "/api/v1/admin/jobs", True) in ADMIN_ROUTES
    assert ("GET", "/api/v1/admin/jobs", False) in ADMIN_ROUTES
    assert "/api/v1/admin/models/{version_id}" not in owners_only


@pytest.mark.parametrize(("method", "path", "owners_only"), ADMIN_ROUTES)
def test_admin_route_role_matrix(
    method: str,
    path: str,
    owners_only: bool,
    client: TestClient,
    settings: Settings,
    admin_headers: dict[str, str],
    labeller_headers: dict[str, str],
    request: pytest.FixtureRequest,
) -> None:
    """No token 401; worker or forged token 403; labeller 403 on owner routes; owner 200."""
    if path.startswith(tuple(f"{API_PREFIX}/admin/{r}" for r in ("models", "jobs", "api-keys"))):
        request.getfixturevalue("learning_rows")
    url, body = _sample(method, path)
    anonymous = client.request(method, url, json=body)
    assert anonymous.status_code == 401, anonymous.text
    worker_headers, _ = enter(client, invite_entry(settings))
    as_worker = client.request(method, url, json=body, headers=worker_headers)
    assert as_worker.status_code == 403 and "admins only" in as_worker.text
    forged = client.request(
        method, url, json=body, headers={"Authorization": "Bearer forged.token"}
    )
    assert forged.status_code == 403
    as_labeller = client.request(method, url, json=body, headers=labeller_headers)
    if owners_only:
        assert as_labeller.status_code == 403 and "owners only" in as_labeller.text
    else:
        assert as_labeller.status_code in (200, 201, 204), as_labeller.text
    as_owner = client.request(method, url, json=body, headers=admin_headers)
    assert as_owner.status_code in (200, 201, 204), as_owner.text


def test_admin_login_wrong_password_is_401(
    client: TestClient, db: Session, settings: Settings
) -> None:
    ensure_first_admin(db=db, settings=settings)
    response = client.post("/api/v1/admin/login", json={"username": "admin", "password": "nope"})
    assert response.status_code == 401 and "wrong credentials" in response.text


def test_admin_views(client: TestClient, admin_headers: dict[str, str]) -> None:
    folds = client.get("/api/v1/admin/folds", headers=admin_headers).json()
    assert [f["id"] for f in folds["data"]] == [1, 2, 3, 4, 5]
    objects = client.get("/api/v1/admin/objects", params={"fold": 1}, headers=admin_headers)
    assert objects.json()["count"] == folds["data"][0]["objects"]
    first = objects.json()["data"][0]["id"]
    detail = client.get(f"/api/v1/admin/objects/{first}", headers=admin_headers).json()
    assert detail["part_list"] and detail["manual_list"][0]["steps"]
    missing = client.get("/api/v1/admin/objects/424242", headers=admin_headers)
    assert missing.status_code == 404 and "no object 424242" in missing.text
    progress = client.get("/api/v1/admin/progress", headers=admin_headers).json()
    assert progress["count"] == 17


def test_export_json_paginates_and_filters(
    client: TestClient, admin_headers: dict[str, str], synth_dataset: Dataset
) -> None:
    url = "/api/v1/admin/export/demonstrations"
    page = client.get(url, params={"limit": 10}, headers=admin_headers).json()
    assert page["count"] == len(synth_dataset.demonstrations("crowd")) and len(page["data"]) == 10
    rest = client.get(url, params={"skip": 10, "limit": 1000}, headers=admin_headers).json()
    assert len(rest["data"]) == page["count"] - 10
    obj = client.get(url, params={"object": "obj001"}, headers=admin_headers).json()
    assert obj["count"] == len(synth_dataset.objects["obj001"].crowd)
    fold = client.get(url, params={"fold": 1, "source": "expert"}, headers=admin_headers).json()
    assert all(d["fold"] == 1 and d["source"] == "expert" for d in fold["data"])
    future = client.get(url, params={"since": "2999-01-01T00:00:00Z"}, headers=admin_headers)
    assert future.json()["count"] == 0
    bad = client.get(url, params={"object": "../etc"}, headers=admin_headers)
    assert bad.status_code == 422


def test_export_zip_round_trip_is_exact(
    client: TestClient,
    admin_headers: dict[str, str],
    settings: Settings,
    synth_dataset: Dataset,
    tmp_path: Path,
) -> None:
    headers, session = enter(client, invite_entry(settings))
    tutorial, task = session["assignments"][0]["id"], session["assignments"][1]["id"]
    for assignment in (tutorial, task):
        response = client.post(
            f"/api/v1/assignments/{assignment}/demonstration",
            json=demonstration_body(f"zip-key-{assignment}"),
            headers=headers,
        )
        assert response.status_code == 201
    response = client.get("/api/v1/admin/export/robobarista.zip", headers=admin_headers)
    assert response.status_code == 200
    with zipfile.ZipFile(io.BytesIO(response.content)) as archive:
        archive.extractall(tmp_path)
    exported = read_dataset(tmp_path / "robobarista")
    submitted = [d for d in exported.demonstrations("crowd") if d.extra == {} and len(d.uuid) == 32]
    assert len(submitted) == 1  # the task; the tutorial is practice and is left out
    for obj in exported.objects.values():
        obj.crowd = [d for d in obj.crowd if d not in submitted]
    assert exported == synth_dataset


def test_admin_scene_detail_and_cloud(
    client: TestClient, admin_headers: dict[str, str], settings: Settings
) -> None:
    first = client.get("/api/v1/admin/objects", headers=admin_headers).json()["data"][0]
    scene_id = first["scene_id"]
    detail = client.get(f"/api/v1/admin/scenes/{scene_id}", headers=admin_headers).json()
    assert first["name"] in detail["objects"]
    low, high = detail["bounds"]
    assert all(lo < hi for lo, hi in zip(low, high, strict=True))
    assert detail["levels_of_detail"] == settings.scene_lod_points
    ply = client.get(f"/api/v1/admin/scenes/{scene_id}/scene.ply?lod=0", headers=admin_headers)
    assert ply.content.startswith(b"ply\nformat binary_little_endian 1.0\n")
    expected = min(detail["n_points"], settings.scene_lod_points[0])
    assert f"element vertex {expected}\n".encode() in ply.content[:200]
    missing = client.get("/api/v1/admin/scenes/424242", headers=admin_headers)
    assert missing.status_code == 404 and "no scene 424242" in missing.text
    bad_lod = client.get(f"/api/v1/admin/scenes/{scene_id}/scene.ply?lod=9", headers=admin_headers)
    assert bad_lod.status_code == 422 and "level of detail" in bad_lod.text
