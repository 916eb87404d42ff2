"""Retraining through the worker, in this process: when a retrain job is enqueued, what
it trains on, the promotion guard, and that a crash leaves the serving model serving."""

from __future__ import annotations

import datetime as dt
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sqlalchemy as sa
from sqlalchemy.orm import Session

from robobarista_core import __version__
from robobarista_core.dataset.model import PointCloud
from robobarista_core.learning import TransferModel
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.db import make_session_factory
from server.errors import InvalidInputError
from server.schemas import DemonstrationStats, WaypointIn
from server.services import promotion, registry, retraining
from server.services.admins import create_admin
from server.services.demonstrations import submit_demonstration
from server.services.jobs import claim_next_job, get_job
from server.services.sessions import Entry, start_session
from server.services.training_data import current_training_set, ids_digest
from server.worker import Worker
from tests.server.conftest import make_settings
from tests.server.helpers import good_waypoints, replace_crowd_with_random_trajectories

#: Similarity + weights: trains in about a second on the 8-object test set and learns
#: something there (a quick ``ours`` needs more objects than 8 to beat chance).
SIMILARITY = {"retrain_model": "similarity-weights", "retrain_preset": "quick"}
#: A quick ``ours`` with few pairs per epoch and no pre-training: the torch model's
#: artefact, in a few seconds.
FAST_OURS = {
    "retrain_model": "ours",
    "retrain_preset": "quick",
    "retrain_config": {"min_positives_per_epoch": 200, "pretrain": {"epochs": 0}},
}


@pytest.fixture
def loop_settings(tmp_path: Path, db_url: str, blob_dir: Path) -> Settings:
    return make_settings(tmp_path, db_url, blob_dir, retrain_every=3, **SIMILARITY)


@pytest.fixture
def ours_settings(tmp_path: Path, db_url: str, blob_dir: Path) -> Settings:
    return make_settings(tmp_path, db_url, blob_dir, **FAST_OURS)


def _worker(settings: Settings, engine: sa.Engine) -> Worker:
    return Worker(
        settings, "test-worker", sessions=make_session_factory(engine), log=lambda _: None
    )


def _retrain(db: Session, settings: Settings, engine: sa.Engine, **payload: Any) -> models.Job:
    """Enqueue a retrain job and run it to its end."""
    job = retraining.enqueue_retrain(db=db, settings=settings, trigger="test", **payload).job
    _worker(settings, engine).run(once=True)
    return get_job(db=db, job_id=job.id)


def _task_assignments(db: Session, settings: Settings, name: str) -> tuple[int, list[int]]:
    """A new worker's session with its tutorial submitted: (worker id, task assignments)."""
    session = start_session(db=db, settings=settings, entry=Entry("invite", name, None, "s"))
    tutorial, *tasks = session.assignments
    _submit(db, settings, session.worker_id, tutorial.id)
    return session.worker_id, [a.id for a in tasks]


def _submit(db: Session, settings: Settings, worker_id: int, assignment_id: int) -> None:
    submit_demonstration(
        db=db,
        blobs=BlobStore(settings.blob_path),
        settings=settings,
        worker_id=worker_id,
        assignment_id=assignment_id,
        idempotency_key=uuid.uuid4().hex,
        waypoints=[WaypointIn.model_validate(w) for w in good_waypoints()],
        stats=DemonstrationStats(duration_s=1.0, edit_count=0),
    )


def _retrain_jobs(db: Session) -> list[models.Job]:
    return list(db.scalars(sa.select(models.Job).where(models.Job.kind == "retrain")).all())


def test_the_submission_that_reaches_retrain_every_enqueues_one_job(
    db: Session, loop_settings: Settings
) -> None:
    worker, tasks = _task_assignments(db, loop_settings, "w:1")
    # Nothing was ever retrained: the imported demonstrations are all new.
    _submit(db, loop_settings, worker, tasks[0])
    first = _retrain_jobs(db)
    assert len(first) == 1 and first[0].one_at_a_time and first[0].priority == 2
    newest = db.scalar(sa.select(sa.func.max(models.CrowdDemonstration.id)))
    assert first[0].payload["through_crowd_id"] == newest
    # It starts: the next retrain due is queued behind it.
    assert claim_next_job(db=db, worker_name="w", lease_s=60) is not None
    _submit(db, loop_settings, worker, tasks[1])
    _submit(db, loop_settings, worker, tasks[2])
    assert len(_retrain_jobs(db)) == 1  # 2 new
    # A rejected demonstration does not count.
    last = db.scalar(
        sa.select(models.CrowdDemonstration).order_by(models.CrowdDemonstration.id.desc())
    )
    assert last is not None
    last.review = "rejected"
    db.commit()
    _submit(db, loop_settings, worker, tasks[3])
    assert len(_retrain_jobs(db)) == 1  # 2 accepted new
    _submit(db, loop_settings, worker, tasks[4])
    jobs = _retrain_jobs(db)
    assert len(jobs) == 2 and jobs[1].payload["trigger"] == "3 new accepted demonstrations"
    assert jobs[1].status == "queued"
    _submit(db, loop_settings, worker, tasks[5])
    assert len(_retrain_jobs(db)) == 2


def test_concurrent_submissions_enqueue_one_retrain(
    db: Session, engine: sa.Engine, tmp_path: Path, db_url: str, blob_dir: Path
) -> None:
    """Six submissions at once reach RETRAIN_EVERY = 6 together while a retrain runs:
    exactly one of them sees all six (none would if their counts were not ordered) and
    queues the next job."""
    settings = make_settings(tmp_path, db_url, blob_dir, retrain_every=6)
    retraining.enqueue_retrain(db=db, settings=settings, trigger="first model")
    assert claim_next_job(db=db, worker_name="w", lease_s=60) is not None
    sessions = [_task_assignments(db, settings, f"w:{k}") for k in range(6)]

    def submit(session: tuple[int, list[int]]) -> None:
        with Session(engine, expire_on_commit=False) as own:
            _submit(own, settings, session[0], session[1][0])

    with ThreadPoolExecutor(max_workers=6) as pool:
        list(pool.map(submit, sessions))
    jobs = _retrain_jobs(db)
    assert len(jobs) == 2, [j.payload for j in jobs]
    assert jobs[1].payload["trigger"] == "6 new accepted demonstrations"


def test_enqueue_refuses_an_unknown_model_or_a_bad_config(
    db: Session, ours_settings: Settings
) -> None:
    with pytest.raises(InvalidInputError, match="unknown model 'nope'") as unknown:
        retraining.enqueue_retrain(db=db, settings=ours_settings, trigger="t", model="nope")
    assert unknown.value.errors[0].loc == ("body", "model")
    with pytest.raises(InvalidInputError, match="epochs must be an integer >= 0") as bad:
        retraining.enqueue_retrain(
            db=db, settings=ours_settings, trigger="t", config={"epochs": -1}
        )
    assert bad.value.errors[0].loc == ("body", "config")
    assert _retrain_jobs(db) == []


def test_recipe_is_the_payload_over_the_settings(ours_settings: Settings) -> None:
    name, config = retraining.recipe(
        ours_settings, {"config": {"epochs": 2, "noise": {"positive_below": 7.0}}}
    )
    assert name == "ours"
    values = config.to_json()
    assert values["epochs"] == 2 and values["ensemble"] == 1  # the quick preset's
    assert values["min_positives_per_epoch"] == 200  # the settings'
    assert values["noise"] == {"positive_below": 7.0, "negative_above": 16.0}
    assert values["pretrain"]["epochs"] == 0 and values["pretrain"]["corruption"] == 0.2
    other, _ = retraining.recipe(ours_settings, {"model": "chance", "config": {}})
    assert other == "chance"


def test_first_retrain_trains_records_evaluates_and_serves(
    db: Session, engine: sa.Engine, blobs: BlobStore, ours_settings: Settings
) -> None:
    rejected = db.scalar(sa.select(models.CrowdDemonstration).limit(1))
    assert rejected is not None
    rejected.review = "rejected"
    db.commit()
    job = _retrain(db, ours_settings, engine)
    assert job.status == "succeeded", job.error
    assert job.result is not None and job.result["promoted"] and job.result["version"] == 1
    assert job.progress["percent"] == 100 and job.progress["phase"] == "done"
    version = registry.get_version(db=db, version_id=1)
    assert version.status == "serving" and version.decision == "promoted"
    assert version.decision_reason == "promoted at once: no model was serving"
    training = version.training
    accepted = db.scalars(
        sa.select(models.CrowdDemonstration.id).where(
            models.CrowdDemonstration.review == "accepted"
        )
    ).all()
    assert training["crowd_ids"] == sorted(accepted) and rejected.id not in training["crowd_ids"]
    assert training["expert_ids"] == []  # ours learns from the crowd only
    assert training["ids_sha256"] == ids_digest(list(accepted), [])
    assert training["library_version"] == __version__ and training["model"] == "ours"
    assert training["dtw_config"]["alpha_t_m"] == 0.0075
    assert training["feature_config"]["grid_cells"] == 10 and training["training_seconds"] > 0
    assert version.model_name == "ours" and version.config["min_positives_per_epoch"] == 200
    # Its own figures on the guard's folds, and the report of `robobarista evaluate`.
    assert set(version.metrics) >= {"accuracy", "per_instruction_dtw", "per_manual_dtw"}
    assert version.evaluation is not None and version.evaluation["serving"] is None
    assert version.report is not None and "| Model |" in version.report["markdown"]
    for name in promotion.PLOTS:
        assert blobs.get(version.report["plots"][name])[:4] == b"\x89PNG"
    # The artefact is the core's model: it predicts what a model trained on the
    # same data with the same recipe predicts.
    model = registry.load_version(blobs=blobs, version=version)
    task = current_training_set(db=db, blobs=blobs, model_name="ours").dataset.tasks()[0]
    ranked = model.rank(task.part.points, task.instruction, k=3)
    assert len(ranked) == 3 and ranked[0].score >= ranked[1].score


def test_guard_refuses_a_model_trained_on_random_trajectories(
    db: Session, engine: sa.Engine, loop_settings: Settings, serving: models.ModelVersion
) -> None:
    replace_crowd_with_random_trajectories(db)
    job = _retrain(db, loop_settings, engine)
    assert job.status == "succeeded", job.error
    assert job.result is not None and not job.result["promoted"]
    candidate = registry.get_version(db=db, version_id=2)
    assert candidate.status == "candidate" and candidate.decision == "refused"
    reason = candidate.decision_reason or ""
    assert reason.startswith("not promoted: worse beyond noise on the same 17 test tasks")
    assert "below" not in reason and "margin -1)" in reason
    evaluation = candidate.evaluation
    assert evaluation is not None
    ours, theirs = evaluation["candidate"], evaluation["serving"]
    assert ours["version"] == 2 and theirs["version"] == 1
    assert ours["accuracy"]["mean"] < theirs["accuracy"]["mean"] - 1
    assert [f["fold"] for f in ours["folds"]] == [f["fold"] for f in theirs["folds"]]
    verdict = evaluation["verdict"]
    assert verdict["promote"] is False and verdict["reason"] == reason
    paired = verdict["paired"]
    assert paired["tasks"] == 17 and paired["worse"] is True
    assert paired["accuracy"]["high"] < -1  # the one-sided 95 % bound, past the margin
    assert paired["accuracy"]["candidate"] == pytest.approx(ours["accuracy"]["mean"], abs=15)
    assert registry.serving_version(db=db).id == 1  # type: ignore[union-attr]
    assert "serving v1 (similarity-weights)" in (candidate.report or {})["markdown"]


def test_guard_promotes_an_equal_model_and_an_owner_rolls_back(
    db: Session, engine: sa.Engine, loop_settings: Settings, serving: models.ModelVersion
) -> None:
    job = _retrain(db, loop_settings, engine)
    assert job.result is not None and job.result["promoted"], job.result
    second = registry.get_version(db=db, version_id=2)
    assert second.status == "serving" and second.previous_id == 1 and second.parent_id == 1
    reason = second.decision_reason or ""
    assert reason.startswith("not worse beyond noise on the same 17 test tasks"), reason
    # The same recipe on the same data: the same per-task errors, a difference of zero.
    assert "(+0.0 points;" in reason and "(+0.00;" in reason
    assert registry.get_version(db=db, version_id=1).status == "retired"
    owner = create_admin(db=db, username="owner", password="owner-password-1")
    back = registry.rollback(db=db, admin=owner)
    assert back.id == 1 and back.status == "serving"
    assert registry.get_version(db=db, version_id=2).status == "retired"
    entry = db.scalar(
        sa.select(models.AuditEntry).where(models.AuditEntry.action == "model.rollback")
    )
    assert entry is not None and entry.before == {"serving": 2} and entry.after == {"serving": 1}


@pytest.mark.parametrize("stage", ["training", "evaluation", "promotion"])
def test_a_crash_anywhere_leaves_the_serving_model_serving(
    stage: str,
    db: Session,
    engine: sa.Engine,
    loop_settings: Settings,
    monkeypatch: pytest.MonkeyPatch,
    serving: models.ModelVersion,
) -> None:

    def crash(*_args: Any, **_kwargs: Any) -> Any:
        raise RuntimeError(f"crash in {stage}")

    if stage == "training":
        monkeypatch.setattr(retraining, "create", lambda *_: type("Broken", (), {"fit": crash})())
    elif stage == "evaluation":
        monkeypatch.setattr(promotion, "evaluate", crash)
    else:  # the database fails at the commit, after the serving version was retired
        promote = registry.promote

        def promote_then_crash(*, db: Session, **options: Any) -> Any:
            monkeypatch.setattr(db, "commit", crash)
            return promote(db=db, **options)

        monkeypatch.setattr(registry, "promote", promote_then_crash)
    job = _retrain(db, loop_settings, engine)
    assert job.status == "failed" and job.error == f"RuntimeError: crash in {stage}"
    still = registry.serving_version(db=db)
    assert still is not None and still.id == serving.id == 1
    statuses = db.scalars(sa.select(models.ModelVersion.status)).all()
    assert statuses.count("serving") == 1


def test_a_retried_job_reuses_the_candidate_its_first_attempt_stored(
    db: Session,
    engine: sa.Engine,
    blobs: BlobStore,
    loop_settings: Settings,
    serving: models.ModelVersion,
) -> None:
    job = retraining.enqueue_retrain(db=db, settings=loop_settings, trigger="retried").job
    stored = registry.add_candidate(
        db=db,
        blobs=blobs,
        model=registry.load_version(blobs=blobs, version=registry.get_version(db=db, version_id=1)),
        training=registry.get_version(db=db, version_id=1).training,
        job_id=job.id,
        parent_id=1,
    )
    lines: list[str] = []
    Worker(loop_settings, "w", sessions=make_session_factory(engine), log=lines.append).run(
        once=True
    )
    assert get_job(db=db, job_id=job.id).status == "succeeded"
    assert any(f"version {stored.id} was stored by an earlier attempt" in line for line in lines)
    assert db.scalar(sa.select(sa.func.count()).where(models.ModelVersion.job_id == job.id)) == 1


def test_an_artefact_loads_back_as_the_same_model(
    blobs: BlobStore, served: tuple[models.ModelVersion, TransferModel]
) -> None:
    version, fitted_model = served
    first = registry.load_version(blobs=blobs, version=version)
    again = registry.unpack_model(blobs.get(version.artifact_hash or ""))
    cloud = PointCloud.make(np.random.default_rng(0).normal(scale=0.03, size=(500, 3)))
    expected = fitted_model.predict(cloud, "push the lever")
    assert (
        first.predict(cloud, "push the lever") == again.predict(cloud, "push the lever") == expected
    )
    with pytest.raises(registry.ArtifactError, match="not a zip"):
        registry.unpack_model(b"not a zip")


def test_an_idle_worker_trains_a_first_model_from_imported_data(
    db: Session, engine: sa.Engine, loop_settings: Settings
) -> None:
    """Nothing serves and no retrain ever ran: the imported demonstrations are new work
    (83 >= RETRAIN_EVERY 3), so the idle worker's look enqueues the first retrain."""
    lines: list[str] = []
    worker = Worker(loop_settings, "idle", sessions=make_session_factory(engine), log=lines.append)
    worker._idle()
    (job,) = _retrain_jobs(db)
    assert job.payload["trigger"] == "83 new accepted demonstrations"
    assert any(f"retrain job {job.id} enqueued" in line for line in lines)
    worker._idle()  # within worker_idle_s: not looked again
    assert len(_retrain_jobs(db)) == 1


def test_new_work_older_than_retrain_after_s_is_retrained_and_young_work_waits(
    db: Session, tmp_path: Path, db_url: str, blob_dir: Path
) -> None:
    settings = make_settings(
        tmp_path, db_url, blob_dir, retrain_every=1000, retrain_after_s=3600, **SIMILARITY
    )
    factory = make_session_factory(db.get_bind())  # type: ignore[arg-type]
    assert retraining.enqueue_retrain_if_stale(settings, factory) is None  # all just imported
    assert _retrain_jobs(db) == []
    two_hours_ago = dt.datetime.now(dt.UTC) - dt.timedelta(hours=2)
    db.execute(sa.update(models.CrowdDemonstration).values(created_at=two_hours_ago))
    db.commit()
    said = retraining.enqueue_retrain_if_stale(settings, factory)
    (job,) = _retrain_jobs(db)
    assert said == f"retrain job {job.id} enqueued: {job.payload['trigger']}"
    assert job.payload["trigger"] == "83 new accepted demonstration(s), the first 120 min old"
    # That job has seen them all: nothing is new, nothing more is enqueued.
    assert retraining.enqueue_retrain_if_stale(settings, factory) is None
    assert len(_retrain_jobs(db)) == 1


def test_the_default_retrain_model_is_the_librarys_recommended_one(
    tmp_path: Path, db_url: str, blob_dir: Path
) -> None:
    """Unless RETRAIN_MODEL says otherwise, the platform trains (and robots are served)
    the model the real crowd data chooses (tests/core/learning/test_recommended_model.py)."""
    from robobarista_core.learning.registry import RECOMMENDED_MODEL

    settings = make_settings(tmp_path, db_url, blob_dir)
    assert settings.retrain_model == RECOMMENDED_MODEL == "neighbour-vote"
    name, config = retraining.recipe(settings, {})
    assert name == RECOMMENDED_MODEL
    assert type(config).__name__ == "NeighbourVoteConfig"
