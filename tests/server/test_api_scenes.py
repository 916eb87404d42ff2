"""Scenes in through the API: every format accepted with its valid points and colours, every
bad file refused with a 4xx that names the problem and nothing stored; the support plane
(z up, flip, set, estimate); the supervoxels and what the labelling view gets."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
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
from server.main import create_app
from server.pointcloud import decode_array
from server.services import scenes
from server.services.admins import ensure_first_admin
from tests.server.conftest import make_settings
from tests.server.scans import full_frame, scan_bytes, small_frame, valid

SCENES = "/api/v1/admin/scenes"


@pytest.fixture
def owner(client: TestClient, db: Session, settings: Settings) -> dict[str, str]:
    ensure_first_admin(db=db, settings=settings)
    assert settings.first_admin_password is not None
    response = client.post(
        "/api/v1/admin/login",
        json={"username": "admin", "password": settings.first_admin_password.get_secret_value()},
    )
    return {"Authorization": f"Bearer {response.json()['access_token']}"}


def upload(
    client: TestClient,
    headers: dict[str, str],
    data: bytes,
    name: str,
    filename: str = "scan",
    up: str = "camera",
) -> Any:
    """POST a scan (by default one depth frame in the camera's optical frame: up is −y)."""
    return client.post(
        SCENES,
        headers=headers,
        files={"file": (filename, data, "application/octet-stream")},
        data={"object": name, "up": up},
    )


def stored(engine: sa.Engine, blob_dir: Path) -> dict[str, int]:
    """Rows an upload writes, and the blobs on disk."""
    with engine.connect() as connection:
        counts = {
            t.__tablename__: connection.execute(
                sa.select(sa.func.count()).select_from(t)
            ).scalar_one()
            for t in (models.Scene, models.Object, models.AuditEntry, models.Job)
        }
    counts["blobs"] = sum(1 for p in blob_dir.rglob("*") if p.is_file())
    return counts


# -- the good-file matrix ------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", list(CloudFormat), ids=[f.value for f in CloudFormat])
def test_every_format_is_accepted_with_its_points_and_colours(
    fmt: CloudFormat,
    client: TestClient,
    owner: dict[str, str],
    db: Session,
    blobs: BlobStore,
) -> None:
    frame = small_frame()
    keep = valid(frame)
    response = upload(client, owner, scan_bytes(fmt), "scan-" + fmt.value.replace("_", "-"))
    assert response.status_code == 201, response.text
    scene = response.json()["scene"]
    assert scene["n_points"] == int(keep.sum()) and scene["dropped_points"] == 0
    assert scene["has_colours"] and scene["source_format"] == fmt.value
    row = db.get(models.Scene, scene["id"])
    assert row is not None and row.sensor_points_hash and row.colours_hash
    points = np.asarray(decode_array(blobs.get(row.sensor_points_hash)), dtype=np.float64)
    colours = decode_array(blobs.get(row.colours_hash))
    np.testing.assert_allclose(points, frame.points[keep], atol=1e-6)  # float32 in the file
    np.testing.assert_array_equal(colours, frame.colours[keep])


@pytest.mark.parametrize(
    "fmt", [CloudFormat.PCD_ASCII, CloudFormat.PCD_BINARY, CloudFormat.PCD_BINARY_COMPRESSED]
)
def test_organized_frame_with_nan_pixels_drops_and_counts_them(
    fmt: CloudFormat, client: TestClient, owner: dict[str, str], db: Session, blobs: BlobStore
) -> None:
    frame = small_frame()
    keep = valid(frame)
    response = upload(client, owner, scan_bytes(fmt, organized=True), "organized")
    assert response.status_code == 201, response.text
    scene = response.json()["scene"]
    assert scene["organized_shape"] == [frame.width, frame.height]
    assert scene["n_points"] == int(keep.sum()) and scene["dropped_points"] == int((~keep).sum())
    row = db.get(models.Scene, scene["id"])
    assert row is not None and row.colours_hash is not None
    np.testing.assert_array_equal(decode_array(blobs.get(row.colours_hash)), frame.colours[keep])


def test_a_whole_kinect_frame_as_binary_compressed_pcd(
    client: TestClient, owner: dict[str, str], db: Session, blobs: BlobStore
) -> None:
    """640×480 = 307 200 pixels, PCL's default encoding for a saved frame, NaN where the
    sensor saw nothing: every valid pixel kept with its colour, the invalid ones counted."""
    frame = full_frame()
    keep = valid(frame)
    assert len(keep) == 307_200 and 0 < (~keep).sum() < 307_200
    data = scan_bytes(CloudFormat.PCD_BINARY_COMPRESSED, frame, organized=True)
    response = upload(client, owner, data, "kinect-frame", "frame_0001.pcd", up="auto")
    assert response.status_code == 201, response.text
    scene = response.json()["scene"]
    assert scene["n_points"] == int(keep.sum()) and scene["dropped_points"] == int((~keep).sum())
    assert scene["organized_shape"] == [640, 480] and scene["source_name"] == "frame_0001.pcd"
    row = db.get(models.Scene, scene["id"])
    assert row is not None and row.colours_hash is not None and row.sensor_points_hash
    np.testing.assert_array_equal(decode_array(blobs.get(row.colours_hash)), frame.colours[keep])
    sensor = np.asarray(decode_array(blobs.get(row.sensor_points_hash)), dtype=np.float64)
    np.testing.assert_allclose(sensor, frame.points[keep], atol=1e-6)
    # the counter is found (an organized frame: up is the camera's −y), not the larger
    # backsplash behind it: in the world frame the sensor's "up" is z
    plane = scene["plane"]
    rotation = np.asarray(plane["world_from_sensor"])[:3, :3]
    np.testing.assert_allclose(rotation @ frame.up, [0, 0, 1], atol=0.02)
    assert response.json()["object"]["name"] == "kinect-frame"


# -- the bad-file matrix ---------------------------------------------------------------------------
def _points() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    return rng.random((50, 3)), (rng.random((50, 3)) * 255).astype(np.uint8)


def _file(fmt: CloudFormat) -> bytes:
    return encode_cloud(*_points(), format=fmt)


@dataclass(frozen=True)
class Bad:
    name: str
    data: Callable[[], bytes]
    status: int
    message: str
    object: str = "bad-scan"


BAD_FILES = [
    Bad("empty file", lambda: b"", 422, "the file is empty"),
    Bad("binary garbage", lambda: bytes(range(256)) * 4, 422, "not text"),
    Bad(
        "PLY header never ends",
        lambda: _file(CloudFormat.PLY_ASCII).split(b"end_header")[0],
        422,
        "never ends",
    ),
    Bad(
        "PLY header lies about the count",
        lambda: _file(CloudFormat.PLY_ASCII).replace(b"vertex 50", b"vertex 500"),
        422,
        "declares 500 'vertex' lines but the data ends after 50",
    ),
    Bad(
        "binary PLY truncated",
        lambda: _file(CloudFormat.PLY_BINARY_LITTLE_ENDIAN)[:-100],
        422,
        "the data ends after 43",
    ),
    Bad(
        "PLY without vertices",
        lambda: (
            b"ply\nformat ascii 1.0\nelement face 1\n"
            b"property list uchar int vertex_indices\nend_header\n3 0 1 2\n"
        ),
        422,
        "no 'vertex' element",
    ),
    Bad(
        "PLY without x",
        lambda: _file(CloudFormat.PLY_ASCII).replace(b"property float x", b"property float q"),
        422,
        "no 'x' property",
    ),
    Bad(
        "PLY row short of a column",
        lambda: (
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
            b"property float z\nend_header\n1 2 3\n4 5\n"
        ),
        422,
        "line 9: 2 values where a vertex line needs 3",
    ),
    Bad(
        "PCD POINTS disagrees with WIDTH × HEIGHT",
        lambda: _file(CloudFormat.PCD_ASCII).replace(b"POINTS 50", b"POINTS 40"),
        422,
        "POINTS says 40",
    ),
    Bad(
        "PCD binary_compressed with a corrupt LZF stream",
        lambda: _file(CloudFormat.PCD_BINARY_COMPRESSED)[:-60] + b"\xff" * 60,
        422,
        "corrupt LZF stream",
    ),
    Bad(
        "PCD without x",
        lambda: _file(CloudFormat.PCD_ASCII).replace(b"FIELDS x y z", b"FIELDS a y z"),
        422,
        "FIELDS has no 'x'",
    ),
    Bad(
        "PCD field of an unknown type",
        lambda: _file(CloudFormat.PCD_ASCII).replace(b"TYPE F F F U", b"TYPE F F F Q"),
        422,
        "unsupported type Q",
    ),
    Bad("CSV of four columns", lambda: b"0.1,0.2,0.3,0.4\n", 422, "4 values"),
    Bad("CSV with a word", lambda: b"0.1,0.2,abc\n", 422, "not a number"),
    Bad("CSV colour over 255", lambda: b"0.1,0.2,0.3,300,0,0\n", 422, "0..255; found 300"),
    Bad(
        "every point NaN",
        lambda: b"nan,nan,nan\ninf,0,0\n",
        422,
        "no valid point: all 2 points are NaN or infinite",
    ),
    Bad(
        "more points than the limit",
        lambda: (
            _file(CloudFormat.PCD_ASCII)
            .replace(b"WIDTH 50", b"WIDTH 50000000")
            .replace(b"POINTS 50", b"POINTS 50000000")
        ),
        413,
        "over the limit of 10000000",
    ),
    Bad("object name with a path", lambda: _file(CloudFormat.PLY_ASCII), 422, "plain", "../x"),
    Bad("object name taken", lambda: _file(CloudFormat.PLY_ASCII), 409, "exists already", "obj001"),
]


@pytest.mark.parametrize("bad", BAD_FILES, ids=[b.name for b in BAD_FILES])
def test_bad_file_answers_4xx_naming_the_problem_and_stores_nothing(
    bad: Bad, client: TestClient, owner: dict[str, str], engine: sa.Engine, blob_dir: Path
) -> None:
    before = stored(engine, blob_dir)
    response = upload(client, owner, bad.data(), bad.object, "broken.bin")
    assert response.status_code == bad.status, response.text
    assert bad.message in response.text, response.text
    if bad.status == 422 and bad.object == "bad-scan":
        assert "broken.bin" in response.text  # the message names the file
    assert stored(engine, blob_dir) == before


def test_upload_without_a_file_or_name_is_422(client: TestClient, owner: dict[str, str]) -> None:
    no_file = client.post(SCENES, headers=owner, data={"object": "x"})
    assert no_file.status_code == 422 and "file" in no_file.text
    no_name = client.post(SCENES, headers=owner, files={"file": ("a", b"1,2,3\n", "x")})
    assert no_name.status_code == 422 and "object" in no_name.text


def test_scene_file_over_the_upload_limit_is_413(
    tmp_path: Path, db_url: str, blob_dir: Path, db: Session
) -> None:
    settings = make_settings(tmp_path, db_url, blob_dir, max_scene_upload_bytes=20_000)
    ensure_first_admin(db=db, settings=settings)
    app = create_app(settings)
    with TestClient(app) as small:
        token = small.post(
            "/api/v1/admin/login",
            json={"username": "admin", "password": "admin-password-for-tests"},
        ).json()["access_token"]
        headers = {"Authorization": f"Bearer {token}"}
        big = upload(small, headers, scan_bytes(CloudFormat.PLY_ASCII), "too-big")
        anonymous = upload(small, {}, b"1,2,3\n" * 200_000, "x")
    app.state.engine.dispose()
    assert big.status_code == 413 and "over 20000 bytes" in big.text
    # without credentials the ordinary body limit applies (nothing big is read for nobody)
    assert anonymous.status_code == 413 and f"over {settings.max_request_bytes} bytes" in (
        anonymous.text
    )


# -- the plane ------------------------------------------------------------------------------------
@pytest.fixture
def scan(client: TestClient, owner: dict[str, str]) -> dict[str, Any]:
    response = upload(client, owner, scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN), "scan")
    assert response.status_code == 201, response.text
    return dict(response.json())


def _world(db: Session, blobs: BlobStore, scene_id: int) -> np.ndarray:
    row = db.get(models.Scene, scene_id, populate_existing=True)
    assert row is not None
    return np.asarray(decode_array(blobs.get(row.points_hash)))


def test_the_support_plane_makes_the_world_z_up(
    scan: dict[str, Any], db: Session, blobs: BlobStore
) -> None:
    scene = scan["scene"]
    plane = scene["plane"]
    transform = np.asarray(plane["world_from_sensor"])
    np.testing.assert_allclose(transform[:3, :3] @ small_frame().up, [0, 0, 1], atol=0.02)
    world = _world(db, blobs, scene["id"])
    on_plane = np.abs(world[:, 2]) < 0.01
    assert on_plane.sum() == pytest.approx(plane["inliers"], rel=0.02)
    # the appliance and the backsplash rise above; only the counter's front edge is below
    assert (world[:, 2] > 0.01).sum() > 5 * (world[:, 2] < -0.01).sum()
    # the sensor looks down at the counter from above it
    assert plane["sensor_position"][2] > 0.3


def test_flip_then_set_the_plane_back(
    scan: dict[str, Any], client: TestClient, owner: dict[str, str], db: Session, blobs: BlobStore
) -> None:
    scene_id = scan["scene"]["id"]
    up = _world(db, blobs, scene_id)
    flipped = client.put(f"{SCENES}/{scene_id}/plane", json={"mode": "flip"}, headers=owner)
    assert flipped.status_code == 200, flipped.text
    assert flipped.json()["plane"]["orientation"] == "flipped"
    down = _world(db, blobs, scene_id)
    np.testing.assert_allclose(down[:, 2], -up[:, 2], atol=1e-9)
    # set it from the current (upside-down) world: its floor is z = 0 with up at -z
    back = client.put(
        f"{SCENES}/{scene_id}/plane",
        json={"mode": "set", "coefficients": [0, 0, -1, 0]},
        headers=owner,
    )
    assert back.status_code == 200, back.text
    np.testing.assert_allclose(_world(db, blobs, scene_id)[:, 2], up[:, 2], atol=1e-6)
    hinted = client.put(
        f"{SCENES}/{scene_id}/plane", json={"mode": "estimate", "up_hint": [0, 0, 1]}, headers=owner
    )
    assert hinted.status_code == 200 and hinted.json()["plane"]["orientation"] == "hint"
    np.testing.assert_allclose(_world(db, blobs, scene_id)[:, 2], up[:, 2], atol=2e-3)
    entries = db.scalars(
        sa.select(models.AuditEntry.action).where(models.AuditEntry.target == f"scene:{scene_id}")
    ).all()
    assert entries.count("scene.plane") == 3 and "scene.upload" in entries


@pytest.mark.parametrize(
    ("body", "status", "message"),
    [
        ({"mode": "set"}, 422, "required when mode is 'set'"),
        ({"mode": "set", "coefficients": [0, 0, 0, 1]}, 422, "must not be zero"),
        ({"mode": "tilt"}, 422, "mode"),
        ({"mode": "set", "coefficients": [0, 0, 1]}, 422, "coefficients"),
        ({"mode": "flip", "extra": 1}, 422, "extra"),
    ],
)
def test_bad_plane_changes_are_422(
    body: dict[str, Any],
    status: int,
    message: str,
    scan: dict[str, Any],
    client: TestClient,
    owner: dict[str, str],
) -> None:
    response = client.put(f"{SCENES}/{scan['scene']['id']}/plane", json=body, headers=owner)
    assert response.status_code == status and message in response.text, response.text


def test_the_plane_of_an_imported_scene_cannot_change(
    client: TestClient, owner: dict[str, str]
) -> None:
    response = client.put(f"{SCENES}/1/plane", json={"mode": "flip"}, headers=owner)
    assert response.status_code == 409 and "imported in the world frame" in response.text


# -- segmentation and labels ----------------------------------------------------------------------
def test_segmentation_is_a_job_whose_handler_stores_supervoxels(
    scan: dict[str, Any],
    client: TestClient,
    owner: dict[str, str],
    db: Session,
    blobs: BlobStore,
    settings: Settings,
) -> None:
    scene = scan["scene"]
    assert scene["segmentation"]["status"] == "queued"
    job = db.get(models.Job, scene["segmentation"]["job_id"])
    assert job is not None and job.kind == scenes.SEGMENT_JOB
    again = client.post(f"{SCENES}/{scene['id']}/segmentation", headers=owner)
    assert again.status_code == 202 and again.json()["segmentation"]["job_id"] == job.id
    stages: list[tuple[str, float]] = []
    result = scenes.segment_scene_job(
        db=db, blobs=blobs, payload=job.payload, progress=lambda s, f: stages.append((s, f))
    )
    assert result["points"] == scene["n_points"] and result["supervoxels"] > 50
    assert stages[-1] == ("done", 1.0) and all(0 <= f <= 1 for _, f in stages)
    row = db.get(models.Scene, scene["id"])
    assert row is not None and row.supervoxels_hash is not None
    labels = decode_array(blobs.get(row.supervoxels_hash))
    assert labels.shape == (scene["n_points"],) and labels.max() + 1 == result["supervoxels"]
    response = client.get(f"{SCENES}/{scene['id']}/labels?lod=1", headers=owner)
    assert response.status_code == 200
    view = response.json()
    assert view["n_supervoxels"] == result["supervoxels"]
    assert (
        len(view["supervoxels"])
        == view["n_points"]
        == min(scene["n_points"], settings.scene_lod_points[1])
    )
    assert all(0 <= a < b < view["n_supervoxels"] for a, b in view["edges"])
    with pytest.raises(Exception, match="scene_id"):
        scenes.segment_scene_job(db=db, blobs=blobs, payload={})


def test_labels_of_an_imported_scene_show_its_parts(
    client: TestClient, owner: dict[str, str]
) -> None:
    detail = client.get("/api/v1/admin/objects/1", headers=owner).json()
    view = client.get(f"{SCENES}/{detail['scene_id']}/labels", headers=owner).json()
    assert view["supervoxels"] is None and view["edges"] is None
    assert [p["name"] for p in view["parts"]] == [p["name"] for p in detail["part_list"]]
    marked = [i for p in view["parts"] for i in p["points"]]
    assert marked and len(set(marked)) == len(marked)  # disjoint
    assert all(0 <= i < view["n_points"] for i in marked)
    bad = client.get(f"{SCENES}/{detail['scene_id']}/labels?lod=7", headers=owner)
    assert bad.status_code == 422 and "level of detail" in bad.text


def test_a_single_frame_needs_to_say_where_up_is(
    client: TestClient, owner: dict[str, str], db: Session, blobs: BlobStore
) -> None:
    """Its valid points alone (no organized shape to tell it is one frame): the largest
    plane is the backsplash, not the counter; ``up=camera`` finds the counter, and a bad
    ``up`` is refused."""
    data = scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN)
    guessed = upload(client, owner, data, "guessed", up="auto").json()["scene"]["plane"]
    told = upload(client, owner, data, "told", up="camera").json()["scene"]["plane"]
    up = small_frame().up
    assert abs(np.asarray(guessed["world_from_sensor"])[:3, :3] @ up)[2] < 0.5  # the wall
    np.testing.assert_allclose(
        np.asarray(told["world_from_sensor"])[:3, :3] @ up, [0, 0, 1], atol=0.02
    )
    bad = upload(client, owner, data, "bad-up", up="sideways")
    assert bad.status_code == 422 and "up" in bad.text
