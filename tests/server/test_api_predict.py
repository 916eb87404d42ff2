"""The prediction API for robots: API keys on every route, the serving model (and 503
without one), part and world frames, PLY uploads, batches, bad input, rate limits, and
the hot swap of a newly promoted version."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning import TransferModel, create
from robobarista_core.part_frame import part_frame_from_points
from robobarista_core.rotations import from_matrix, to_matrix
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.main import create_app
from server.pointcloud import ply_bytes
from server.services import registry
from server.services.api_keys import create_api_key, revoke_api_key
from server.services.trajectories import trajectory_rows
from tests.server.conftest import make_settings
from tests.server.helpers import enter, invite_entry, waypoint_rows

PREDICT = "/api/v1/predict"
#: Small limits, so that the bad-input cases stay small.
LIMITS = {
    "predict_max_points": 5000,
    "predict_max_k": 5,
    "predict_max_batch": 3,
    "predict_max_instruction_chars": 120,
    "predict_limits_per_key": "30/minute",
}


@pytest.fixture
def robot_settings(tmp_path: Path, db_url: str, blob_dir: Path) -> Settings:
    return make_settings(tmp_path, db_url, blob_dir, **LIMITS)


@pytest.fixture
def robot_client(robot_settings: Settings) -> Iterator[TestClient]:
    app = create_app(robot_settings)
    with TestClient(app) as client:
        yield client
    app.state.engine.dispose()


@pytest.fixture
def key(db: Session) -> dict[str, str]:
    _, secret = create_api_key(db=db, name="arm-1", admin=None)
    return {"X-API-Key": secret}


def _refresh(client: TestClient) -> None:
    """Let this process see the registry now (its poller looks every model_poll_s)."""
    client.app.state.serving.refresh()  # type: ignore[attr-defined]


@pytest.fixture
def task(synth_dataset: Dataset) -> Any:
    return synth_dataset.tasks()[0]


def _cloud(points: PointCloud) -> PointCloud:
    """The points as float32 (as a binary PLY carries them), back in float64."""
    return PointCloud.make(points.xyz.astype(np.float32).astype(np.float64), points.rgb)


def _body(points: PointCloud, instruction: str, **extra: Any) -> dict[str, Any]:
    rows = (
        points.xyz.tolist() if points.rgb is None else np.hstack([points.xyz, points.rgb]).tolist()
    )
    return {"points": rows, "instruction": instruction, **extra}


def _ply_form(points: PointCloud, instruction: str, **fields: Any) -> dict[str, Any]:
    return {
        "files": {
            "cloud": ("part.ply", ply_bytes(points.xyz, points.rgb), "application/octet-stream")
        },
        "data": {"instruction": instruction, **{k: str(v) for k, v in fields.items()}},
    }


def test_status_and_predict_without_a_model_answer_503_with_retry_after(
    robot_client: TestClient, key: dict[str, str], task: Any
) -> None:
    status = robot_client.get(f"{PREDICT}/status").json()
    assert status["status"] == "no_model" and status["version"] is None
    response = robot_client.post(PREDICT, json=_body(task.part.points, "push it"), headers=key)
    assert response.status_code == 503 and response.headers["Retry-After"] == "30"
    assert "no model is serving yet" in response.json()["detail"]


ROUTES = ["json", "batch", "ply"]


def _call(client: TestClient, route: str, headers: dict[str, str], task: Any) -> Any:
    points = _cloud(task.part.points)
    if route == "json":
        return client.post(PREDICT, json=_body(points, task.instruction), headers=headers)
    if route == "batch":
        body = {"queries": [_body(points, task.instruction)]}
        return client.post(f"{PREDICT}/batch", json=body, headers=headers)
    return client.post(f"{PREDICT}/ply", headers=headers, **_ply_form(points, task.instruction))


@pytest.mark.parametrize("route", ROUTES)
def test_every_predict_route_needs_a_valid_api_key(
    route: str,
    robot_client: TestClient,
    robot_settings: Settings,
    admin_headers: dict[str, str],
    db: Session,
    serving: models.ModelVersion,
    task: Any,
) -> None:
    _refresh(robot_client)
    missing = _call(robot_client, route, {}, task)
    assert missing.status_code == 401 and "missing API key" in missing.text
    worker, _ = enter(robot_client, invite_entry(robot_settings))
    assert "missing API key" in _call(robot_client, route, worker, task).text
    token = worker["Authorization"].removeprefix("Bearer ")
    as_key = _call(robot_client, route, {"X-API-Key": token}, task)
    assert as_key.status_code == 401 and "invalid or revoked" in as_key.text
    assert _call(robot_client, route, admin_headers, task).status_code == 401
    row, secret = create_api_key(db=db, name="arm-2", admin=None)
    assert _call(robot_client, route, {"X-API-Key": secret}, task).status_code == 200
    revoke_api_key(db=db, key_id=row.id, admin=None)
    revoked = _call(robot_client, route, {"X-API-Key": secret}, task)
    assert revoked.status_code == 401 and "invalid or revoked" in revoked.text


def test_part_frame_prediction_is_the_serving_models_ranking(
    robot_client: TestClient,
    key: dict[str, str],
    served: tuple[models.ModelVersion, TransferModel],
    task: Any,
) -> None:
    version, model = served
    _refresh(robot_client)
    points = _cloud(task.part.points)
    response = robot_client.post(PREDICT, json=_body(points, task.instruction, k=3), headers=key)
    assert response.status_code == 200, response.text
    data = response.json()
    assert data["model_version"] == version.id and data["model"] == "similarity-weights"
    assert data["frame"] == "part" and data["part_frame"] is None
    expected = model.rank(points, task.instruction, k=3)
    assert [t["rank"] for t in data["trajectories"]] == [1, 2, 3]
    for got, want in zip(data["trajectories"], expected, strict=True):
        assert waypoint_rows(got["waypoints"]) == trajectory_rows(want.trajectory)
        assert got["score"] == pytest.approx(want.score)
        assert got["source"]["uuid"] == want.source
        assert got["source"]["source"] == "crowd" and got["source"]["demonstration_id"] >= 1
        assert got["source"]["object"].startswith("obj")
    status = robot_client.get(f"{PREDICT}/status").json()
    assert status["status"] == "serving" and status["version"] == version.id


def test_each_trajectory_says_how_sure_the_model_is_and_how_far_its_source_part_is(
    robot_client: TestClient,
    key: dict[str, str],
    served: tuple[models.ModelVersion, TransferModel],
    task: Any,
) -> None:
    _refresh(robot_client)
    own = {d.uuid for d in task.crowd}  # this part's own demonstrations are in the pool
    points = _cloud(task.part.points)
    data = robot_client.post(PREDICT, json=_body(points, task.instruction, k=5), headers=key)
    assert data.status_code == 200, data.text
    ranked = data.json()["trajectories"]
    distances = {t["source"]["uuid"]: t["source_part_distance_m"] for t in ranked}
    assert own & distances.keys(), "the part's own demonstrations rank among its best five"
    for uuid, distance in distances.items():
        if uuid in own:
            assert distance < 1e-4  # the same part: the same cloud (as float32)
        else:
            assert distance > 0
    # agreement: the share of the other four of the best five from the same task.
    same = [t["source"]["uuid"] in own for t in ranked]
    for t, mine in zip(ranked, same, strict=True):
        if mine:
            assert t["agreement"] == pytest.approx((sum(same) - 1) / 4)
        assert 0 <= t["agreement"] <= 1
    # A part 20 cm away from every source part is far from all of them.
    moved = PointCloud.make(points.xyz + [0.2, 0.0, 0.0], points.rgb)
    far = robot_client.post(PREDICT, json=_body(moved, task.instruction, k=5), headers=key)
    assert min(t["source_part_distance_m"] for t in far.json()["trajectories"]) > 0.1


def test_world_frame_prediction_comes_back_in_the_world(
    robot_client: TestClient,
    key: dict[str, str],
    served: tuple[models.ModelVersion, TransferModel],
    task: Any,
) -> None:
    _, model = served
    _refresh(robot_client)
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    world = PointCloud.make(task.part.points.xyz @ turn.T + [0.4, 1.2, 0.8], task.part.points.rgb)
    body = _body(world, task.instruction, frame="world", k=2, viewpoint=[0.0, 0.0, 1.5])
    response = robot_client.post(PREDICT, json=body, headers=key)
    assert response.status_code == 200, response.text
    data = response.json()
    frame = part_frame_from_points(world.xyz, viewpoint=(0.0, 0.0, 1.5))
    assert data["frame"] == "world"
    assert np.allclose(data["part_frame"]["origin"], frame.origin)
    assert np.allclose(data["part_frame"]["rotation"], frame.rotation)
    local = PointCloud.make(frame.points_to_part(world.xyz), world.rgb)
    expected = model.rank(local, task.instruction, k=2)
    for got, want in zip(data["trajectories"], expected, strict=True):
        in_world = frame.trajectory_to_world(want.trajectory)
        assert np.allclose(waypoint_rows(got["waypoints"]), trajectory_rows(in_world))
    # Its first waypoint lies where the part frame puts the part-frame one.
    first = expected[0].trajectory
    assert np.allclose(
        data["trajectories"][0]["waypoints"][0]["translation"],
        frame.points_to_world(first.translations[:1])[0],
    )
    assert np.allclose(
        np.abs(data["trajectories"][0]["waypoints"][0]["rotation"]),
        np.abs(from_matrix(frame.matrix @ to_matrix(first.rotations[0]))),
    )


def test_ply_upload_and_batch_answer_as_the_json_route(
    robot_client: TestClient,
    key: dict[str, str],
    serving: models.ModelVersion,
    synth_dataset: Dataset,
) -> None:
    _refresh(robot_client)
    first, second = synth_dataset.tasks()[:2]
    a, b = _cloud(first.part.points), _cloud(second.part.points)
    single = robot_client.post(PREDICT, json=_body(a, first.instruction, k=2), headers=key).json()
    binary = robot_client.post(
        f"{PREDICT}/ply", headers=key, **_ply_form(a, first.instruction, k=2)
    )
    assert binary.status_code == 200, binary.text
    assert binary.json() == single
    ascii_ply = "ply\nformat ascii 1.0\nelement vertex {}\nproperty double x\nproperty double y\n"
    ascii_ply += "property double z\nend_header\n"
    text = ascii_ply.format(len(a)) + "\n".join(" ".join(map(repr, p)) for p in a.xyz.tolist())
    files = {"cloud": ("part.ply", text.encode(), "text/plain")}
    plain = robot_client.post(
        f"{PREDICT}/ply",
        headers=key,
        files=files,
        data={"instruction": first.instruction, "k": "2"},
    )
    without_colours = robot_client.post(
        PREDICT, json=_body(PointCloud.make(a.xyz), first.instruction, k=2), headers=key
    )
    assert plain.status_code == 200 and plain.json() == without_colours.json()
    batch = robot_client.post(
        f"{PREDICT}/batch",
        json={"queries": [_body(a, first.instruction, k=2), _body(b, second.instruction)]},
        headers=key,
    )
    assert batch.status_code == 200, batch.text
    data = batch.json()
    assert data["count"] == 2 and data["model_version"] == serving.id
    assert data["data"][0] == single
    assert len(data["data"][1]["trajectories"]) == 1


BAD_JSON: list[tuple[str, Any, str, list[Any]]] = [
    # (case, body changes, message fragment, loc)
    ("empty cloud", {"points": []}, "no points", ["body", "points"]),
    (
        "too many points",
        {"points": [[0.0, 0.0, 0.0]] * 5001},
        "5001 points; at most 5000",
        ["body", "points"],
    ),
    ("unknown frame", {"frame": "robot"}, "'part' or 'world'", ["body", "frame"]),
    ("k zero", {"k": 0}, "k must be 1..5, got 0", ["body", "k"]),
    ("k too large", {"k": 6}, "k must be 1..5, got 6", ["body", "k"]),
    ("instruction empty", {"instruction": ""}, "the instruction is empty", ["body", "instruction"]),
    (
        "instruction blank",
        {"instruction": "  \t"},
        "the instruction is empty",
        ["body", "instruction"],
    ),
    ("instruction too long", {"instruction": "push " * 30}, "at most 120", ["body", "instruction"]),
    (
        "point of 2",
        {"points": [[0.0, 0.0]]},
        "[x, y, z] or [x, y, z, r, g, b]",
        ["body", "points", 0],
    ),
    (
        "mixed widths",
        {"points": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1, 2, 3]]},
        "all of one width",
        ["body", "points", 1],
    ),
    (
        "colour out of range",
        {"points": [[0.0, 0.0, 0.0, 300, 0, 0]]},
        "0..255",
        ["body", "points", 0],
    ),
    ("not numbers", {"points": [["a", 0.0, 0.0]]}, "must be numbers", ["body", "points", 0]),
    ("strings of numbers", {"points": [["1", 0.0, 0.0]]}, "must be numbers", ["body", "points", 0]),
    ("booleans", {"points": [[0.0, True, 0.0]]}, "must be numbers", ["body", "points", 0]),
    ("nulls", {"points": [[0.0, 0.0, None]]}, "must be numbers", ["body", "points", 0]),
    (
        "integer beyond a float",
        {"points": [[0.0, 0.0, 0.0], [0, 10**400, 0]]},
        "finite",
        ["body", "points", 1],
    ),
    ("not rows", {"points": [0.0, 0.0, 0.0]}, "all of one width", ["body", "points", 0]),
    ("unknown field", {"colour": "red"}, "Extra inputs are not permitted", ["body", "colour"]),
    ("viewpoint of 2", {"viewpoint": [0.0, 1.0]}, "at least 3", ["body", "viewpoint"]),
]


@pytest.mark.parametrize(
    ("case", "changes", "message", "loc"), BAD_JSON, ids=[c[0] for c in BAD_JSON]
)
def test_bad_json_queries_get_a_422_naming_the_problem(
    case: str,
    changes: dict[str, Any],
    message: str,
    loc: list[Any],
    robot_client: TestClient,
    key: dict[str, str],
    serving: models.ModelVersion,
) -> None:
    _refresh(robot_client)
    body = {"points": [[0.01, 0.0, 0.02]] * 10, "instruction": "push the lever", **changes}
    response = robot_client.post(PREDICT, json=body, headers=key)
    assert response.status_code == 422, response.text
    errors = response.json()["detail"]
    assert any(message in e["msg"] and e["loc"] == loc for e in errors), errors


def test_nan_and_infinite_coordinates_are_refused(
    robot_client: TestClient, key: dict[str, str], serving: models.ModelVersion
) -> None:
    for value in ("NaN", "Infinity", "-Infinity"):
        text = f'{{"points": [[0, 0, 0], [{value}, 0, 0]], "instruction": "push"}}'
        response = robot_client.post(
            PREDICT, content=text, headers={**key, "Content-Type": "application/json"}
        )
        assert response.status_code == 422, response.text
        (error,) = response.json()["detail"]
        assert error["loc"] == ["body", "points", 1] and "finite" in error["msg"]


def test_a_body_that_is_not_json_gets_a_422_naming_where(
    robot_client: TestClient, key: dict[str, str], serving: models.ModelVersion
) -> None:
    text = '{"points": [[0, 0, 0], [1, 0, 0]], "instruction": "push"'  # no closing brace
    response = robot_client.post(
        PREDICT, content=text, headers={**key, "Content-Type": "application/json"}
    )
    assert response.status_code == 422, response.text
    (error,) = response.json()["detail"]
    assert error["loc"] == ["body", len(text)] and error["msg"] == "JSON decode error"


def test_bad_batches_are_refused_with_the_query_named(
    robot_client: TestClient, key: dict[str, str], serving: models.ModelVersion
) -> None:
    good = {"points": [[0.01, 0.0, 0.02]] * 10, "instruction": "push the lever"}
    url = f"{PREDICT}/batch"
    empty = robot_client.post(url, json={"queries": []}, headers=key)
    assert empty.status_code == 422 and empty.json()["detail"][0]["loc"] == ["body", "queries"]
    many = robot_client.post(url, json={"queries": [good] * 4}, headers=key)
    assert many.status_code == 422 and "4 queries; at most 3" in many.text
    bad = robot_client.post(
        url, json={"queries": [good, {**good, "instruction": " "}]}, headers=key
    )
    assert bad.status_code == 422
    assert bad.json()["detail"][0]["loc"] == ["body", "queries", 1, "instruction"]


def _ply_header(n: int, *properties: str, fmt: str = "binary_little_endian") -> bytes:
    lines = ["ply", f"format {fmt} 1.0", f"element vertex {n}"]
    lines += [f"property {p}" for p in properties] + ["end_header", ""]
    return "\n".join(lines).encode()


XYZ = ("float x", "float y", "float z")
BAD_PLY = [
    ("not a PLY", b"hello world", "not a PLY file"),
    ("no end_header", b"ply\nformat ascii 1.0\nelement vertex 1\n", "not a PLY file"),
    ("no format", b"ply\nelement vertex 1\nproperty float x\nend_header\n", "has no 'format"),
    ("unknown type", _ply_header(1, "quad x"), "header line 4"),
    ("no z", _ply_header(1, "float x", "float y") + bytes(8), "no z property"),
    ("no vertex", _ply_header(0, *XYZ), "no vertex"),
    ("too many", _ply_header(5001, *XYZ) + bytes(5001 * 12), "5001 vertices; at most 5000"),
    ("truncated", _ply_header(10, *XYZ) + bytes(50), "truncated: 10 vertices need 120 bytes"),
    ("ascii text", _ply_header(1, *XYZ, fmt="ascii") + b"1 2 x\n", "not a number"),
    ("ascii short", _ply_header(2, *XYZ, fmt="ascii") + b"1 2 3\n", "truncated"),
    (
        "NaN vertex",
        _ply_header(1, *XYZ) + np.array([np.nan, 0, 0], dtype="<f4").tobytes(),
        "finite",
    ),
    (
        "faces first",
        b"ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int v\nend_header\n",
        "list properties",
    ),
]


@pytest.mark.parametrize(("case", "data", "message"), BAD_PLY, ids=[c[0] for c in BAD_PLY])
def test_bad_ply_uploads_get_a_422_naming_the_problem(
    case: str,
    data: bytes,
    message: str,
    robot_client: TestClient,
    key: dict[str, str],
    serving: models.ModelVersion,
) -> None:
    response = robot_client.post(
        f"{PREDICT}/ply",
        headers=key,
        files={"cloud": ("part.ply", data, "application/octet-stream")},
        data={"instruction": "push the lever"},
    )
    assert response.status_code == 422, response.text
    assert message in response.text


def test_ply_upload_without_instruction_or_file_is_refused(
    robot_client: TestClient, key: dict[str, str]
) -> None:
    points = PointCloud.make(np.zeros((3, 3)))
    form = _ply_form(points, "push")
    no_text = robot_client.post(f"{PREDICT}/ply", headers=key, files=form["files"])
    assert no_text.status_code == 422 and no_text.json()["detail"][0]["loc"] == [
        "body",
        "instruction",
    ]
    no_file = robot_client.post(f"{PREDICT}/ply", headers=key, data={"instruction": "push"})
    assert no_file.status_code == 422 and no_file.json()["detail"][0]["loc"] == ["body", "cloud"]


def test_each_key_has_its_own_rate_limit(
    robot_client: TestClient, db: Session, key: dict[str, str], serving: models.ModelVersion
) -> None:
    _refresh(robot_client)
    body = {"points": [[0.01, 0.0, 0.02]] * 10, "instruction": "push the lever"}
    statuses = [robot_client.post(PREDICT, json=body, headers=key).status_code for _ in range(31)]
    assert statuses[:30] == [200] * 30 and statuses[30] == 429
    limited = robot_client.post(PREDICT, json=body, headers=key)
    assert limited.status_code == 429 and int(limited.headers["Retry-After"]) >= 1
    assert "(predictions per API key): at most 30/minute" in limited.text
    _, other = create_api_key(db=db, name="arm-2", admin=None)
    assert robot_client.post(PREDICT, json=body, headers={"X-API-Key": other}).status_code == 200


def test_a_promoted_version_is_swapped_in_and_a_rollback_swaps_back(
    robot_client: TestClient,
    db: Session,
    blobs: BlobStore,
    key: dict[str, str],
    served: tuple[models.ModelVersion, TransferModel],
    synth_dataset: Dataset,
    task: Any,
) -> None:
    first, _ = served
    _refresh(robot_client)
    body = _body(_cloud(task.part.points), task.instruction)
    assert robot_client.post(PREDICT, json=body, headers=key).json()["model_version"] == first.id
    chance = create("chance").fit(synth_dataset)
    second = registry.add_candidate(
        db=db, blobs=blobs, model=chance, training=first.training, job_id=None, parent_id=first.id
    )
    registry.promote(db=db, version_id=second.id)
    # Until this process looks again, it answers with the version it holds.
    assert robot_client.post(PREDICT, json=body, headers=key).json()["model_version"] == first.id
    _refresh(robot_client)
    swapped = robot_client.post(PREDICT, json=body, headers=key).json()
    assert swapped["model_version"] == second.id and swapped["model"] == "chance"
    held = robot_client.app.state.serving.current  # type: ignore[attr-defined]
    registry.rollback(db=db, admin=None)
    _refresh(robot_client)
    back = robot_client.app.state.serving.current  # type: ignore[attr-defined]
    assert back.version == first.id and back is not held
    assert robot_client.post(PREDICT, json=body, headers=key).json()["model_version"] == first.id


def test_a_version_that_cannot_be_loaded_never_serves_here(
    robot_client: TestClient,
    db: Session,
    blobs: BlobStore,
    key: dict[str, str],
    serving: models.ModelVersion,
    task: Any,
) -> None:
    _refresh(robot_client)
    broken = models.ModelVersion(
        model_name="ours", status="candidate", artifact_hash=blobs.put(b"not a zip")
    )
    db.add(broken)
    db.commit()
    registry.promote(db=db, version_id=broken.id)
    with pytest.raises(registry.ArtifactError):
        _refresh(robot_client)
    body = _body(_cloud(task.part.points), task.instruction)
    answer = robot_client.post(PREDICT, json=body, headers=key)
    assert answer.status_code == 200 and answer.json()["model_version"] == serving.id
    status = robot_client.get(f"{PREDICT}/status").json()
    assert status["status"] == "serving" and status["version"] == serving.id
    assert json.dumps(status)  # plain JSON


def test_the_app_closes_its_pooled_connections_at_shutdown(robot_settings: Settings) -> None:
    app = create_app(robot_settings)
    with TestClient(app) as client:
        assert client.get(f"{PREDICT}/status").status_code == 200
        assert app.state.engine.pool.checkedin() >= 1  # the request's, back in the pool
    assert app.state.engine.pool.checkedin() == 0
