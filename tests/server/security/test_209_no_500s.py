"""Issue 24.9: the inputs that made the server answer 500 are 4xx that name the problem.

Huge coordinates (``/predict`` at 1e155, a scene scaled by 1e38, a text scan at 1e308)
are refused by the one coordinate bound (``server.pointcloud.MAX_COORDINATE_M``) before
any geometry, with nothing stored; five concurrent uploads of one object name store one
object and answer the others 409 naming the name (SQLite and PostgreSQL).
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

from robobarista_core.pointcloud_io import CloudFormat, encode_cloud
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import ConflictError
from server.pointcloud import MAX_COORDINATE_M, ply_bytes
from server.services import scenes
from server.services.admins import ensure_first_admin
from server.services.api_keys import create_api_key
from tests.server.conftest import make_settings
from tests.server.helpers import login
from tests.server.scans import scan_bytes, small_frame, valid
from tests.server.security.conftest import app_client

SCENES = "/api/v1/admin/scenes"
PREDICT = "/api/v1/predict"


@pytest.fixture
def own_settings(tmp_path: Path, db_url: str) -> Settings:
    """Settings with a blob store of this test's own (its blobs can be counted)."""
    return make_settings(tmp_path, db_url, tmp_path / "blobs")


@pytest.fixture
def owner_client(
    own_settings: Settings, db: Session
) -> Iterator[tuple[TestClient, dict[str, str]]]:
    ensure_first_admin(db=db, settings=own_settings)
    with app_client(own_settings) as client:
        yield client, login(client, "admin", "admin-password-for-tests")


def _rows(engine: sa.Engine, blob_dir: Path) -> dict[str, int]:
    with engine.connect() as connection:
        counts = {
            table.__tablename__: connection.execute(
                sa.select(sa.func.count()).select_from(table)
            ).scalar_one()
            for table in (models.Scene, models.Object, models.AuditEntry, models.Job)
        }
    counts["blobs"] = sum(1 for p in blob_dir.rglob("*") if p.is_file())
    return counts


def _scan_points() -> tuple[Any, Any]:
    frame = small_frame()
    keep = valid(frame)
    return frame.points[keep], frame.colours[keep]


@pytest.mark.parametrize(
    ("fmt", "scale", "filename"),
    [
        (CloudFormat.PLY_BINARY_LITTLE_ENDIAN, 1e38, "scaled.ply"),
        (CloudFormat.XYZRGB_TEXT, 1e308, "far.xyz"),
    ],
    ids=["ply-1e38", "text-1e308"],
)
def test_scene_with_huge_coordinates_is_422_and_stores_nothing(
    fmt: CloudFormat,
    scale: float,
    filename: str,
    owner_client: tuple[TestClient, dict[str, str]],
    engine: sa.Engine,
    own_settings: Settings,
) -> None:
    client, headers = owner_client
    xyz, rgb = _scan_points()
    if scale < 1e39:
        data = encode_cloud(xyz * scale, rgb, format=fmt, precision="float32")
    else:
        data = encode_cloud(xyz * scale, rgb, format=fmt, precision="float64")
    before = _rows(engine, own_settings.blob_path)
    response = client.post(
        SCENES,
        headers=headers,
        files={"file": (filename, data, "application/octet-stream")},
        data={"object": "far-away", "up": "camera"},
    )
    assert response.status_code == 422, response.text
    error = response.json()["detail"][0]
    assert error["loc"] == ["body", "file"]
    assert filename in error["msg"] and f"±{MAX_COORDINATE_M:g} m" in error["msg"]
    assert "out of range" in error["msg"]
    assert _rows(engine, own_settings.blob_path) == before


@pytest.fixture
def robot(
    settings: Settings, db: Session, serving: models.ModelVersion
) -> Iterator[tuple[TestClient, dict[str, str]]]:
    _, secret = create_api_key(db=db, name="arm-209", admin=None)
    with app_client(settings) as client:
        client.app.state.serving.refresh()  # type: ignore[attr-defined]
        yield client, {"X-API-Key": secret}


def _part(scale: float) -> Any:
    rng = np.random.default_rng(3)
    return rng.normal(scale=0.03, size=(200, 3)) + np.array([0.5, 0.1, 0.9]) * scale


@pytest.mark.parametrize("scale", [1e155, 1e200, 2e4])
def test_predict_with_huge_world_coordinates_is_422_naming_the_point(
    scale: float, robot: tuple[TestClient, dict[str, str]]
) -> None:
    client, key = robot
    body = {"points": _part(scale).tolist(), "instruction": "push the lever", "frame": "world"}
    response = client.post(PREDICT, headers=key, json=body)
    assert response.status_code == 422, response.text
    error = response.json()["detail"][0]
    assert error["loc"][:2] == ["body", "points"]
    assert f"±{MAX_COORDINATE_M:g} m" in error["msg"]


def test_predict_ply_with_huge_coordinates_is_422(robot: tuple[TestClient, dict[str, str]]) -> None:
    client, key = robot
    response = client.post(
        f"{PREDICT}/ply",
        headers=key,
        files={"cloud": ("part.ply", ply_bytes(_part(1e30), None), "application/octet-stream")},
        data={"instruction": "push the lever", "frame": "world"},
    )
    assert response.status_code == 422, response.text
    assert f"±{MAX_COORDINATE_M:g} m" in response.json()["detail"][0]["msg"]


def test_predict_in_range_still_answers(robot: tuple[TestClient, dict[str, str]]) -> None:
    """The bound refuses only what is beyond it: a part 1 km away is served."""
    client, key = robot
    body = {"points": _part(1e3).tolist(), "instruction": "push the lever", "frame": "world"}
    response = client.post(PREDICT, headers=key, json=body)
    assert response.status_code == 200, response.text


def test_concurrent_uploads_of_one_name_store_one_object_and_answer_409(
    own_settings: Settings, engine: sa.Engine, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Five uploads of ``twin`` at once, each in its own thread and database session,
    all past the name check before any commits: one object, four ConflictErrors."""
    uploads = 5
    everyone_checked = threading.Barrier(uploads, timeout=60)
    estimate = scenes._estimate

    def estimate_after_all_checked(*args: Any) -> Any:
        everyone_checked.wait()  # every upload has passed check_object_name by now
        return estimate(*args)

    monkeypatch.setattr(scenes, "_estimate", estimate_after_all_checked)
    data = scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN)
    outcomes: list[object] = []

    def upload() -> None:
        with Session(engine) as db:
            try:
                obj = scenes.add_scene(
                    db=db,
                    blobs=BlobStore(own_settings.blob_path),
                    settings=own_settings,
                    data=data,
                    filename="twin.ply",
                    object_name="twin",
                    admin=None,
                    segment=False,
                    up="camera",
                )
                outcomes.append(obj.id)
            except Exception as error:  # the outcome is what is checked
                outcomes.append(error)

    threads = [threading.Thread(target=upload) for _ in range(uploads)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    conflicts = [o for o in outcomes if isinstance(o, ConflictError)]
    stored = [o for o in outcomes if isinstance(o, int)]
    assert len(stored) == 1 and len(conflicts) == uploads - 1, outcomes
    assert all("'twin'" in c.message for c in conflicts)
    with engine.connect() as connection:
        names = connection.execute(
            sa.select(models.Object.name).where(models.Object.name == "twin")
        ).all()
        audits = connection.execute(
            sa.select(sa.func.count())
            .select_from(models.AuditEntry)
            .where(models.AuditEntry.action == "scene.upload")
        ).scalar_one()
    assert len(names) == 1 and audits == 1
