"""Quality of the crowd's work: per task the consensus τ* and each demonstration's DTW-MT
to it; per worker the median of those, the share of seeds left as they were, the time
per assignment; gold tasks (with an expert demonstration) score against the expert.
Reviews (accept, reject with a reason) and flags on workers.

τ* (DESIGN.md, "Noise handling") is the accepted crowd demonstration of a task with the
least mean DTW-MT to the task's other accepted ones (the core's
:func:`~robobarista_core.dtw.consensus_index`); rejected demonstrations are measured
against it but never shape it. DTW-MT is the core's numba kernel, all pairs of every
task that changed in one call (:func:`~robobarista_core.dtw.dtw_mt_pairs`), and kept
per task in a :class:`QualityCache` until the task's demonstrations change: a new
submission, a review, an expert demonstration.
"""

from __future__ import annotations

import datetime as dt
import statistics
import threading
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from robobarista_core.config import DTWConfig
from robobarista_core.dtw import consensus_index, dtw_mt_pairs, pack
from server import models, schemas
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import FieldError, InvalidInputError, NotFoundError
from server.services import audit
from server.services.folds import not_practice
from server.services.payloads import part_payload, waypoints_public
from server.services.rows import get_row
from server.services.sessions import utcnow
from server.services.trajectories import poses_from_rows, stored_training_problem, unchanged_seed


@dataclass(frozen=True)
class DemoRow:
    """The light columns of a crowd demonstration (no waypoints)."""

    id: int
    step_id: int
    review: str
    worker_id: int | None
    duration_s: float | None


@dataclass(frozen=True)
class TaskDistances:
    """One task's DTW-MT, valid while its ``fingerprint`` (demonstrations, their reviews,
    its expert demonstrations) stays the same."""

    fingerprint: tuple[Any, ...]
    consensus_id: int | None
    to_consensus: dict[int, float]
    to_expert: dict[int, float]
    unchanged_seed: dict[int, bool | None]


@dataclass
class QualityCache:
    """DTW-MT per task, computed on demand, kept until the task changes (one per app)."""

    config: DTWConfig = field(default_factory=DTWConfig)
    tasks: dict[int, TaskDistances] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)
    #: Tasks computed (not found in the cache) so far, for tests and benchmarks.
    computed: int = 0


def _crowd_rows(db: Session) -> list[DemoRow]:
    rows = db.execute(
        select(
            models.CrowdDemonstration.id,
            models.CrowdDemonstration.step_id,
            models.CrowdDemonstration.review,
            models.CrowdDemonstration.worker_id,
            models.CrowdDemonstration.duration_s,
        )
        .outerjoin(
            models.Assignment, models.CrowdDemonstration.assignment_id == models.Assignment.id
        )
        .where(not_practice(), models.CrowdDemonstration.step_id.is_not(None))
        .order_by(models.CrowdDemonstration.id)
    ).all()
    return [DemoRow(int(i), int(s or 0), r, w, d) for i, s, r, w, d in rows]


def _expert_ids(db: Session) -> dict[int, list[int]]:
    experts: dict[int, list[int]] = defaultdict(list)
    for demo_id, step_id in db.execute(
        select(models.ExpertDemonstration.id, models.ExpertDemonstration.step_id)
        .where(models.ExpertDemonstration.step_id.is_not(None))
        .order_by(models.ExpertDemonstration.id)
    ):
        experts[int(step_id or 0)].append(int(demo_id))
    return experts


def _compute(
    db: Session,
    cache: QualityCache,
    stale: dict[int, tuple[Any, ...]],
    by_step: dict[int, list[DemoRow]],
    experts: dict[int, list[int]],
) -> None:
    """DTW-MT of every stale task: one packed set, one compiled call for all pairs."""
    demo_ids = [d.id for s in stale for d in by_step.get(s, [])]
    expert_ids = [e for s in stale for e in experts.get(s, [])[:1]]
    crowd = {
        int(i): (rows, seed)
        for i, rows, seed in db.execute(
            select(
                models.CrowdDemonstration.id,
                models.CrowdDemonstration.waypoints,
                models.Assignment.seed_trajectory,
            )
            .outerjoin(
                models.Assignment, models.CrowdDemonstration.assignment_id == models.Assignment.id
            )
            .where(models.CrowdDemonstration.id.in_(demo_ids))
        )
    }
    expert_rows: dict[int, list[Any]] = dict(
        db.execute(
            select(models.ExpertDemonstration.id, models.ExpertDemonstration.waypoints).where(
                models.ExpertDemonstration.id.in_(expert_ids)
            )
        ).all()
    )
    order: list[tuple[str, int]] = [("crowd", i) for i in demo_ids] + [
        ("expert", i) for i in expert_ids
    ]
    slot = {key: k for k, key in enumerate(order)}
    trajectories = [
        poses_from_rows(crowd[i][0] if source == "crowd" else expert_rows[i]) for source, i in order
    ]
    pairs: list[tuple[int, int]] = []
    for step in stale:
        members = [slot["crowd", d.id] for d in by_step.get(step, [])]
        pairs += [(a, b) for n, a in enumerate(members) for b in members[n + 1 :]]
        for e in experts.get(step, [])[:1]:
            pairs += [(slot["expert", e], m) for m in members]
    packed = pack(trajectories, cache.config)
    values = dtw_mt_pairs(
        packed, packed, np.asarray(pairs, dtype=np.int64).reshape(-1, 2), cache.config
    )
    distance = {pair: float(v) for pair, v in zip(pairs, values, strict=True)}

    def between(a: int, b: int) -> float:
        return 0.0 if a == b else distance.get((a, b), distance.get((b, a), 0.0))

    for step, fingerprint in stale.items():
        demos = by_step.get(step, [])
        accepted = [d for d in demos if d.review == "accepted"]
        consensus_id = None
        to_consensus: dict[int, float] = {}
        if accepted:
            members = [slot["crowd", d.id] for d in accepted]
            matrix = np.array([[between(a, b) for b in members] for a in members])
            consensus_id = accepted[consensus_index(matrix)].id
            centre = slot["crowd", consensus_id]
            to_consensus = {d.id: between(centre, slot["crowd", d.id]) for d in demos}
        to_expert: dict[int, float] = {}
        for e in experts.get(step, [])[:1]:
            to_expert = {d.id: between(slot["expert", e], slot["crowd", d.id]) for d in demos}
        unchanged = {
            d.id: None if crowd[d.id][1] is None else unchanged_seed(crowd[d.id][0], crowd[d.id][1])
            for d in demos
        }
        cache.tasks[step] = TaskDistances(
            fingerprint, consensus_id, to_consensus, to_expert, unchanged
        )
        cache.computed += 1


@dataclass(frozen=True)
class Snapshot:
    """Every task's demonstrations and distances, as of one read of the database."""

    demos: list[DemoRow]
    by_step: dict[int, list[DemoRow]]
    experts: dict[int, list[int]]
    tasks: dict[int, TaskDistances]


def snapshot(*, db: Session, cache: QualityCache) -> Snapshot:
    """Read the demonstrations' light columns; (re)compute the tasks that changed."""
    demos = _crowd_rows(db)
    experts = _expert_ids(db)
    by_step: dict[int, list[DemoRow]] = defaultdict(list)
    for d in demos:
        by_step[d.step_id].append(d)
    with cache.lock:
        fingerprints = {
            step: (tuple((d.id, d.review) for d in rows), tuple(experts.get(step, [])))
            for step, rows in by_step.items()
        }
        stale = {
            step: fp
            for step, fp in fingerprints.items()
            if step not in cache.tasks or cache.tasks[step].fingerprint != fp
        }
        if stale:
            _compute(db, cache, stale, by_step, experts)
        tasks = {step: cache.tasks[step] for step in fingerprints}
    return Snapshot(demos, dict(by_step), dict(experts), tasks)


def _median(values: Sequence[float]) -> float | None:
    return float(statistics.median(values)) if values else None


def _task_rows(db: Session, step_ids: Sequence[int] | None = None) -> list[Any]:
    query = (
        select(models.ManualStep, models.Manual, models.Object, models.Part)
        .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
        .join(models.Object, models.Manual.object_id == models.Object.id)
        .join(models.Part, models.ManualStep.part_id == models.Part.id)
        .order_by(models.Object.position, models.Manual.position, models.ManualStep.position)
    )
    if step_ids is not None:
        query = query.where(models.ManualStep.id.in_(step_ids))
    return list(db.execute(query).all())


def _task_quality(row: Any, snap: Snapshot) -> schemas.TaskQuality:
    step, manual, obj, part = row
    demos = snap.by_step.get(step.id, [])
    distances = snap.tasks.get(step.id)
    accepted = [d for d in demos if d.review == "accepted"]
    # the others' distances to τ* (its own zero would pull the median down)
    others = [d for d in accepted if distances is None or d.id != distances.consensus_id]
    to_consensus = [] if distances is None else [distances.to_consensus[d.id] for d in others]
    to_expert = (
        []
        if distances is None
        else [distances.to_expert[d.id] for d in accepted if d.id in distances.to_expert]
    )
    return schemas.TaskQuality(
        step_id=step.id,
        object_id=obj.id,
        object=obj.name,
        manual=manual.name,
        step=step.position,
        part_id=part.id,
        part=part.name,
        instruction=step.instruction,
        fold=obj.fold_id,
        demonstrations=len(accepted),
        rejected=len(demos) - len(accepted),
        consensus_id=None if distances is None else distances.consensus_id,
        median_dtw_mt=_median(to_consensus),
        gold=bool(snap.experts.get(step.id)),
        median_dtw_mt_to_expert=_median(to_expert),
    )


def tasks_quality(*, db: Session, cache: QualityCache) -> list[schemas.TaskQuality]:
    """Every task: accepted demonstrations, consensus, median DTW-MT to it."""
    snap = snapshot(db=db, cache=cache)
    return [_task_quality(row, snap) for row in _task_rows(db)]


def task_quality(
    *, db: Session, blobs: BlobStore, settings: Settings, cache: QualityCache, step_id: int
) -> schemas.TaskQualityDetail:
    """One task with every crowd demonstration (rejected ones too) and its expert ones."""
    rows = _task_rows(db, [step_id])
    if not rows:
        raise NotFoundError(f"no task (manual step) {step_id}")
    snap = snapshot(db=db, cache=cache)
    _step, _manual, obj, part = rows[0]
    distances = snap.tasks.get(step_id)
    ids = [d.id for d in snap.by_step.get(step_id, [])]
    demos = db.scalars(
        select(models.CrowdDemonstration)
        .where(models.CrowdDemonstration.id.in_(ids))
        .order_by(models.CrowdDemonstration.id)
    ).all()
    experts = db.scalars(
        select(models.ExpertDemonstration)
        .where(models.ExpertDemonstration.step_id == step_id)
        .order_by(models.ExpertDemonstration.id)
    ).all()
    return schemas.TaskQualityDetail(
        task=_task_quality(rows[0], snap),
        scene_id=obj.scene_id,
        part=part_payload(blobs=blobs, settings=settings, part=part),
        demonstrations=[
            schemas.DemonstrationQuality(
                id=d.id,
                uuid=d.uuid,
                worker_id=d.worker_id,
                worker=None if d.worker is None else d.worker.public_name,
                review=d.review,  # type: ignore[arg-type]
                review_reason=d.review_reason,
                consensus=distances is not None and distances.consensus_id == d.id,
                dtw_mt_to_consensus=None if distances is None else distances.to_consensus.get(d.id),
                dtw_mt_to_expert=None if distances is None else distances.to_expert.get(d.id),
                unchanged_seed=None if distances is None else distances.unchanged_seed.get(d.id),
                duration_s=d.duration_s,
                waypoints=waypoints_public(d.waypoints),
                training_problem=stored_training_problem(d.waypoints),
            )
            for d in demos
        ],
        experts=[
            schemas.ExpertPublic(
                id=e.id, uuid=e.uuid, expert=e.expert_name, waypoints=waypoints_public(e.waypoints)
            )
            for e in experts
        ],
    )


def workers_quality(*, db: Session, cache: QualityCache) -> list[schemas.WorkerQuality]:
    """Every worker with crowd demonstrations (rejected ones count too: the median says
    how far each of them was from its task's consensus)."""
    snap = snapshot(db=db, cache=cache)
    by_worker: dict[int, list[DemoRow]] = defaultdict(list)
    for d in snap.demos:
        if d.worker_id is not None:
            by_worker[d.worker_id].append(d)
    workers = db.scalars(
        select(models.Worker).where(models.Worker.id.in_(by_worker)).order_by(models.Worker.id)
    ).all()
    out = []
    for worker in workers:
        demos = by_worker[worker.id]
        distances = [snap.tasks[d.step_id].to_consensus.get(d.id) for d in demos]
        gold = [snap.tasks[d.step_id].to_expert.get(d.id) for d in demos]
        unchanged = [snap.tasks[d.step_id].unchanged_seed.get(d.id) for d in demos]
        seeded = [u for u in unchanged if u is not None]
        durations = [d.duration_s for d in demos if d.duration_s is not None]
        gold_values = [g for g in gold if g is not None]
        out.append(
            schemas.WorkerQuality(
                id=worker.id,
                name=worker.public_name,
                marketplace=worker.marketplace,
                demonstrations=len(demos),
                rejected=sum(d.review == "rejected" for d in demos),
                median_dtw_mt=_median([v for v in distances if v is not None]),
                unchanged_seed_share=(sum(seeded) / len(seeded)) if seeded else None,
                median_duration_s=_median(durations),
                gold_demonstrations=len(gold_values),
                median_dtw_mt_to_expert=_median(gold_values),
                flagged=worker.flagged,
                flag_reason=worker.flag_reason,
            )
        )
    return out


# -- reviews and flags ----------------------------------------------------------------------------
def _check_review(body: schemas.ReviewIn) -> str | None:
    reason = None if body.reason is None else " ".join(body.reason.split()) or None
    if body.review == "rejected" and reason is None:
        raise InvalidInputError([FieldError(("body", "reason"), "a rejection needs its reason")])
    return reason


def _apply(
    demos: Sequence[models.CrowdDemonstration],
    review: str,
    reason: str | None,
    admin: models.Admin,
    now: dt.datetime,
) -> list[int]:
    changed = []
    for demo in demos:
        if demo.review == review and demo.review_reason == reason:
            continue
        demo.review = review
        demo.review_reason = reason
        demo.reviewed_by = admin.id
        demo.reviewed_at = now
        changed.append(demo.id)
    return changed


def review_demonstration(
    *, db: Session, demonstration_id: int, body: schemas.ReviewIn, admin: models.Admin
) -> schemas.ReviewedPublic:
    """Accept or reject one crowd demonstration, with the reason (commits)."""
    reason = _check_review(body)
    demo = get_row(db, models.CrowdDemonstration, demonstration_id, "crowd demonstration")
    before = {"review": demo.review, "reason": demo.review_reason}
    changed = _apply([demo], body.review, reason, admin, utcnow())
    if changed:
        audit.record(
            db=db,
            admin=admin,
            action="demonstration.review",
            target=f"crowd_demonstration:{demo.id}",
            before=before,
            after={"review": body.review, "reason": reason},
        )
    db.commit()
    return schemas.ReviewedPublic(review=body.review, changed=len(changed))


def review_worker(
    *, db: Session, worker_id: int, body: schemas.ReviewIn, admin: models.Admin
) -> schemas.ReviewedPublic:
    """Accept or reject every crowd demonstration of a worker (commits)."""
    reason = _check_review(body)
    get_row(db, models.Worker, worker_id, "worker")
    demos = db.scalars(
        select(models.CrowdDemonstration).where(models.CrowdDemonstration.worker_id == worker_id)
    ).all()
    changed = _apply(demos, body.review, reason, admin, utcnow())
    audit.record(
        db=db,
        admin=admin,
        action="worker.review",
        target=f"worker:{worker_id}",
        after={"review": body.review, "reason": reason, "demonstrations": changed},
    )
    db.commit()
    return schemas.ReviewedPublic(review=body.review, changed=len(changed))


def flag_worker(
    *, db: Session, worker_id: int, body: schemas.FlagIn, admin: models.Admin
) -> models.Worker:
    worker = get_row(db, models.Worker, worker_id, "worker")
    before = {"flagged": worker.flagged, "reason": worker.flag_reason}
    worker.flagged = body.flagged
    worker.flag_reason = (" ".join(body.reason.split()) or None) if body.reason else None
    audit.record(
        db=db,
        admin=admin,
        action="worker.flag",
        target=f"worker:{worker_id}",
        before=before,
        after={"flagged": worker.flagged, "reason": worker.flag_reason},
    )
    db.commit()
    return worker
