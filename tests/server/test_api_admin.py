"""Admin API: every admin route refuses anonymous callers and worker tokens, and
labellers where it is the owner's (route by route, from the app's routes); login;
dashboard views; exports."""

from __future__ import annotations

import functools
import io
import tempfile
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi import APIRouter
from fastapi.dependencies.models import Dependant
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import read_dataset
from robobarista_core.dataset.model import Dataset
from robobarista_core.learning import TransferModel
from robobarista_core.pointcloud_io import CloudFormat
from server import models, schemas
from server.api.deps import get_owner
from server.api.main import api_router
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import ConflictError
from server.main import API_PREFIX, create_app
from server.security import make_worker_token
from server.services import admins, manuals, parts, registry, scenes, studies
from server.services.admins import create_admin, ensure_first_admin
from server.services.api_keys import create_api_key
from server.services.jobs import cancel_job, enqueue_job
from tests.server.helpers import (
    demonstration_body,
    enter,
    good_waypoints,
    invite_entry,
    login,
)
from tests.server.scans import scan_bytes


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


@dataclass(frozen=True)
class Sample:
    """A request an allowed admin can make successfully. ``url`` and string values of
    ``json`` and ``data`` may name ids that :class:`World` creates (``{uploaded_object}``);
    ``per_role`` overrides fields for the labeller's or the owner's run (a labeller-allowed
    write runs twice: labeller, then owner)."""

    url: str
    json: Any = None
    data: dict[str, str] | None = None
    files: dict[str, tuple[str, bytes, str]] | None = None
    per_role: dict[str, dict[str, Any]] = field(default_factory=dict)

    def request(self, role: str, world: World) -> dict[str, Any]:
        fields = {"url": self.url, "json": self.json, "data": self.data, "files": self.files}
        fields.update(self.per_role.get(role, {}))
        ids = world.ids() if "{" in repr(fields) else {}
        return {k: _fill(v, ids) for k, v in fields.items()}


def _fill(value: Any, ids: dict[str, int]) -> Any:
    if isinstance(value, str) and value.startswith("{") and value[1:-1] in ids:
        return ids[value[1:-1]]  # a whole id: the number itself (request bodies are strict)
    if isinstance(value, str):
        return _concrete(value.format_map(_Defaults(ids)))
    if isinstance(value, dict):
        return {k: _fill(v, ids) for k, v in value.items()}
    if isinstance(value, list):
        return [_fill(v, ids) for v in value]
    if isinstance(value, tuple):
        return tuple(_fill(v, ids) for v in value)
    return value


class _Defaults(dict[str, Any]):
    """Placeholders the world does not define stay as they are (``{object_id}``)."""

    def __missing__(self, key: str) -> str:
        return "{" + key + "}"


class World:
    """Rows the write samples act on, made on first use: two uploaded scans (one
    segmented, with a part, two spare parts and two spare manuals), ids of admins."""

    def __init__(self, db: Session, blobs: BlobStore, settings: Settings) -> None:
        self.db, self.blobs, self.settings = db, blobs, settings
        self._ids: dict[str, int] | None = None

    def ids(self) -> dict[str, int]:
        if self._ids is not None:
            return self._ids
        db, blobs, settings = self.db, self.blobs, self.settings
        data = scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN)
        add = functools.partial(
            scenes.add_scene, db=db, blobs=blobs, settings=settings, data=data, admin=None
        )
        labelled = add(filename="a.ply", object_name="matrix-a", segment=False)
        plain = add(filename="b.ply", object_name="matrix-b", segment=False)
        # to delete (the same file: their blobs stay, the other scenes hold them)
        spare_object = add(filename="c.ply", object_name="matrix-c", segment=False)
        spare_scene = add(filename="d.ply", object_name="matrix-d", segment=False)
        scenes.segment_scene(db=db, blobs=blobs, scene_id=labelled.scene_id)
        made = [
            parts.create_part(
                db=db,
                blobs=blobs,
                object_id=labelled.id,
                body=schemas.PartCreate(supervoxels=[k]),
                admin=None,
            )
            for k in (0, 1, 2)
        ]
        spare_manuals = [
            manuals.create_manual(
                db=db,
                object_id=labelled.id,
                body=schemas.ManualWrite(
                    steps=[schemas.ManualStepIn(part_id=made[0].id, instruction="Push")]
                ),
                admin=None,
            )
            for _ in range(4)  # the fourth: the study's
        ]
        study = studies.create_study(
            db=db,
            body=schemas.StudyCreate(
                name="matrix-study",
                tasks=[schemas.StudyTaskIn(step_id=spare_manuals[3].steps[0].id)],
            ),
            admin=None,
        )
        link = studies.create_link(
            db=db,
            settings=settings,
            study_id=study.id,
            body=schemas.StudyLinkCreate(kind="mturk"),
            admin=None,
        )
        self._ids = {
            "study": study.id,
            "study_link": link.id,
            "labelled_object": labelled.id,
            "labelled_scene": labelled.scene_id,
            "plain_scene": plain.scene_id,
            "spare_object": spare_object.id,
            "spare_scene": spare_scene.scene_id,
            "part": made[0].id,
            "spare_part_1": made[1].id,
            "spare_part_2": made[2].id,
            "manual": spare_manuals[0].id,
            "spare_manual_1": spare_manuals[1].id,
            "spare_manual_2": spare_manuals[2].id,
            "labeller_admin": admins.get_admin_by_name(db=db, username="lab").id,
        }
        return self._ids


def _scan(name: str) -> dict[str, Any]:
    return {
        "files": {"file": ("scan.ply", scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN), "x")},
        "data": {"object": name},
    }


#: Every admin route that a bare GET of ``_concrete(path)`` would not satisfy.
#: A new write route must add its sample here (the matrix test fails without one).
SAMPLES: dict[tuple[str, str], Sample] = {
    ("POST", "/api/v1/admin/scenes"): Sample(
        "/api/v1/admin/scenes",
        per_role={"labeller": _scan("matrix-lab"), "owner": _scan("matrix-own")},
    ),
    ("PUT", "/api/v1/admin/scenes/{scene_id}/plane"): Sample(
        "/api/v1/admin/scenes/{plain_scene}/plane", json={"mode": "flip"}
    ),
    ("DELETE", "/api/v1/admin/scenes/{scene_id}"): Sample("/api/v1/admin/scenes/{spare_scene}"),
    ("DELETE", "/api/v1/admin/objects/{object_id}"): Sample("/api/v1/admin/objects/{spare_object}"),
    ("POST", "/api/v1/admin/scenes/{scene_id}/segmentation"): Sample(
        "/api/v1/admin/scenes/{plain_scene}/segmentation"
    ),
    ("POST", "/api/v1/admin/objects/{object_id}/parts"): Sample(
        "/api/v1/admin/objects/{labelled_object}/parts",
        per_role={
            "labeller": {"json": {"supervoxels": [3, 4], "label": "lever"}},
            "owner": {"json": {"supervoxels": [5], "label": "a free-text label"}},
        },
    ),
    ("PATCH", "/api/v1/admin/parts/{part_id}"): Sample(
        "/api/v1/admin/parts/{part}", json={"label": "knob"}
    ),
    ("DELETE", "/api/v1/admin/parts/{part_id}"): Sample(
        "/api/v1/admin/parts/{spare_part_1}",
        per_role={"owner": {"url": "/api/v1/admin/parts/{spare_part_2}"}},
    ),
    ("POST", "/api/v1/admin/objects/{object_id}/manuals"): Sample(
        "/api/v1/admin/objects/{labelled_object}/manuals",
        json={"steps": [{"part_id": "{part}", "instruction": "Pull the lever down"}]},
    ),
    ("PUT", "/api/v1/admin/manuals/{manual_id}"): Sample(
        "/api/v1/admin/manuals/{manual}",
        json={"steps": [{"part_id": "{part}", "instruction": "Pull the lever down"}]},
    ),
    ("DELETE", "/api/v1/admin/manuals/{manual_id}"): Sample(
        "/api/v1/admin/manuals/{spare_manual_1}",
        per_role={"owner": {"url": "/api/v1/admin/manuals/{spare_manual_2}"}},
    ),
    ("PUT", "/api/v1/admin/objects/{object_id}/fold"): Sample(
        "/api/v1/admin/objects/{labelled_object}/fold", json={"fold": 2}
    ),
    ("POST", "/api/v1/admin/folds/balance"): Sample(
        "/api/v1/admin/folds/balance", json={"only_unassigned": True}
    ),
    ("POST", "/api/v1/admin/demonstrations/{demonstration_id}/review"): Sample(
        "/api/v1/admin/demonstrations/1/review", json={"review": "rejected", "reason": "wrong part"}
    ),
    ("POST", "/api/v1/admin/workers/{worker_id}/review"): Sample(
        "/api/v1/admin/workers/1/review", json={"review": "accepted"}
    ),
    ("PUT", "/api/v1/admin/workers/{worker_id}/flag"): Sample(
        "/api/v1/admin/workers/1/flag", json={"flagged": True, "reason": "fast and sloppy"}
    ),
    ("POST", "/api/v1/admin/admins"): Sample(
        "/api/v1/admin/admins", json={"username": "new-labeller", "role": "labeller"}
    ),
    ("PATCH", "/api/v1/admin/admins/{admin_id}"): Sample(
        "/api/v1/admin/admins/{labeller_admin}", json={"role": "labeller", "active": True}
    ),
    ("POST", "/api/v1/admin/invites"): Sample(
        "/api/v1/admin/invites",
        json={"study": "pilot", "participant": "p-01", "expires_in_days": 7},
    ),
    ("POST", "/api/v1/admin/studies"): Sample(
        "/api/v1/admin/studies",
        json={"name": "matrix-new-study", "tasks": [{"step_id": 1, "target": 3}]},
    ),
    ("GET", "/api/v1/admin/studies/{study_id}"): Sample("/api/v1/admin/studies/{study}"),
    ("GET", "/api/v1/admin/studies/{study_id}/progress"): Sample(
        "/api/v1/admin/studies/{study}/progress"
    ),
    ("PATCH", "/api/v1/admin/studies/{study_id}"): Sample(
        "/api/v1/admin/studies/{study}", json={"title": "Matrix pilot", "session_size": 4}
    ),
    ("PUT", "/api/v1/admin/studies/{study_id}/status"): Sample(
        "/api/v1/admin/studies/{study}/status", json={"status": "paused"}
    ),
    ("POST", "/api/v1/admin/studies/{study_id}/links"): Sample(
        "/api/v1/admin/studies/{study}/links", json={"kind": "prolific", "label": "wave 1"}
    ),
    ("DELETE", "/api/v1/admin/studies/{study_id}/links/{link_id}"): Sample(
        "/api/v1/admin/studies/{study}/links/{study_link}"
    ),
    ("POST", "/api/v1/admin/expert/tasks/{step_id}/demonstrations"): Sample(
        "/api/v1/admin/expert/tasks/1/demonstrations",
        json={
            "idempotency_key": "matrix-expert",
            "waypoints": good_waypoints(),
            "start": "neutral",
        },
    ),
    # every admin refreshes its token and signs out
    ("POST", "/api/v1/admin/refresh"): Sample("/api/v1/admin/refresh"),
    ("POST", "/api/v1/admin/logout"): Sample("/api/v1/admin/logout"),
    # owners and labellers read the workers' skips and problem reports
    ("GET", "/api/v1/admin/reports"): Sample("/api/v1/admin/reports?kind=problem&limit=10"),
    # The learning loop (rows from ``learning_rows``): v1 retired, v2 serving, job 1
    # (queued), job 2 (cancelled), key 1.
    ("GET", f"{API_PREFIX}/admin/models/{{version_id}}"): Sample(f"{API_PREFIX}/admin/models/1"),
    ("GET", f"{API_PREFIX}/admin/models/{{version_id}}/artifact.zip"): Sample(
        f"{API_PREFIX}/admin/models/1/artifact.zip"
    ),
    ("GET", f"{API_PREFIX}/admin/models/{{version_id}}/plots/{{name}}"): Sample(
        f"{API_PREFIX}/admin/models/1/plots/accuracy_curves.png"
    ),
    ("POST", f"{API_PREFIX}/admin/models/{{version_id}}/promote"): Sample(
        f"{API_PREFIX}/admin/models/1/promote"
    ),
    ("POST", f"{API_PREFIX}/admin/models/rollback"): Sample(f"{API_PREFIX}/admin/models/rollback"),
    ("GET", f"{API_PREFIX}/admin/jobs/{{job_id}}"): Sample(f"{API_PREFIX}/admin/jobs/1"),
    ("POST", f"{API_PREFIX}/admin/jobs"): Sample(
        f"{API_PREFIX}/admin/jobs", json={"kind": "evaluate", "version": 1}
    ),
    ("POST", f"{API_PREFIX}/admin/jobs/{{job_id}}/cancel"): Sample(
        f"{API_PREFIX}/admin/jobs/1/cancel"
    ),
    ("POST", f"{API_PREFIX}/admin/jobs/{{job_id}}/retry"): Sample(
        f"{API_PREFIX}/admin/jobs/2/retry"
    ),
    ("POST", f"{API_PREFIX}/admin/api-keys"): Sample(
        f"{API_PREFIX}/admin/api-keys", json={"name": "arm-1"}
    ),
    ("POST", f"{API_PREFIX}/admin/api-keys/{{key_id}}/revoke"): Sample(
        f"{API_PREFIX}/admin/api-keys/1/revoke"
    ),
}


def _concrete(path: str) -> str:
    for name in ("object_id", "scene_id", "step_id"):
        path = path.replace("{" + name + "}", "1")
    return path


def _sample(method: str, path: str) -> Sample:
    if (method, path) in SAMPLES:
        return SAMPLES[method, path]
    assert method == "GET", f"{method} {path} needs a sample request in SAMPLES"
    return Sample(_concrete(path))


@pytest.fixture
def learning_rows(
    db: Session, blobs: BlobStore, served: tuple[models.ModelVersion, TransferModel]
) -> None:
    """Model version 1 (retired, with a plot), 2 (serving, after 1), job 1 (queued), job 2
    (cancelled), API key 1."""
    first, model = served
    first.report = {"markdown": "", "plots": {"accuracy_curves.png": blobs.put(b"\x89PNG")}}
    db.commit()
    second = registry.add_candidate(
        db=db, blobs=blobs, model=model, training=first.training, job_id=None, parent_id=1
    )
    registry.promote(db=db, version_id=second.id)
    enqueue_job(db=db, kind="evaluate", payload={"version": 1})
    spare = enqueue_job(db=db, kind="evaluate", payload={"version": 1})
    cancel_job(db=db, job_id=spare.id, admin=None)
    create_api_key(db=db, name="arm-0", admin=None)


@pytest.fixture
def labeller_headers(client: TestClient, db: Session) -> dict[str, str]:
    create_admin(db=db, username="lab", password="labeller-password", role="labeller")
    return login(client, "lab", "labeller-password")


def test_admin_routes_are_listed() -> None:
    assert len(ADMIN_ROUTES) >= 30
    role = {(m, p): "owner" if owner else "labeller" for m, p, owner in ADMIN_ROUTES}
    a = API_PREFIX + "/admin"
    # Issue 11's roles: a labeller does scenes, parts, manuals (and reads); studies,
    # exports, accounts, reviews and folds are the owner's.
    labeller = [
        ("POST", f"{a}/scenes"),
        ("PUT", f"{a}/scenes/{{scene_id}}/plane"),
        ("POST", f"{a}/scenes/{{scene_id}}/segmentation"),
        ("POST", f"{a}/objects/{{object_id}}/parts"),
        ("PATCH", f"{a}/parts/{{part_id}}"),
        ("DELETE", f"{a}/parts/{{part_id}}"),
        ("POST", f"{a}/objects/{{object_id}}/manuals"),
        ("PUT", f"{a}/manuals/{{manual_id}}"),
        ("DELETE", f"{a}/manuals/{{manual_id}}"),
        ("GET", f"{a}/objects"),
        ("GET", f"{a}/quality/tasks"),
        ("GET", f"{a}/quality/workers"),
        ("GET", f"{a}/expert/tasks/{{step_id}}"),
        ("POST", f"{a}/expert/tasks/{{step_id}}/demonstrations"),
    ]
    owner = [
        ("GET", f"{a}/export/robobarista.zip"),
        ("GET", f"{a}/export/demonstrations"),
        ("GET", f"{a}/admins"),
        ("POST", f"{a}/admins"),
        ("PATCH", f"{a}/admins/{{admin_id}}"),
        ("GET", f"{a}/audit"),
        ("POST", f"{a}/demonstrations/{{demonstration_id}}/review"),
        ("POST", f"{a}/workers/{{worker_id}}/review"),
        ("PUT", f"{a}/workers/{{worker_id}}/flag"),
        ("PUT", f"{a}/objects/{{object_id}}/fold"),
        ("POST", f"{a}/folds/balance"),
        ("GET", f"{a}/studies"),
        ("POST", f"{a}/studies"),
        ("GET", f"{a}/studies/{{study_id}}"),
        ("PATCH", f"{a}/studies/{{study_id}}"),
        ("PUT", f"{a}/studies/{{study_id}}/status"),
        ("GET", f"{a}/studies/{{study_id}}/progress"),
        ("POST", f"{a}/studies/{{study_id}}/links"),
        ("DELETE", f"{a}/studies/{{study_id}}/links/{{link_id}}"),
    ]
    assert {r: role[r] for r in labeller} == dict.fromkeys(labeller, "labeller")
    assert {r: role[r] for r in owner} == dict.fromkeys(owner, "owner")
    # The learning loop: writes, and the API keys, are the owner's; its reads any admin's.
    learning_owner = [
        ("POST", f"{a}/jobs"),
        ("POST", f"{a}/jobs/{{job_id}}/cancel"),
        ("POST", f"{a}/jobs/{{job_id}}/retry"),
        ("POST", f"{a}/models/{{version_id}}/promote"),
        ("POST", f"{a}/models/rollback"),
        ("GET", f"{a}/models/{{version_id}}/artifact.zip"),  # the crowd's trajectories
        ("GET", f"{a}/api-keys"),
        ("POST", f"{a}/api-keys"),
        ("POST", f"{a}/api-keys/{{key_id}}/revoke"),
    ]
    learning_reads = [
        ("GET", f"{a}/jobs"),
        ("GET", f"{a}/jobs/{{job_id}}"),
        ("GET", f"{a}/models"),
        ("GET", f"{a}/models/{{version_id}}"),
    ]
    assert {r: role[r] for r in learning_owner} == dict.fromkeys(learning_owner, "owner")
    assert {r: role[r] for r in learning_reads} == dict.fromkeys(learning_reads, "labeller")


@pytest.mark.parametrize(("method", "path", "owners_only"), ADMIN_ROUTES)
def test_admin_route_role_matrix(
    method: str,
    path: str,
    owners_only: bool,
    client: TestClient,
    settings: Settings,
    db: Session,
    blobs: BlobStore,
    admin_headers: dict[str, str],
    labeller_headers: dict[str, str],
    request: pytest.FixtureRequest,
) -> None:
    """No token 401; worker or forged token 403; labeller 403 on owner routes; owner 200."""
    if path.startswith(tuple(f"{API_PREFIX}/admin/{r}" for r in ("models", "jobs", "api-keys"))):
        request.getfixturevalue("learning_rows")
    sample = _sample(method, path)
    world = World(db, blobs, settings)

    def call(role: str, headers: dict[str, str]) -> Any:
        return client.request(method, headers=headers, **sample.request(role, world))

    anonymous = call("anonymous", {})
    assert anonymous.status_code == 401, anonymous.text
    worker = {"Authorization": f"Bearer {make_worker_token(settings=settings, worker_id=1)}"}
    as_worker = call("worker", worker)
    assert as_worker.status_code == 403 and "admins only" in as_worker.text
    forged = call("forged", {"Authorization": "Bearer forged.token"})
    assert forged.status_code == 403
    as_labeller = call("labeller", labeller_headers)
    if owners_only:
        assert as_labeller.status_code == 403 and "owners only" in as_labeller.text
    else:
        assert as_labeller.status_code in (200, 201, 202, 204), as_labeller.text
    as_owner = call("owner", admin_headers)
    assert as_owner.status_code in (200, 201, 202, 204), as_owner.text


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


def test_export_json_carries_instruction_seed_and_study(
    client: TestClient, admin_headers: dict[str, str], settings: Settings, db: Session
) -> None:
    headers, session = enter(client, invite_entry(settings))
    task = session["assignments"][1]["id"]
    for assignment in (session["assignments"][0]["id"], task):
        response = client.post(
            f"/api/v1/assignments/{assignment}/demonstration",
            json=demonstration_body(f"json-key-{assignment}"),
            headers=headers,
        )
        assert response.status_code == 201
    url = "/api/v1/admin/export/demonstrations"
    everything = client.get(url, params={"limit": 1000}, headers=admin_headers).json()["data"]
    submitted = [d for d in everything if d["study"] is not None]
    assert len(submitted) == 1  # the task (the tutorial is practice)
    record = submitted[0]
    stored = db.scalar(
        sa.select(models.CrowdDemonstration).where(models.CrowdDemonstration.assignment_id == task)
    )
    assert stored is not None and record["id"] == stored.id
    assignment = db.get(models.Assignment, task)
    assert assignment is not None
    assert record["study"] == "pilot" and record["review"] == "accepted"
    assert record["instruction"] == assignment.step.instruction
    assert record["seed"]["case"] == assignment.seed_case
    assert record["seed"]["demonstration_id"] == assignment.seed_demonstration_id
    if assignment.seed_source == "crowd":
        seed = db.get(models.CrowdDemonstration, assignment.seed_demonstration_id)
        assert seed is not None and record["seed"]["trajectory"] == seed.uuid
    objects = client.get("/api/v1/admin/objects", headers=admin_headers).json()["data"]
    by_name = {o["name"]: o["id"] for o in objects}
    assert all(by_name[d["object"]] == d["object_id"] for d in everything)
    imported = next(d for d in everything if d["study"] is None)
    assert imported["seed"] is None and imported["instruction"]


def test_export_leaves_rejected_out_unless_asked(
    client: TestClient, admin_headers: dict[str, str], tmp_path: Path
) -> None:
    url = "/api/v1/admin/export/demonstrations"
    first = client.get(url, params={"limit": 1}, headers=admin_headers).json()["data"][0]
    rejected = client.post(
        f"/api/v1/admin/demonstrations/{first['id']}/review",
        json={"review": "rejected", "reason": "went for the wrong part"},
        headers=admin_headers,
    )
    assert rejected.status_code == 200 and rejected.json()["changed"] == 1
    accepted = client.get(url, params={"limit": 1000}, headers=admin_headers).json()
    assert first["id"] not in {d["id"] for d in accepted["data"]}
    both = client.get(url, params={"limit": 1000, "include_rejected": True}, headers=admin_headers)
    record = next(d for d in both.json()["data"] if d["id"] == first["id"])
    assert record["review"] == "rejected" and record["review_reason"] == "went for the wrong part"
    assert both.json()["count"] == accepted["count"] + 1
    for include in (False, True):
        zipped = client.get(
            "/api/v1/admin/export/robobarista.zip",
            params={"include_rejected": include, "fold": first["fold"]},
            headers=admin_headers,
        )
        assert zipped.status_code == 200
        folder = tmp_path / f"zip-{include}"
        with zipfile.ZipFile(io.BytesIO(zipped.content)) as archive:
            archive.extractall(folder)
        dataset = read_dataset(folder / "robobarista")
        assert set(dataset.folds.values()) == {first["fold"]}
        assert set(dataset.objects) == set(dataset.folds)
        uuids = {d.uuid for d in dataset.demonstrations("crowd")}
        assert (first["uuid"] in uuids) is include


def test_owner_invites_re_roles_and_disables_admins(
    client: TestClient, admin_headers: dict[str, str], db: Session
) -> None:
    made = client.post(
        "/api/v1/admin/admins",
        json={"username": "carol", "role": "labeller"},
        headers=admin_headers,
    )
    assert made.status_code == 201, made.text
    password = made.json()["password"]
    assert password and len(password) >= 12
    carol = login(client, "carol", password)
    assert client.get("/api/v1/admin/me", headers=carol).json()["role"] == "labeller"
    carol_id = made.json()["admin"]["id"]
    owner = client.patch(
        f"/api/v1/admin/admins/{carol_id}", json={"role": "owner"}, headers=admin_headers
    )
    assert owner.status_code == 200 and owner.json()["role"] == "owner"
    off = client.patch(
        f"/api/v1/admin/admins/{carol_id}", json={"active": False}, headers=admin_headers
    )
    assert off.status_code == 200 and off.json()["active"] is False
    assert client.get("/api/v1/admin/me", headers=carol).status_code == 403  # at once
    me = client.get("/api/v1/admin/me", headers=admin_headers).json()
    self_demote = client.patch(
        f"/api/v1/admin/admins/{me['id']}", json={"role": "labeller"}, headers=admin_headers
    )
    assert self_demote.status_code == 409 and "your own account" in self_demote.text
    given = client.post(
        "/api/v1/admin/admins",
        json={"username": "dave", "role": "owner", "password": "a-long-password-1"},
        headers=admin_headers,
    )
    assert given.status_code == 201 and given.json()["password"] is None
    login(client, "dave", "a-long-password-1")
    audit_log = client.get(
        "/api/v1/admin/audit", params={"action": "admin."}, headers=admin_headers
    ).json()
    actions = [e["action"] for e in audit_log["data"]]
    assert actions[:4] == ["admin.create", "admin.update", "admin.update", "admin.create"]
    assert all(e["actor"] == "admin" for e in audit_log["data"][:4])


def test_the_last_owner_stays_an_owner(db: Session) -> None:
    solo = create_admin(db=db, username="solo", password="solo-password-1")
    other = create_admin(
        db=db, username="helper", password="helper-password", role="labeller", actor=None
    )
    for admin in db.scalars(sa.select(models.Admin)):
        if admin.id not in (solo.id, other.id):
            admin.active = False
    db.commit()
    with pytest.raises(ConflictError, match="last active owner"):
        admins.update_admin(db=db, admin_id=solo.id, role="labeller", active=None, actor=other)
