"""Retraining: when to retrain, what to train, and the ``retrain`` and ``evaluate`` jobs.

A ``retrain`` job is enqueued in the same transaction as the submission that brings
the accepted crowd demonstrations that no retrain job has seen yet (those after the
newest retrain job's ``through_crowd_id``) to ``retrain_every``: the submissions' counts
are ordered (an advisory lock on PostgreSQL, the one writer on SQLite), so exactly one
reaches it. An admin enqueues one by hand (``POST /admin/jobs``).

One retrain at a time: retrain jobs are ``one_at_a_time`` (:mod:`server.services.jobs`),
so one runs and at most one waits. A request while one waits *joins* it
(:func:`join_retrain`): its ``through_crowd_id`` moves to the newest demonstration (it
reads the newest data when it starts anyway), and a recipe the request names replaces
the default one; two different recipes asked for by name are a 409. Retrains are
claimed after every other kind (``JobPriority.BACKGROUND``).

The ``retrain`` job: read today's training data; train the recipe (payload ``model``,
``preset``, ``config``, else the settings'); store the candidate (artefact, what it was
trained on); if no model serves, promote it at once; evaluate it against the serving
model (:mod:`server.services.promotion`); promote it if the guard says so. A retried
job (its first worker died) reuses the candidate its first attempt stored. A crash
anywhere leaves the serving model serving: promotion is one transaction, made only
while the job still holds its lease and the serving model is the one compared with.
The ``evaluate`` job evaluates a stored version against the serving one and stores
the figures and the verdict without promoting.
"""

from __future__ import annotations

import datetime as dt
import time
from dataclasses import asdict
from typing import Any

from sqlalchemy import bindparam, func, select, text
from sqlalchemy.orm import Session, sessionmaker

from robobarista_core import DTWConfig, __version__
from robobarista_core.errors import RobobaristaError
from robobarista_core.learning import ModelConfig, create, model_class
from robobarista_core.learning.features import FeatureConfig
from server import models
from server.config import Settings
from server.errors import ConflictError, FieldError, InvalidInputError
from server.services import jobs, promotion, registry
from server.services.folds import not_practice
from server.services.sessions import utcnow
from server.services.training_data import current_training_set
from server.worker import JobContext, idle_task, job_handler

RETRAIN = "retrain"
EVALUATE = "evaluate"
#: The PostgreSQL advisory lock that orders the submissions' counts of new demonstrations.
RETRAIN_COUNT_LOCK = 0x52455452  # "RETR"


def _merged(base: dict[str, Any], options: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``options`` over it; nested dicts (``noise``, ``pretrain``) merge."""
    out = dict(base)
    for key, value in options.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = value
    return out


def recipe(settings: Settings, payload: dict[str, Any]) -> tuple[str, ModelConfig]:
    """The model name and configuration a retrain job trains: the payload's ``model``,
    ``preset`` and ``config`` over the settings' (``retrain_config`` holds options of
    ``retrain_model``, so it applies to that model only)."""
    name = payload.get("model") or settings.retrain_model
    cls = model_class(name)
    preset = payload.get("preset") or settings.retrain_preset
    base = cls.config_class.quick() if preset == "quick" else cls.config_class()
    own = settings.retrain_config if name == settings.retrain_model else {}
    options = _merged(own, payload.get("config") or {})
    return name, cls.config_class.from_json(_merged(base.to_json(), options))


def _newest_crowd_id(db: Session) -> int:
    return int(db.scalar(select(func.max(models.CrowdDemonstration.id))) or 0)


#: The payload keys that name what a retrain job trains.
RECIPE_KEYS = ("model", "preset", "config")


def join_retrain(queued: dict[str, Any], request: dict[str, Any]) -> dict[str, Any]:
    """The payload of a queued retrain job that ``request`` joins: the newest
    ``through_crowd_id``, the request's recipe if it names one (the queued job's named
    none), the requests counted; :class:`ConflictError` for two different recipes."""
    asked = {k: request[k] for k in RECIPE_KEYS if k in request}
    held = {k: queued[k] for k in RECIPE_KEYS if k in queued}
    if asked and held and asked != held:
        raise ConflictError(
            f"a retrain job is queued already with another recipe ({_recipe_words(held)}); "
            f"one retrain runs at a time: cancel it to train {_recipe_words(asked)} instead, "
            "or ask again once it has started"
        )
    joined = {k: v for k, v in queued.items() if k not in RECIPE_KEYS}
    return (
        joined
        | (asked or held)
        | {
            "through_crowd_id": max(queued.get("through_crowd_id", 0), request["through_crowd_id"]),
            "joined": int(queued.get("joined", 0)) + 1,
            "last_trigger": request["trigger"],
        }
    )


def _recipe_words(recipe: dict[str, Any]) -> str:
    return ", ".join(f"{k} {recipe[k]}" for k in RECIPE_KEYS if k in recipe)


def enqueue_retrain(
    *,
    db: Session,
    settings: Settings,
    trigger: str,
    model: str | None = None,
    preset: str | None = None,
    config: dict[str, Any] | None = None,
    admin: models.Admin | None = None,
    commit: bool = True,
) -> jobs.Enqueued:
    """A queued retrain job, or the queued one this request joined (see the module);
    its recipe checked first (:class:`InvalidInputError`)."""
    payload: dict[str, Any] = {"trigger": trigger, "through_crowd_id": _newest_crowd_id(db)}
    payload |= {k: v for k, v in (("model", model), ("preset", preset), ("config", config)) if v}
    try:
        recipe(settings, payload)
    except (RobobaristaError, TypeError, ValueError) as error:
        where = "model" if model and "unknown model" in str(error) else "config"
        raise InvalidInputError([FieldError(("body", where), str(error))]) from None
    return jobs.enqueue_or_join(
        db=db,
        kind=RETRAIN,
        payload=payload,
        join=join_retrain,
        max_attempts=settings.job_max_attempts,
        priority=jobs.JobPriority.BACKGROUND,
        admin=admin,
        commit=commit,
    )


def new_demonstrations(*, db: Session) -> tuple[int, int]:
    """(accepted crowd demonstrations after the newest retrain job's, that job's
    ``through_crowd_id``)."""
    payload = db.scalar(_NEWEST_RETRAIN_PAYLOAD)
    through = int(payload.get("through_crowd_id", 0)) if payload is not None else 0
    count = db.scalar(_ACCEPTED_AFTER, {"through": through})
    return int(count or 0), through


# Built once (each submission runs both): the newest retrain job's payload; the accepted
# crowd demonstrations after an id (a range of the primary key), practice left out.
_NEWEST_RETRAIN_PAYLOAD = (
    select(models.Job.payload)
    .where(models.Job.kind == RETRAIN)
    .order_by(models.Job.id.desc())
    .limit(1)
)
_ACCEPTED_AFTER = (
    select(func.count(models.CrowdDemonstration.id))
    .outerjoin(models.Assignment, models.CrowdDemonstration.assignment_id == models.Assignment.id)
    .where(
        not_practice(),
        models.CrowdDemonstration.id > bindparam("through"),
        models.CrowdDemonstration.review == "accepted",
    )
)


def retrain_due(*, db: Session, settings: Settings) -> str | None:
    """Why a retrain is due now (the trigger's words), or None: the new accepted
    demonstrations reach ``retrain_every``, or the first of them is older than
    ``retrain_after_s``."""
    count, through = new_demonstrations(db=db)
    if count >= settings.retrain_every:
        return f"{count} new accepted demonstrations"
    if count == 0:
        return None
    first = db.scalar(_FIRST_ACCEPTED_AFTER, {"through": through})
    if first is None:
        return None
    if first.tzinfo is None:  # SQLite keeps no zone: the instants are UTC
        first = first.replace(tzinfo=dt.UTC)
    age = (utcnow() - first).total_seconds()
    if age < settings.retrain_after_s:
        return None
    return f"{count} new accepted demonstration(s), the first {age / 60:.0f} min old"


_FIRST_ACCEPTED_AFTER = _ACCEPTED_AFTER.with_only_columns(
    func.min(models.CrowdDemonstration.created_at)
)


@idle_task
def enqueue_retrain_if_stale(settings: Settings, sessions: sessionmaker[Session]) -> str | None:
    """An idle worker's look: a retrain job when one is due (see :func:`retrain_due`)."""
    with sessions() as db:
        enqueued = enqueue_retrain_if_due(db=db, settings=settings)
        if enqueued is None:
            return None
        db.commit()
        job = enqueued.job
        verb = "joined" if enqueued.joined else "enqueued"
        trigger = job.payload.get("last_trigger", job.payload["trigger"])
        return f"retrain job {job.id} {verb}: {trigger}"


def enqueue_retrain_if_due(*, db: Session, settings: Settings) -> jobs.Enqueued | None:
    """In the caller's transaction (a submission, flushed, or an idle worker's look): a
    retrain job (or the queued one, joined) when one is due (:func:`retrain_due`); else
    None.

    The count must see every submission committed before it, or concurrent submissions
    could each count fewer than ``retrain_every`` and none enqueue: on PostgreSQL the
    count waits for a transaction-scoped advisory lock (held until this submission
    commits); SQLite has one writer at a time, and this one has written already.
    """
    if db.get_bind().dialect.name == "postgresql":
        db.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": RETRAIN_COUNT_LOCK})
    trigger = retrain_due(db=db, settings=settings)
    if trigger is None:
        return None
    return enqueue_retrain(db=db, settings=settings, trigger=trigger, commit=False)


def enqueue_evaluation(
    *, db: Session, settings: Settings, version_id: int, admin: models.Admin | None
) -> models.Job:
    registry.get_version(db=db, version_id=version_id)
    return jobs.enqueue_job(
        db=db,
        kind=EVALUATE,
        payload={"version": version_id},
        max_attempts=settings.job_max_attempts,
        admin=admin,
        priority=jobs.JobPriority.ON_REQUEST,
    )


# -- the jobs ----------------------------------------------------------------------------
def _training_record(training: dict[str, Any], name: str, config: ModelConfig) -> dict[str, Any]:
    return {
        **training,
        "model": name,
        "config": config.to_json(),
        "library_version": __version__,
        "feature_config": asdict(FeatureConfig()),
        "dtw_config": DTWConfig().as_dict(),
    }


def _evaluate(
    ctx: JobContext,
    version: models.ModelVersion,
    serving: models.ModelVersion | None,
    span: tuple[float, float],
    verdict: promotion.Verdict | None,
    *,
    decide: bool = True,
) -> tuple[promotion.Evaluation, promotion.Verdict]:
    """Evaluate ``version`` against ``serving`` (the job's percent over ``span``), judge
    it (unless a ``verdict`` is given) and store figures, report and, with ``decide``,
    the decision on the version."""
    with ctx.progress.listen(*span):
        evaluation = promotion.evaluate(
            sessions=ctx.sessions, blobs=ctx.blobs, candidate=version, serving=serving
        )
    verdict = verdict or promotion.judge(evaluation, ctx.settings)
    ctx.progress.update(phase="storing the evaluation", percent=span[1])
    with ctx.sessions() as db:
        promotion.store(
            db=db,
            blobs=ctx.blobs,
            version_id=version.id,
            evaluation=evaluation,
            verdict=verdict,
            decide=decide,
        )
    return evaluation, verdict


@job_handler(RETRAIN)
def run_retrain(ctx: JobContext) -> dict[str, Any]:
    """Train, store, evaluate, and promote when the guard allows (see the module)."""
    name, config = recipe(ctx.settings, ctx.payload)
    progress = ctx.progress
    progress.update(phase="reading data", percent=1, model=name)
    with ctx.sessions() as db:
        version = registry.version_of_job(db=db, job_id=ctx.job_id)
        serving = registry.serving_version(db=db)
        training = (
            None if version else current_training_set(db=db, blobs=ctx.blobs, model_name=name)
        )
    if version is None:
        assert training is not None
        for row in training.record["skipped"]:
            ctx.log(
                f"job {ctx.job_id}: {row['source']} demonstration {row['demonstration']} "
                f"left out: {row['reason']}"
            )
        progress.update(phase="training", percent=5, skipped=len(training.record["skipped"]))
        started = time.perf_counter()
        with progress.listen(5, 40):
            model = create(name, config).fit(training.dataset)
        record = _training_record(training.record, name, config)
        record |= {
            "trained_at": utcnow().isoformat(),
            "training_seconds": time.perf_counter() - started,
        }
        progress.update(phase="storing", percent=40)
        with ctx.sessions() as db:
            version = registry.add_candidate(
                db=db,
                blobs=ctx.blobs,
                model=model,
                training=record,
                job_id=ctx.job_id,
                parent_id=None if serving is None else serving.id,
            )
        ctx.log(f"job {ctx.job_id}: candidate version {version.id} stored")
    else:
        ctx.log(f"job {ctx.job_id}: version {version.id} was stored by an earlier attempt")
    if serving is None:
        with ctx.sessions() as db:
            registry.promote(db=db, version_id=version.id, claim=ctx.claim, expected_serving=None)
            serving = registry.get_version(db=db, version_id=version.id)
        ctx.log(f"job {ctx.job_id}: version {version.id} serves (no model was serving)")
        first = True
    else:
        first = serving.id == version.id
    progress.update(phase="evaluating", percent=42)
    first_verdict = promotion.Verdict(True, "promoted at once: no model was serving")
    evaluation, verdict = _evaluate(
        ctx, version, None if first else serving, (42, 96), first_verdict if first else None
    )
    if verdict.promote and not first:
        progress.update(phase="promoting", percent=98)
        with ctx.sessions() as db:
            registry.promote(
                db=db, version_id=version.id, claim=ctx.claim, expected_serving=serving.id
            )
    ctx.log(f"job {ctx.job_id}: version {version.id}: {verdict.reason}")
    figures = evaluation.figures("candidate") or {}
    return {
        "version": version.id,
        "promoted": verdict.promote,
        "reason": verdict.reason,
        "accuracy": figures.get("accuracy", {}).get("mean"),
        "per_instruction_dtw": figures.get("per_instruction_dtw", {}).get("mean"),
        "skipped": version.training.get("skipped", []),
    }


@job_handler(EVALUATE)
def run_evaluate(ctx: JobContext) -> dict[str, Any]:
    """Evaluate a stored version against the serving one; store figures and verdict."""
    ctx.progress.update(phase="reading data", percent=1)
    with ctx.sessions() as db:
        version = registry.get_version(db=db, version_id=int(ctx.payload["version"]))
        serving = registry.serving_version(db=db)
    against = None if serving is None or serving.id == version.id else serving
    ctx.progress.update(phase="evaluating", percent=2)
    _, verdict = _evaluate(ctx, version, against, (2, 97), None, decide=False)
    return {"version": version.id, "would_promote": verdict.promote, "reason": verdict.reason}
