"""Issue 24.3: large scene uploads in bounded memory, a quota on stored scenes, deletion.

A file with more valid points than ``max_scene_points`` is downsampled as it is read (a
binary PLY in chunks) and the scene says from how many points; an admin past the scene
quota gets 403 naming it; a second upload while one is read gets 429; owners delete a
scene or an object that has no demonstrations (audited, its blobs removed), and get 409
with the reason otherwise; an upload that fails midway stores nothing. (The memory
itself is measured by ``benchmarks/scene_upload_memory.py``, not here.)
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from robobarista_core.pointcloud_io import CloudFormat, encode_cloud, read_cloud
from robobarista_core.pointcloud_sampling import read_scene_file
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.pointcloud import decode_array
from server.services import scenes
from server.services.admins import create_admin, ensure_first_admin
from tests.server.conftest import make_settings
from tests.server.helpers import login
from tests.server.scans import scan_bytes, small_frame, valid
from tests.server.security.conftest import app_client

SCENES = "/api/v1/admin/scenes"
OBJECTS = "/api/v1/admin/objects"
#: Points a scene keeps in these tests (the small frame has about 12 000).
KEEP = 500
PASSWORD = "labeller-password-203"


@pytest.fixture
def own_settings(tmp_path: Path, db_url: str) -> Settings:
    """Small budgets and a blob store of this test's own (deletions can be checked)."""
    return make_settings(tmp_path, db_url, tmp_path / "blobs", max_scene_points=KEEP)


@pytest.fixture
def app(own_settings: Settings, db: Session) -> Iterator[TestClient]:
    ensure_first_admin(db=db, settings=own_settings)
    create_admin(db=db, username="lab203", password=PASSWORD, role="labeller")
    with app_client(own_settings) as client:
        yield client


@pytest.fixture
def owner(app: TestClient) -> dict[str, str]:
    return login(app, "admin", "admin-password-for-tests")


@pytest.fixture
def labeller(app: TestClient) -> dict[str, str]:
    return login(app, "lab203", PASSWORD)


def _upload(client: TestClient, headers: dict[str, str], name: str, data: bytes) -> Any:
    return client.post(
        SCENES,
        headers=headers,
        files={"file": (f"{name}.ply", data, "application/octet-stream")},
        data={"object": name, "up": "camera"},
    )


def _scan() -> bytes:
    return scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN)


def _state(engine: sa.Engine, blob_dir: Path) -> dict[str, int]:
    with engine.connect() as connection:
        counts = {
            table.__tablename__: connection.execute(
                sa.select(sa.func.count()).select_from(table)
            ).scalar_one()
            for table in (
                models.Scene,
                models.Object,
                models.Part,
                models.Manual,
                models.AuditEntry,
                models.Job,
            )
        }
    counts["blobs"] = sum(1 for p in blob_dir.rglob("*") if p.is_file())
    return counts


def _audit(engine: sa.Engine, action: str) -> list[Any]:
    with engine.connect() as connection:
        return list(
            connection.execute(
                sa.select(models.AuditEntry).where(models.AuditEntry.action == action)
            ).all()
        )


# -- downsampling -----------------------------------------------------------------------------
def test_a_large_file_is_downsampled_and_the_scene_says_from_how_many(
    app: TestClient, labeller: dict[str, str], engine: sa.Engine, own_settings: Settings
) -> None:
    frame = small_frame()
    points = frame.points[valid(frame)]
    response = _upload(app, labeller, "big", _scan())
    assert response.status_code == 201, response.text
    scene = response.json()["scene"]
    assert scene["n_points"] == KEEP
    assert scene["downsampled_from"] == len(points) > KEEP
    read = app.get(f"{SCENES}/{scene['id']}", headers=labeller).json()
    assert read["downsampled_from"] == len(points)
    (entry,) = _audit(engine, "scene.upload")
    assert entry.after["downsampled_from"] == len(points) and entry.actor == "lab203"
    with engine.connect() as connection:
        sensor_hash = connection.execute(
            sa.select(models.Scene.sensor_points_hash).where(models.Scene.id == scene["id"])
        ).scalar_one()
    assert sensor_hash is not None
    kept = np.asarray(decode_array(BlobStore(own_settings.blob_path).get(sensor_hash)))
    file_points = {tuple(p) for p in points.astype(np.float32).astype(np.float64)}
    assert len(kept) == KEEP and all(tuple(p) in file_points for p in kept)


def test_a_scene_under_the_budget_keeps_every_point(
    app: TestClient, labeller: dict[str, str], own_settings: Settings, db: Session
) -> None:
    frame = small_frame()
    few = encode_cloud(frame.points[valid(frame)][: KEEP - 100], format=CloudFormat.PLY_ASCII)
    response = _upload(app, labeller, "few", few)
    assert response.status_code == 201, response.text
    assert response.json()["scene"]["n_points"] == KEEP - 100
    assert response.json()["scene"]["downsampled_from"] is None


def test_a_binary_ply_read_in_chunks_is_a_uniform_subset_of_its_valid_points(
    tmp_path: Path,
) -> None:
    """The chunked reader keeps ``keep`` valid points drawn from the whole file (every
    chunk contributes its share), drops NaN, and gives the same points for the same file."""
    rng = np.random.default_rng(5)
    xyz = rng.uniform(-1, 1, size=(20_000, 3))
    xyz[::7] = np.nan  # invalid pixels
    rgb = rng.integers(0, 256, size=(20_000, 3)).astype(np.uint8)
    path = tmp_path / "scan.ply"
    path.write_bytes(encode_cloud(xyz, rgb, format=CloudFormat.PLY_BINARY_BIG_ENDIAN))
    cloud = read_scene_file(path, keep_points=2_000, chunk_points=1_500)
    whole = read_cloud(path)
    assert len(cloud) == 2_000 and cloud.downsampled_from == len(whole)
    assert cloud.dropped == len(xyz) - len(whole)
    index = {tuple(p): k for k, p in enumerate(whole.points)}
    rows = np.array([index[tuple(p)] for p in cloud.points])
    assert np.all(np.diff(rows) > 0)  # in file order, no repeats
    assert cloud.colours is not None and whole.colours is not None
    assert np.array_equal(cloud.colours, whole.colours[rows])
    per_chunk = np.bincount(rows * 14 // len(whole), minlength=14)
    assert per_chunk.min() > 0.7 * per_chunk.mean()  # spread over the whole file
    again = read_scene_file(path, keep_points=2_000, chunk_points=1_500)
    assert np.array_equal(again.points, cloud.points)


def test_an_upload_that_fails_midway_stores_nothing(
    app: TestClient, labeller: dict[str, str], engine: sa.Engine, own_settings: Settings
) -> None:
    """A colour out of range far into a downsampled binary PLY: 422 naming the vertex (as
    counted from the file's start), no row, no blob, no audit entry."""
    frame = small_frame()
    keep = valid(frame)
    xyz = frame.points[keep]
    names = ("x", "y", "z", "red", "green", "blue")
    records = np.zeros(len(xyz), dtype=[(n, "<f4") for n in names])
    for axis, name in enumerate("xyz"):
        records[name] = xyz[:, axis]
    for k, name in enumerate(names[3:]):
        records[name] = frame.colours[keep][:, k] / 255
    records["green"][-3] = 7.0  # a float colour outside 0..1, near the end
    header = "".join(
        ["ply\nformat binary_little_endian 1.0\n", f"element vertex {len(xyz)}\n"]
        + [f"property float {n}\n" for n in names]
        + ["end_header\n"]
    )
    data = header.encode() + records.tobytes()
    before = _state(engine, own_settings.blob_path)
    response = _upload(app, labeller, "broken", data)
    assert response.status_code == 422, response.text
    assert f"vertex {int(keep.sum()) - 3}" in response.json()["detail"][0]["msg"]
    assert _state(engine, own_settings.blob_path) == before


# -- quota and one reader at a time -------------------------------------------------------------
@pytest.mark.parametrize(
    ("quota", "words"),
    [({"scene_quota_count": 1}, "stored scenes"), ({"scene_quota_bytes": 1}, "bytes")],
    ids=["count", "bytes"],
)
def test_an_admin_past_the_scene_quota_gets_403_and_nothing_is_stored(
    quota: dict[str, int],
    words: str,
    own_settings: Settings,
    db: Session,
    engine: sa.Engine,
) -> None:
    ensure_first_admin(db=db, settings=own_settings)
    create_admin(db=db, username="lab203", password=PASSWORD, role="labeller")
    with app_client(own_settings.model_copy(update=quota)) as client:
        labeller = login(client, "lab203", PASSWORD)
        owner = login(client, "admin", "admin-password-for-tests")
        assert _upload(client, labeller, "first", _scan()).status_code == 201
        before = _state(engine, own_settings.blob_path)
        response = _upload(client, labeller, "second", _scan())
        assert response.status_code == 403, response.text
        assert "quota" in response.json()["detail"] and words in response.json()["detail"]
        assert _state(engine, own_settings.blob_path) == before
        # the quota is the labeller's own: another admin still uploads
        assert _upload(client, owner, "owners", _scan()).status_code == 201


def test_a_second_upload_while_one_is_read_gets_429(
    app: TestClient, labeller: dict[str, str]
) -> None:
    first = _upload(app, labeller, "warm-up", _scan())  # makes the process's reading slot
    assert first.status_code == 201
    slots: threading.BoundedSemaphore = app.app.state.scene_reads  # type: ignore[attr-defined]
    assert slots.acquire(blocking=False)  # a scene being read
    try:
        response = _upload(app, labeller, "meanwhile", _scan())
    finally:
        slots.release()
    assert response.status_code == 429, response.text
    assert int(response.headers["Retry-After"]) >= 1
    assert _upload(app, labeller, "meanwhile", _scan()).status_code == 201


# -- deletion -------------------------------------------------------------------------------------
def test_an_owner_deletes_a_scene_its_objects_and_blobs_audited(
    app: TestClient,
    owner: dict[str, str],
    labeller: dict[str, str],
    engine: sa.Engine,
    own_settings: Settings,
) -> None:
    before = _state(engine, own_settings.blob_path)
    made = _upload(app, labeller, "doomed", _scan()).json()
    scene_id, object_id = made["scene"]["id"], made["object"]["id"]
    assert app.delete(f"{SCENES}/{scene_id}", headers=labeller).status_code == 403
    response = app.delete(f"{SCENES}/{scene_id}", headers=owner)
    assert response.status_code == 204, response.text
    assert app.get(f"{SCENES}/{scene_id}", headers=owner).status_code == 404
    assert app.get(f"{OBJECTS}/{object_id}", headers=owner).status_code == 404
    after = _state(engine, own_settings.blob_path)
    assert after["blobs"] == before["blobs"] == 0  # every blob the upload stored is gone
    assert after["scenes"] == before["scenes"] and after["objects"] == before["objects"]
    (entry,) = _audit(engine, "scene.delete")
    assert entry.actor == "admin" and entry.before["objects"] == ["doomed"]
    assert entry.target == f"scene:{scene_id}"


def test_an_owner_deletes_an_object_with_parts_but_no_demonstrations(
    app: TestClient, owner: dict[str, str], engine: sa.Engine, own_settings: Settings, db: Session
) -> None:
    made = _upload(app, owner, "labelled", _scan()).json()
    object_id = made["object"]["id"]
    blobs = BlobStore(own_settings.blob_path)
    scenes.segment_scene(db=db, blobs=blobs, scene_id=made["scene"]["id"])
    part = app.post(
        f"{OBJECTS}/{object_id}/parts", headers=owner, json={"supervoxels": [0], "label": "x"}
    )
    assert part.status_code == 201, part.text
    manual = app.post(
        f"{OBJECTS}/{object_id}/manuals",
        headers=owner,
        json={"steps": [{"part_id": part.json()["id"], "instruction": "Push the lever"}]},
    )
    assert manual.status_code == 201, manual.text
    response = app.delete(f"{OBJECTS}/{object_id}", headers=owner)
    assert response.status_code == 204, response.text
    state = _state(engine, own_settings.blob_path)
    assert (
        state["blobs"] == 0 and app.get(f"{OBJECTS}/{object_id}", headers=owner).status_code == 404
    )
    (entry,) = _audit(engine, "object.delete")
    assert entry.before["object"] == "labelled" and entry.before["scene_deleted"] is True


def test_an_object_with_demonstrations_is_not_deleted_409_says_why(
    app: TestClient, owner: dict[str, str], engine: sa.Engine, db: Session
) -> None:
    with engine.connect() as connection:
        object_id, name = connection.execute(
            sa.select(models.Object.id, models.Object.name)
            .join(
                models.CrowdDemonstration, models.CrowdDemonstration.object_id == models.Object.id
            )
            .limit(1)
        ).one()
    before = _state(engine, Path("/nonexistent"))
    response = app.delete(f"{OBJECTS}/{object_id}", headers=owner)
    assert response.status_code == 409, response.text
    assert name in response.json()["detail"] and "demonstration" in response.json()["detail"]
    with engine.connect() as connection:
        scene_id = connection.execute(
            sa.select(models.Object.scene_id).where(models.Object.id == object_id)
        ).scalar_one()
    response = app.delete(f"{SCENES}/{scene_id}", headers=owner)
    assert response.status_code == 409 and "demonstration" in response.json()["detail"]
    assert _state(engine, Path("/nonexistent")) == before
    assert _audit(engine, "object.delete") == [] and _audit(engine, "scene.delete") == []


def test_a_scene_being_segmented_is_not_deleted(
    app: TestClient, owner: dict[str, str], engine: sa.Engine
) -> None:
    made = _upload(app, owner, "busy", _scan()).json()
    scene_id, job_id = made["scene"]["id"], made["scene"]["segmentation"]["job_id"]
    with engine.begin() as connection:
        connection.execute(
            sa.update(models.Job).where(models.Job.id == job_id).values(status="running")
        )
    response = app.delete(f"{SCENES}/{scene_id}", headers=owner)
    assert response.status_code == 409 and "being segmented" in response.json()["detail"]
    assert app.get(f"{SCENES}/{scene_id}", headers=owner).status_code == 200
    assert _audit(engine, "scene.delete") == []
