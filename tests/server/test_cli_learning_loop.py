"""The learning loop's commands: ``robobarista worker --once``, ``api-key``, and
``robobarista predict --server`` against the app under uvicorn in this process."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
import uvicorn
from sqlalchemy.orm import Session

from robobarista_core.cli import main as robobarista
from robobarista_core.dataset.format import format_point_cloud
from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning import TransferModel
from robobarista_core.part_frame import part_frame_from_points
from robobarista_core.trajectory_format import format_trajectory, parse_trajectory
from server import models
from server.config import Settings
from server.harness import free_port
from server.main import create_app
from server.services.api_keys import create_api_key
from server.services.jobs import get_job
from server.services.retraining import enqueue_retrain
from tests.server.conftest import SECRET


@pytest.fixture
def env(settings: Settings, monkeypatch: pytest.MonkeyPatch) -> Settings:
    """The test database's settings as the environment the commands read."""
    for name, value in {
        "ROBOBARISTA_ENVIRONMENT": "test",
        "ROBOBARISTA_SECRET_KEY": SECRET,
        "ROBOBARISTA_DATA_DIR": str(settings.data_dir),
        "ROBOBARISTA_DATABASE_URL": settings.sqlalchemy_url,
        "ROBOBARISTA_BLOB_DIR": str(settings.blob_path),
        "ROBOBARISTA_RETRAIN_MODEL": "similarity-weights",
        "ROBOBARISTA_RETRAIN_PRESET": "quick",
    }.items():
        monkeypatch.setenv(name, value)
    return Settings()


def test_worker_once_runs_the_waiting_jobs_then_exits(
    env: Settings, db: Session, capsys: pytest.CaptureFixture[str]
) -> None:
    job = enqueue_retrain(db=db, settings=env, trigger="test").job
    threads = torch.get_num_threads()
    try:
        assert robobarista(["worker", "--once", "--name", "cli-worker"]) == 0
    finally:
        torch.set_num_threads(threads)
    done = get_job(db=db, job_id=job.id)
    assert done.status == "succeeded" and done.claimed_by == "cli-worker"
    err = capsys.readouterr().err
    assert "worker cli-worker: claimed job 1 (retrain, attempt 1)" in err
    assert "worker cli-worker: stopped" in err


def test_api_key_commands_create_list_and_revoke(
    env: Settings, db: Session, capsys: pytest.CaptureFixture[str]
) -> None:
    assert robobarista(["api-key", "create", "arm-7"]) == 0
    out, err = capsys.readouterr()
    key = out.strip()
    assert key.startswith("rbk_") and "shown only this once" in err
    assert robobarista(["api-key", "list"]) == 0
    listed = capsys.readouterr().out
    assert '"name": "arm-7"' in listed and key not in listed and key[:10] in listed
    assert robobarista(["api-key", "revoke", "1"]) == 0
    assert robobarista(["api-key", "revoke", "1"]) == 2
    assert "already revoked" in capsys.readouterr().err
    row = db.get(models.ApiKey, 1)
    assert row is not None and row.revoked_at is not None


@pytest.fixture
def server_url(settings: Settings, serving: models.ModelVersion) -> Iterator[str]:
    """The app under uvicorn on 127.0.0.1 (a thread of this process), a model serving."""
    app = create_app(settings)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started or app.state.serving.current is None:
        assert time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    thread.join(timeout=30)
    app.state.engine.dispose()


def _remote(url: str, key: str, cloud: Path, instruction: str, *more: str) -> list[str]:
    return [
        "predict",
        "--server",
        url,
        "--api-key",
        key,
        "--point-cloud",
        str(cloud),
        "--instruction",
        instruction,
        *more,
    ]


def test_predict_server_prints_the_served_models_trajectory(
    server_url: str,
    db: Session,
    served: tuple[models.ModelVersion, TransferModel],
    synth_dataset: Dataset,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, model = served
    _, key = create_api_key(db=db, name="cli", admin=None)
    task = synth_dataset.tasks()[2]
    cloud = tmp_path / "part.txt"
    cloud.write_text(format_point_cloud(task.part.points))
    assert robobarista(_remote(server_url, key, cloud, task.instruction)) == 0
    out, err = capsys.readouterr()
    points = PointCloud.make(np.loadtxt(cloud, delimiter=",")[:, :3], task.part.points.rgb)
    assert out == format_trajectory(model.predict(points, task.instruction))
    assert "model version 1 (similarity-weights)" in err
    # World frame: the server computes the part frame and answers in the world.
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    world = task.part.points.xyz @ turn.T + [0.2, 1.0, 0.7]
    cloud.write_text("\n".join(",".join(f"{v:.6f}" for v in p) for p in world) + "\n")
    assert robobarista([*_remote(server_url, key, cloud, task.instruction), "--world-frame"]) == 0
    in_world = parse_trajectory(capsys.readouterr().out)
    xyz = np.loadtxt(cloud, delimiter=",")
    frame = part_frame_from_points(xyz)
    expected = model.predict(PointCloud.make(frame.points_to_part(xyz)), task.instruction)
    assert frame.trajectory_to_part(in_world).allclose(expected, atol=1e-6)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"key": "rbk_wrong"}, "the server answered 401"),
        ({"url": "http://127.0.0.1:9"}, "cannot reach http://127.0.0.1:9"),
        ({"instruction": " "}, "the instruction is empty"),
        ({"model_dir": "some/folder"}, "not both"),
        ({"key": ""}, "--server needs --api-key"),
    ],
)
def test_predict_server_errors_exit_2_with_the_reason(
    change: dict[str, Any],
    message: str,
    server_url: str,
    synth_dataset: Dataset,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("ROBOBARISTA_API_KEY", raising=False)
    cloud = tmp_path / "part.txt"
    cloud.write_text(format_point_cloud(synth_dataset.tasks()[0].part.points))
    args = _remote(
        change.get("url", server_url),
        change.get("key", "rbk_x"),
        cloud,
        change.get("instruction", "push"),
    )
    if "model_dir" in change:
        args.insert(1, change["model_dir"])
    assert robobarista(args) == 2
    assert message in capsys.readouterr().err
