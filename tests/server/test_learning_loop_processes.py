"""The learning loop with real processes: ``robobarista serve`` and ``robobarista worker``s
on PostgreSQL and on SQLite, driven over HTTP as an owner, crowd workers and robots do.

- end to end: RETRAIN_EVERY crowd submissions enqueue one retrain job; a worker trains,
  evaluates and promotes; /predict answers with the new version, whose top-1 trajectory
  for a part the model never saw is what robobarista_core predicts with its artefact;
- kill -9 of the worker mid-training: the other worker takes the job when its lease
  expires and finishes it, while a robot predicting all along sees no error; SIGTERM
  makes a worker give its job back to the queue and exit;
- hot swap under load: 20 robots predicting while versions are promoted: no failed
  request, and each robot sees the versions in the order they were promoted;
- the guard (its default tolerances) refuses a model trained on random trajectories;
- ``serve --demo --worker`` (the start command) trains and serves a first model;
- the admin dashboard's ``scene.segment`` job: a scan uploaded through the admin API is
  segmented by the worker, its progress rising on the job row, its supervoxels readable.

Small data and short leases keep this quick: the 8-object test set, similarity + weights
as the retrained model (ours where training must last), leases of 3 s. The guard's
tolerances are wide here, except in its own test: on 8 objects one test task moves a
fold's accuracy by 33 points (its decisions: test_retraining.py).
"""

from __future__ import annotations

import functools
import io
import itertools
import json
import signal
import threading
import time
import uuid
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx2 as httpx
import pytest
import sqlalchemy as sa
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import write_dataset
from robobarista_core.learning import load
from robobarista_core.pointcloud_io import CloudFormat
from robobarista_core.synth import SynthConfig, generate
from server.harness import LocalPlatform
from server.services.trajectories import trajectory_rows
from tests.server.conftest import EmptyDatabases
from tests.server.helpers import (
    good_waypoints,
    replace_crowd_with_random_trajectories,
    waypoint_rows,
)
from tests.server.scans import full_frame, scan_bytes, valid

API = "/api/v1"
PASSWORD = "owner-password-for-tests"
RETRAIN_EVERY = 4
SETTINGS = {
    "ROBOBARISTA_FIRST_ADMIN_PASSWORD": PASSWORD,
    "ROBOBARISTA_RETRAIN_EVERY": str(RETRAIN_EVERY),
    "ROBOBARISTA_RETRAIN_MODEL": "similarity-weights",
    "ROBOBARISTA_RETRAIN_PRESET": "quick",
    "ROBOBARISTA_PROMOTION_TOLERANCE": "100",
    "ROBOBARISTA_PROMOTION_DTW_TOLERANCE": "100",
    "ROBOBARISTA_JOB_LEASE_S": "3",
    "ROBOBARISTA_JOB_HEARTBEAT_S": "0.5",
    "ROBOBARISTA_WORKER_POLL_S": "0.2",
    "ROBOBARISTA_MODEL_POLL_S": "0.5",
    # Robots predict as fast as they can here: no rate limits.
    "ROBOBARISTA_RATE_LIMIT_PER_MINUTE": "0",
    "ROBOBARISTA_PREDICT_LIMITS_PER_KEY": "",
}
#: A retrain that lasts a few seconds, with epochs (to be killed in the middle of).
SLOW_OURS = {
    "kind": "retrain",
    "model": "ours",
    "preset": "quick",
    "config": {
        "min_positives_per_epoch": 1000,
        "epochs": 10,
        "patience": 10,
        "pretrain": {"epochs": 0},
    },
}


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("loop") / "dataset"
    write_dataset(generate(SynthConfig(objects=8, seed=1)), folder)
    return folder


@pytest.fixture
def database(backend: str, databases: EmptyDatabases) -> Iterator[str | None]:
    """An empty PostgreSQL database, or None: SQLite in the platform's data folder."""
    if backend == "sqlite":
        yield None
        return
    url = databases.new()
    yield url
    databases.drop(url)


@pytest.fixture
def platform_for(
    dataset_dir: Path, database: str | None, tmp_path: Path
) -> Iterator[Callable[..., Owner]]:
    """Start the platform with workers of these names (and more settings); its owner."""
    started: list[Owner] = []

    def start(*workers: str, **settings: str) -> Owner:
        platform = LocalPlatform(
            dataset=dataset_dir,
            settings={**SETTINGS, **settings},
            data_dir=tmp_path / "data",
            database_url=database,
            workers=workers,
        )
        platform.__enter__()
        try:
            started.append(Owner(platform))
        except BaseException:
            platform.__exit__(None, None, None)
            raise
        return started[-1]

    yield start
    for owner in started:
        owner.close()
        owner.platform.__exit__(None, None, None)


class Owner:
    """The owner's admin API."""

    def __init__(self, platform: LocalPlatform) -> None:
        self.platform = platform
        self.http = httpx.Client(base_url=platform.base_url + API, timeout=30)
        token = self.http.post("/admin/login", json={"username": "admin", "password": PASSWORD})
        assert token.status_code == 200, token.text
        self.http.headers["Authorization"] = f"Bearer {token.json()['access_token']}"

    def enqueue(self, body: dict[str, Any] | None = None) -> int:
        response = self.http.post("/admin/jobs", json=body or {"kind": "retrain"})
        assert response.status_code == 201, response.text
        return int(response.json()["id"])

    def job(self, job_id: int) -> dict[str, Any]:
        return dict(self.http.get(f"/admin/jobs/{job_id}").json())

    def jobs(self, kind: str = "retrain") -> list[dict[str, Any]]:
        return list(self.http.get("/admin/jobs", params={"kind": kind}).json()["data"])

    def finished(self, job_id: int, timeout: float = 240) -> dict[str, Any]:
        job = _wait(lambda: self._done(job_id), timeout, f"job {job_id} to finish")
        assert job["status"] == "succeeded", (job, self.logs())
        return job

    def _done(self, job_id: int) -> dict[str, Any] | None:
        job = self.job(job_id)
        return job if job["status"] in ("succeeded", "failed", "cancelled") else None

    def version(self, version_id: int) -> dict[str, Any]:
        return dict(self.http.get(f"/admin/models/{version_id}").json())

    def api_key(self) -> str:
        response = self.http.post("/admin/api-keys", json={"name": f"arm-{uuid.uuid4().hex[:6]}"})
        assert response.status_code == 201, response.text
        return str(response.json()["key"])

    def close(self) -> None:
        self.http.close()

    def logs(self) -> str:
        names = list(self.platform.worker_names)
        return "\n".join(self.platform.worker_log(n)[-3000:] for n in names)


def _wait(probe: Callable[[], Any], timeout: float, what: str) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = probe()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


class Robot(threading.Thread):
    """Asks /predict for one part over and over; records every answer."""

    def __init__(self, base_url: str, key: str, body: dict[str, Any]) -> None:
        super().__init__(daemon=True)
        self.http = httpx.Client(base_url=base_url + API, timeout=30, headers={"X-API-Key": key})
        self.body = body
        self.answers: list[tuple[int, int | None]] = []
        self.failures: list[str] = []
        self.done = threading.Event()

    def run(self) -> None:
        while not self.done.is_set():
            try:
                response = self.http.post("/predict", json=self.body)
            except httpx.HTTPError as error:
                self.failures.append(f"{type(error).__name__}: {error}")
                continue
            version = response.json().get("model_version") if response.status_code == 200 else None
            self.answers.append((response.status_code, version))
            if response.status_code != 200:
                self.failures.append(f"{response.status_code}: {response.text[:200]}")

    def versions(self) -> list[int | None]:
        """The versions seen, in order, each once."""
        out: list[int | None] = []
        for _, version in self.answers:
            if not out or out[-1] != version:
                out.append(version)
        return out

    def stop(self) -> None:
        self.done.set()
        self.join(timeout=60)
        self.http.close()


def _predict(platform: LocalPlatform, key: str, body: dict[str, Any]) -> dict[str, Any]:
    response = httpx.post(
        platform.base_url + API + "/predict", json=body, headers={"X-API-Key": key}, timeout=30
    )
    assert response.status_code == 200, response.text
    return dict(response.json())


def _serving(platform: LocalPlatform, key: str, body: dict[str, Any], version: int) -> None:
    """Wait until the server predicts with ``version``."""

    def probe() -> bool:
        response = httpx.post(
            platform.base_url + API + "/predict", json=body, headers={"X-API-Key": key}
        )
        return response.status_code == 200 and response.json()["model_version"] == version

    _wait(probe, 30, f"version {version} to serve")


@functools.cache
def _held_out_task() -> Any:
    """A (part, instruction) of an object that is not in the database."""
    return generate(SynthConfig(objects=5, seed=42)).tasks()[0]


def _first_model(owner: Owner) -> tuple[str, dict[str, Any]]:
    """Train and serve version 1; a robot's key and a query for a part no one trained on."""
    job = owner.finished(owner.enqueue())
    assert job["result"]["version"] == 1 and job["result"]["promoted"]
    task = _held_out_task()
    body = {"points": task.part.points.xyz.tolist(), "instruction": task.instruction, "k": 3}
    key = owner.api_key()
    _serving(owner.platform, key, body, 1)
    return key, body


def _crowd_submits(platform: LocalPlatform, owner: Owner, count: int) -> None:
    """A crowd worker's session: the tutorial, then ``count`` tasks; the submission that
    reaches RETRAIN_EVERY new demonstrations enqueues one retrain job, no other does."""
    with httpx.Client(base_url=platform.base_url + API, timeout=30) as crowd:
        _submit_session(crowd, platform, owner, count)


def _enter(crowd: httpx.Client, platform: LocalPlatform) -> list[dict[str, Any]]:
    """A new crowd worker's session, as a client without cookies (the bearer token, as
    the API's scripts do): its assignments, the tutorial first."""
    entry = crowd.post(
        "/sessions",
        params={"bearer": "true"},
        json={"marketplace": "invite", "invite": platform.invite("s")},
    )
    assert entry.status_code == 200, entry.text
    crowd.headers["Authorization"] = f"Bearer {entry.json()['token']}"
    return list(entry.json()["session"]["assignments"])


def _submit_session(crowd: httpx.Client, platform: LocalPlatform, owner: Owner, count: int) -> None:
    tutorial, *tasks = _enter(crowd, platform)
    before = len(owner.jobs())
    for k, assignment in enumerate([tutorial, *tasks[:count]]):
        body = {
            "idempotency_key": uuid.uuid4().hex,
            "waypoints": good_waypoints(),
            "stats": {"duration_s": 30.0, "edit_count": 4},
        }
        response = crowd.post(f"/assignments/{assignment['id']}/demonstration", json=body)
        assert response.status_code == 201, response.text
        expected = before + (1 if k >= RETRAIN_EVERY else 0)  # k = 0 is the tutorial
        assert len(owner.jobs()) == expected, (k, owner.jobs())


@pytest.mark.parametrize("backend", ["postgresql", "sqlite"], indirect=True)
def test_end_to_end_submissions_retrain_evaluate_promote_and_predict(
    backend: str, platform_for: Callable[..., Owner], tmp_path: Path
) -> None:
    workers = ("w1", "w2") if backend == "postgresql" else ("w1",)
    owner = platform_for(*workers)
    platform = owner.platform
    key, body = _first_model(owner)
    _crowd_submits(platform, owner, RETRAIN_EVERY + 1)
    newest = owner.jobs()[0]
    assert newest["payload"]["trigger"] == f"{RETRAIN_EVERY} new accepted demonstrations"
    job = owner.finished(newest["id"])
    assert job["claimed_by"] in workers and job["result"]["version"] == 2
    version = owner.version(2)
    assert version["status"] == "serving" and version["decision"] == "promoted"
    assert version["parent_id"] == 1 and version["previous_id"] == 1
    assert version["evaluation"]["candidate"]["version"] == 2
    assert version["evaluation"]["serving"]["version"] == 1
    # The 83 imported and those submitted before the worker read the data.
    assert version["training"]["crowd_demonstrations"] in (83 + RETRAIN_EVERY, 84 + RETRAIN_EVERY)
    assert set(version["plots"]) == {"accuracy_curves.png", "fold_accuracy.png"}
    _serving(platform, key, body, 2)
    answer = _predict(platform, key, body)
    # The same artefact, loaded by the core, predicts the same top-1 trajectory.
    artefact = owner.http.get(version["artifact_url"].removeprefix(API))
    with zipfile.ZipFile(io.BytesIO(artefact.content)) as archive:
        archive.extractall(tmp_path / "v2")
    task = _held_out_task()
    expected = load(tmp_path / "v2").predict(task.part.points, task.instruction)
    assert waypoint_rows(answer["trajectories"][0]["waypoints"]) == trajectory_rows(expected)


@pytest.mark.parametrize("backend", ["postgresql"], indirect=True)
def test_a_killed_workers_job_is_finished_by_the_other_and_a_stopped_one_released(
    backend: str, platform_for: Callable[..., Owner]
) -> None:
    # A longer lease than the others': the attempts are counted exactly, and on the busy
    # shared machine (load 16 on 2 cores) the survivor's heartbeat once came 3 s late.
    owner = platform_for("w1", "w2", ROBOBARISTA_JOB_LEASE_S="8")
    platform = owner.platform
    key, body = _first_model(owner)
    robot = Robot(platform.base_url, key, body)
    robot.start()
    try:
        job_id = owner.enqueue(SLOW_OURS)
        training = _wait(
            lambda: (job := owner.job(job_id))["progress"].get("epoch") and job,
            120,
            "the retrain job to be training",
        )
        assert training["status"] == "running" and training["progress"]["phase"] == "training"
        killed = training["claimed_by"]
        assert platform.signal_worker(killed, signal.SIGKILL) == -signal.SIGKILL
        assert owner.version(2).get("detail") == "no model version 2"  # killed before storing
        job = owner.finished(job_id)
        other = next(name for name in ("w1", "w2") if name != killed)
        assert job["claimed_by"] == other and job["attempts"] == 2
        assert job["result"]["version"] == 2
        versions = owner.http.get("/admin/models").json()["data"]
        assert [v["job_id"] for v in versions].count(job_id) == 1
        # SIGTERM: the worker gives the running job back to the queue and exits (another
        # worker takes a released job: test_worker.py).
        job_id = owner.enqueue(SLOW_OURS)
        _wait(lambda: owner.job(job_id)["progress"].get("epoch"), 120, "the next job to train")
        assert platform.signal_worker(other, signal.SIGTERM) == 0
        released = owner.job(job_id)
        assert released["status"] == "queued" and released["attempts"] == 0
        assert f"released by {other}" in released["progress"]["message"]
        assert "SIGTERM: releasing the current job" in platform.worker_log(other)
    finally:
        robot.stop()
    assert not robot.failures, robot.failures[:5]
    assert len(robot.answers) > 20 and robot.versions()[0] == 1


@pytest.mark.parametrize("backend", ["sqlite"], indirect=True)
def test_hot_swap_under_load_fails_no_request(
    backend: str, platform_for: Callable[..., Owner]
) -> None:
    owner = platform_for("w1")
    platform = owner.platform
    _, body = _first_model(owner)
    robots = [Robot(platform.base_url, owner.api_key(), body) for _ in range(20)]
    for robot in robots:
        robot.start()
    try:
        time.sleep(1)
        owner.finished(owner.enqueue())  # the worker promotes version 2
        _wait(lambda: all(2 in r.versions() for r in robots), 30, "every robot to see v2")
        time.sleep(0.5)
        back = owner.http.post("/admin/models/rollback")  # an owner's promotion of v1
        assert back.status_code == 200, back.text
        _wait(lambda: all(r.versions()[-1] == 1 for r in robots), 30, "every robot to see v1")
        time.sleep(0.5)
    finally:
        for robot in robots:
            robot.stop()
    failures = [f for r in robots for f in r.failures]
    assert not failures, failures[:5]
    for robot in robots:
        assert robot.versions() == [1, 2, 1], robot.versions()
    assert sum(len(r.answers) for r in robots) > 200


@pytest.mark.parametrize("backend", ["sqlite"], indirect=True)
def test_serve_with_a_worker_trains_and_serves_a_first_model(
    backend: str, dataset_dir: Path, tmp_path: Path
) -> None:
    """What ./scripts/start runs: ``serve --demo --worker`` trains a first model."""
    platform = LocalPlatform(
        dataset=dataset_dir,
        settings=SETTINGS,
        data_dir=tmp_path / "data",
        serve_args=("--demo", "--worker"),
    )
    with platform:
        lines = platform.log_tail(60)
        assert "model: retrain job 1 (queued) trains 'similarity-weights'" in lines
        assert f"model status: {platform.base_url}/api/v1/predict/status" in lines
        key = lines.split("robot API key 'demo-robot': ")[1].split()[0]
        pid = int(lines.split("a worker runs beside the server (pid ")[1].split(")")[0])

        def serving() -> bool:
            status = httpx.get(f"{platform.base_url}{API}/predict/status").json()
            return bool(
                status["status"] == "serving" and status["retrain"]["status"] == "succeeded"
            )

        _wait(serving, 240, "the first model to serve")
        body = {"points": _held_out_task().part.points.xyz.tolist(), "instruction": "push"}
        assert _predict(platform, key, body)["model_version"] == 1
    # Stopping the server stops the worker beside it.
    _wait(lambda: not Path(f"/proc/{pid}").exists(), 60, "the worker to exit")


@pytest.mark.parametrize("backend", ["sqlite"], indirect=True)
def test_the_guard_refuses_a_model_trained_on_random_trajectories(
    backend: str, platform_for: Callable[..., Owner]
) -> None:
    """With the guard's default tolerances: the crowd's demonstrations replaced by random
    trajectories, the retrained candidate is refused, and the serving model serves."""
    owner = platform_for(
        "w1", ROBOBARISTA_PROMOTION_TOLERANCE="1", ROBOBARISTA_PROMOTION_DTW_TOLERANCE="0.5"
    )
    key, body = _first_model(owner)
    engine = sa.create_engine(owner.platform.database_url)
    try:
        with Session(engine) as db:
            assert replace_crowd_with_random_trajectories(db) == 83
    finally:
        engine.dispose()
    job = owner.finished(owner.enqueue())
    assert job["result"]["version"] == 2 and not job["result"]["promoted"]
    candidate = owner.version(2)
    assert candidate["status"] == "candidate" and candidate["decision"] == "refused"
    reason = candidate["decision_reason"]
    assert reason.startswith("not promoted: worse beyond noise on the same")
    assert candidate["evaluation"]["verdict"]["paired"]["worse"] is True
    ours, theirs = candidate["evaluation"]["candidate"], candidate["evaluation"]["serving"]
    assert ours["accuracy"]["mean"] < theirs["accuracy"]["mean"] - 1
    assert candidate["training"]["crowd_demonstrations"] == 83  # the random ones
    time.sleep(1.0)  # two of the server's looks at the registry
    assert _predict(owner.platform, key, body)["model_version"] == 1


@pytest.mark.parametrize("backend", ["postgresql", "sqlite"], indirect=True)
def test_the_worker_segments_an_uploaded_scene_with_progress(
    backend: str, platform_for: Callable[..., Owner]
) -> None:
    """A whole 640×480 frame uploaded through the admin API: the worker runs its
    ``scene.segment`` job; the job row's progress rises to 100 while it runs, readable at
    /admin/jobs/{id}; the scene's supervoxels are then readable for the labelling view."""
    owner = platform_for("w1")
    frame = full_frame()
    upload = owner.http.post(
        "/admin/scenes",
        files={"file": ("frame.ply", scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN, frame))},
        data={"object": "obj900", "up": "camera"},
    )
    assert upload.status_code == 201, upload.text
    scene = upload.json()["scene"]
    assert scene["n_points"] == int(valid(frame).sum())
    job_id = scene["segmentation"]["job_id"]
    seen: list[tuple[str, float | None, str | None]] = []

    def finished() -> dict[str, Any] | None:
        job = owner.job(job_id)
        seen.append((job["status"], job["progress"].get("percent"), job["progress"].get("phase")))
        return job if job["status"] in ("succeeded", "failed", "cancelled") else None

    job = _wait(finished, 120, "the segmentation job to finish")
    assert job["status"] == "succeeded" and job["kind"] == "scene.segment", (job, owner.logs())
    assert job["claimed_by"] == "w1"
    assert (job["progress"]["phase"], job["progress"]["percent"]) == ("done", 100.0)
    running = [percent for status, percent, _ in seen if status == "running"]
    started = list(itertools.dropwhile(lambda p: p is None, running))  # before its 1st report
    reported = [p for p in started if p is not None]
    assert reported == started and reported == sorted(reported), seen  # it only rises
    assert any(0 < p < 100 for p in reported), seen  # and was seen on its way
    assert {phase for status, _, phase in seen if status == "running"} <= {None, "segmenting"}
    result = job["result"]
    assert result["points"] == scene["n_points"] and result["supervoxels"] > 1000
    detail = owner.http.get(f"/admin/scenes/{scene['id']}").json()
    assert detail["segmentation"] == {
        "status": "succeeded",
        "job_id": job_id,
        "supervoxels": result["supervoxels"],
        "error": None,
        "percent": 100.0,
    }
    labels = owner.http.get(f"/admin/scenes/{scene['id']}/labels", params={"lod": 0}).json()
    assert labels["n_supervoxels"] == result["supervoxels"]
    assert len(labels["supervoxels"]) == labels["n_points"] > 0
    assert set(labels["supervoxels"]) <= set(range(result["supervoxels"]))


#: The settings of the loop that closes on its own: the real guard (its default margins),
#: no admin anywhere.
AUTONOMOUS = {
    key: value
    for key, value in SETTINGS.items()
    if key not in ("ROBOBARISTA_PROMOTION_TOLERANCE", "ROBOBARISTA_PROMOTION_DTW_TOLERANCE")
}
#: What stopped every retrain once: open, open, open, holding, ..., open, the holding
#: rotation written as q and as -q.
HELD_TWICE_WRITTEN = [
    {"gripper": "open", "translation": [0.0, 0.0, 0.20], "rotation": [0, 0, 0, 1.0]},
    {"gripper": "open", "translation": [0.0, 0.0, 0.08], "rotation": [0, 0, 0, 1.0]},
    {"gripper": "open", "translation": [0.0, 0.0, 0.02], "rotation": [0, 0, 0, 1.0]},
    {"gripper": "holding", "translation": [0.0, 0.0, 0.02], "rotation": [0, 0, 0, 1.0]},
    {"gripper": "holding", "translation": [0.0, 0.0, 0.02], "rotation": [0, 0, 0, -1.0]},
    {"gripper": "open", "translation": [0.0, 0.0, 0.02], "rotation": [0, 0, 0, -1.0]},
    {"gripper": "open", "translation": [0.0, 0.0, 0.15], "rotation": [0, 0, 0, 1.0]},
]


def _status(platform: LocalPlatform) -> dict[str, Any]:
    return dict(httpx.get(f"{platform.base_url}{API}/predict/status", timeout=30).json())


@pytest.mark.parametrize("backend", ["postgresql", "sqlite"], indirect=True)
def test_the_loop_closes_on_its_own(
    backend: str, dataset_dir: Path, database: str | None, tmp_path: Path
) -> None:
    """No admin acts: the worker trains a first model from the imported data, a study's
    worker submits (the pattern that once stopped every retrain among them), a retrain
    starts by itself, the guard promotes it, and a robot's prediction comes from it."""
    workers = ("w1", "w2") if backend == "postgresql" else ("w1",)
    platform = LocalPlatform(
        dataset=dataset_dir,
        settings=AUTONOMOUS,
        data_dir=tmp_path / "data",
        database_url=database,
        workers=workers,
    )
    with platform:
        key = platform.run("api-key", "create", "arm-1")
        _wait(lambda: _status(platform)["version"] == 1, 240, "a first model to serve")
        task = _held_out_task()
        body = {"points": task.part.points.xyz.tolist(), "instruction": task.instruction}
        with httpx.Client(base_url=platform.base_url + API, timeout=30) as crowd:
            tutorial, *tasks = _enter(crowd, platform)
            submitted = []
            for k, assignment in enumerate([tutorial, *tasks[:RETRAIN_EVERY]]):
                waypoints = HELD_TWICE_WRITTEN if k in (1, 2) else good_waypoints()
                response = crowd.post(
                    f"/assignments/{assignment['id']}/demonstration",
                    json={
                        "idempotency_key": uuid.uuid4().hex,
                        "waypoints": waypoints,
                        "stats": {"duration_s": 30.0, "edit_count": 4},
                    },
                )
                assert response.status_code == 201, response.text
                submitted.append(response.json()["id"])
        last_submission = time.monotonic()
        _wait(lambda: _predict(platform, key, body)["model_version"] == 2, 300, "v2 to serve")
        elapsed = time.monotonic() - last_submission
        print(f"\nlast submission to the new version serving: {elapsed:.1f} s ({backend})")
        answer = _predict(platform, key, body)
        assert answer["trajectories"][0]["source_part_distance_m"] > 0
        assert 0 <= answer["trajectories"][0]["agreement"] <= 1
        ((trigger, result),) = platform.query(
            "SELECT payload, result FROM jobs WHERE kind = 'retrain' AND id > 1"
        )
        trigger, result = (json.loads(v) if isinstance(v, str) else v for v in (trigger, result))
        assert trigger["trigger"] == f"{RETRAIN_EVERY} new accepted demonstrations"
        assert result["version"] == 2 and result["promoted"] and result["skipped"] == []
        assert result["reason"].startswith("not worse beyond noise on the same")
        ((training,),) = platform.query("SELECT training FROM model_versions WHERE id = 2")
        training = json.loads(training) if isinstance(training, str) else training
        assert set(submitted[1:3]) <= set(training["crowd_ids"])  # what once stopped it
        # Nobody signed in, nobody acted as an admin: the audit log names no admin.
        assert (
            platform.query("SELECT count(*) FROM audit_log WHERE admin_id IS NOT NULL")[0][0] == 0
        )
