"""Objects in folds: set by hand or balanced by demonstrations, never across seeds.

The cross-fold rule (DESIGN.md, "Seeding"): an assignment starts from a trajectory of
another object *of the same fold*. Once such a seed was served, the two objects' folds
are tied: moving either would leave a stored seed that crossed folds. So an object
whose assignments were seeded by another object, or whose trajectories seeded
another's, keeps its fold (:func:`pinned_objects`); every other object can move.
"""

from __future__ import annotations

from collections import defaultdict

from sqlalchemy import ColumnElement, func, select
from sqlalchemy.orm import Session

from server import models, schemas
from server.errors import ConflictError
from server.services import audit
from server.services.rows import get_row

#: Folds used when the database has none yet (5-fold cross-validation by object).
DEFAULT_FOLDS = (1, 2, 3, 4, 5)


def not_practice() -> ColumnElement[bool]:
    """Crowd demonstrations that count: imported ones and task submissions, not the
    tutorial's practice (use with an outer join of the demonstration's assignment)."""
    return models.Assignment.kind.is_(None) | (models.Assignment.kind != "tutorial")


def crowd_counts(*, db: Session) -> dict[int, int]:
    """Accepted crowd demonstrations (practice left out) per object id."""
    rows = db.execute(
        select(models.CrowdDemonstration.object_id, func.count())
        .outerjoin(
            models.Assignment, models.CrowdDemonstration.assignment_id == models.Assignment.id
        )
        .where(not_practice(), models.CrowdDemonstration.review == "accepted")
        .group_by(models.CrowdDemonstration.object_id)
    ).all()
    return {int(o): int(n) for o, n in rows}


def crossed_seeds(*, db: Session) -> list[tuple[int, int]]:
    """(object of the assignment, object of its seed) for every stored seed that came
    from another object; both must stay in one fold."""
    step_object = (
        select(models.ManualStep.id.label("step_id"), models.Manual.object_id.label("object_id"))
        .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
        .subquery()
    )
    pairs: list[tuple[int, int]] = []
    tables: tuple[tuple[str, type[models.CrowdDemonstration | models.ExpertDemonstration]], ...]
    tables = (("crowd", models.CrowdDemonstration), ("expert", models.ExpertDemonstration))
    for source, table in tables:
        seed = table
        rows = db.execute(
            select(step_object.c.object_id, seed.object_id)
            .select_from(models.Assignment)
            .join(step_object, models.Assignment.step_id == step_object.c.step_id)
            .join(seed, models.Assignment.seed_demonstration_id == seed.id)
            .where(models.Assignment.seed_source == source)
            .where(step_object.c.object_id != seed.object_id)
            .distinct()
        ).all()
        pairs += [(int(a), int(b)) for a, b in rows]
    return pairs


def pinned_objects(*, db: Session) -> dict[int, set[int]]:
    """Object id → the other objects its seeds crossed with (only objects that have any)."""
    pinned: dict[int, set[int]] = defaultdict(set)
    for a, b in crossed_seeds(db=db):
        pinned[a].add(b)
        pinned[b].add(a)
    return dict(pinned)


def _ensure_fold(db: Session, fold: int) -> None:
    if db.get(models.Fold, fold) is None:
        db.add(models.Fold(id=fold))
        db.flush()


def set_fold(
    *, db: Session, object_id: int, fold: int | None, admin: models.Admin | None
) -> models.Object:
    """Put an object in ``fold`` (None: no fold) unless its seeds crossed (commits)."""
    obj = get_row(db, models.Object, object_id, "object")
    if obj.fold_id == fold:
        return obj
    others = pinned_objects(db=db).get(object_id)
    if others:
        names = db.scalars(
            select(models.Object.name)
            .where(models.Object.id.in_(others))
            .order_by(models.Object.name)
        ).all()
        raise ConflictError(
            f"{obj.name} stays in fold {obj.fold_id}: seeds already crossed between it and "
            f"{', '.join(names)}; moving it would seed one fold from another"
        )
    if fold is not None:
        _ensure_fold(db, fold)
    audit.record(
        db=db,
        admin=admin,
        action="object.fold",
        target=f"object:{object_id}",
        before={"fold": obj.fold_id},
        after={"fold": fold},
    )
    obj.fold_id = fold
    obj.fold_position = None
    db.commit()
    return obj


def balance_folds(
    *, db: Session, only_unassigned: bool, admin: models.Admin | None
) -> list[schemas.FoldMove]:
    """Place objects so that folds hold about as many accepted crowd demonstrations each
    (commits). Objects that are pinned, and with ``only_unassigned`` those with a fold
    already, stay; the others go, heaviest first, to the fold with the fewest
    demonstrations (then the fewest objects, then the lowest id)."""
    folds = list(db.scalars(select(models.Fold.id).order_by(models.Fold.id))) or list(DEFAULT_FOLDS)
    for fold in folds:
        _ensure_fold(db, fold)
    weights = crowd_counts(db=db)
    pinned = pinned_objects(db=db)
    objects = db.scalars(select(models.Object).order_by(models.Object.position)).all()
    load = {f: 0 for f in folds}
    count = {f: 0 for f in folds}
    movable = []
    for obj in objects:
        stays = obj.id in pinned or (only_unassigned and obj.fold_id is not None)
        if stays and obj.fold_id is not None:
            load[obj.fold_id] = load.get(obj.fold_id, 0) + weights.get(obj.id, 0)
            count[obj.fold_id] = count.get(obj.fold_id, 0) + 1
        elif not stays:
            movable.append(obj)
    movable.sort(key=lambda o: (-weights.get(o.id, 0), o.position, o.id))
    moves = []
    for obj in movable:
        target = min(folds, key=lambda f: (load[f], count[f], f))
        load[target] += weights.get(obj.id, 0)
        count[target] += 1
        if obj.fold_id != target:
            moves.append(
                schemas.FoldMove(
                    object_id=obj.id, object=obj.name, before=obj.fold_id, after=target
                )
            )
            obj.fold_id = target
            obj.fold_position = None
    audit.record(
        db=db,
        admin=admin,
        action="folds.balance",
        target="folds",
        before={"only_unassigned": only_unassigned},
        after={"moves": [[m.object_id, m.before, m.after] for m in moves]},
    )
    db.commit()
    return moves
