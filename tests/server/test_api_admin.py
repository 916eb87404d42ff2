"""Admin API: every admin route refuses anonymous callers and worker tokens (route by
route, from the app's OpenAPI schema); login; dashboard views; exports."""

from __future__ import annotations

import io
import tempfile
import zipfile
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import read_dataset
from robobarista_core.dataset.model import Dataset
from server.config import Settings
from server.main import create_app
from server.services.admins import ensure_first_admin
from tests.server.helpers import demonstration_body, enter, invite_entry


def _admin_routes() -> list[tuple[str, str]]:
    """(method, path) of every admin operation in the app's OpenAPI schema."""
    with tempfile.TemporaryDirectory() as tmp:
        schema = create_app(Settings(environment="development", data_dir=Path(tmp))).openapi()
    return sorted(
        (method.upper(), path)
        for path, operations in schema["paths"].items()
        if path.startswith("/api/v1/admin") and path != "/api/v1/admin/login"
        for method in operations
    )


ADMIN_ROUTES = _admin_routes()


def _concrete(path: str) -> str:
    return path.replace("{object_id}", "1").replace("{scene_id}", "1")


@pytest.fixture
def admin_headers(client: TestClient, db: Session, settings: Settings) -> dict[str, str]:
    ensure_first_admin(db=db, settings=settings)
    response = client.post(
        "/api/v1/admin/login",
        json={"username": "admin", "password": settings.first_admin_password.get_secret_value()},
    )
    assert response.status_code == 200, response.text
    return {"Authorization": f"Bearer {response.json()['access_token']}"}


def test_admin_routes_are_listed() -> None:
    assert len(ADMIN_ROUTES) >= 6


@pytest.mark.parametrize(("method", "path"), ADMIN_ROUTES)
def test_admin_route_refuses_anonymous_and_workers(
    method: str,
    path: str,
    client: TestClient,
    settings: Settings,
    admin_headers: dict[str, str],
) -> None:
    url = _concrete(path)
    anonymous = client.request(method, url)
    assert anonymous.status_code == 401, anonymous.text
    worker_headers, _ = enter(client, invite_entry(settings))
    as_worker = client.request(method, url, headers=worker_headers)
    assert as_worker.status_code == 403 and "admins only" in as_worker.text
    forged = client.request(method, url, headers={"Authorization": "Bearer forged.token"})
    assert forged.status_code == 403
    as_admin = client.request(method, url, headers=admin_headers)
    assert as_admin.status_code == 200, as_admin.text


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
