"""Which trajectory an assignment starts from: never one of another fold.

The rule (DESIGN.md, "Seeding"): an assignment starts from a trajectory the system
already has for *another object of the same fold*, so that 5-fold cross-validation
on the collected data stays valid. When the fold has no other object with a
trajectory yet, it falls back, deterministically, to an expert trajectory of the
same object (hence the same fold); then to a crowd one of the same object; and
only when the object has none either, to a neutral approach trajectory.
An object without a fold is treated as a fold of its own.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

from sqlalchemy import select
from sqlalchemy.orm import Session

from server import models

SeedCase = Literal["other_object_same_fold", "expert_same_object", "crowd_same_object", "default"]
DemoSource = Literal["crowd", "expert"]

#: The neutral start when nothing is known: open gripper 15 cm then 5 cm above the part.
DEFAULT_SEED: list[list[float]] = [
    [0, 0.0, 0.0, 0.15, 0.0, 0.0, 0.0, 1.0],
    [0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0],
]


@dataclass(frozen=True)
class SeedCandidate:
    """A trajectory the system has: of ``object_id`` (in ``fold``), for ``step_id``."""

    source: DemoSource
    demonstration_id: int
    object_id: int
    fold: int | None
    step_id: int | None = None
    part_label: str | None = None


@dataclass(frozen=True)
class SeedChoice:
    case: SeedCase
    candidate: SeedCandidate | None


def _pick(pool: Sequence[SeedCandidate], key: str) -> SeedCandidate:
    ordered = sorted(pool, key=lambda c: (c.source, c.demonstration_id))
    index = int(hashlib.sha256(key.encode()).hexdigest(), 16) % len(ordered)
    return ordered[index]


def seed_trajectory_for(
    *,
    object_id: int,
    fold: int | None,
    step_id: int | None,
    part_label: str | None,
    candidates: Iterable[SeedCandidate],
    key: str,
) -> SeedChoice:
    """The seed of an assignment on ``step_id`` of ``object_id`` (in ``fold``).

    Among trajectories of other objects of the same fold, those of parts with the same
    label come first (similarly operated parts). ``key`` (e.g. worker and step) picks
    one deterministically, so that workers see different seeds. Pure: no database.
    """
    pool = list(candidates)
    if fold is not None:
        others = [c for c in pool if c.fold == fold and c.object_id != object_id]
        if others:
            alike = [c for c in others if part_label is not None and c.part_label == part_label]
            return SeedChoice("other_object_same_fold", _pick(alike or others, key))
    own = [c for c in pool if c.object_id == object_id]
    for source, case in (("expert", "expert_same_object"), ("crowd", "crowd_same_object")):
        mine = [c for c in own if c.source == source]
        if mine:
            same_step = [c for c in mine if c.step_id == step_id]
            return SeedChoice(case, _pick(same_step or mine, key))  # type: ignore[arg-type]
    return SeedChoice("default", None)


def seed_candidates(*, db: Session, folds: set[int], object_ids: set[int]) -> list[SeedCandidate]:
    """Every stored trajectory of objects in ``folds`` or in ``object_ids``.

    Tutorial submissions are left out (they are practice, not data), and so are rejected
    crowd demonstrations.
    """
    fold_or_object = models.Object.fold_id.in_(folds) | models.Object.id.in_(object_ids)
    out: list[SeedCandidate] = []
    crowd = db.execute(
        select(
            models.CrowdDemonstration.id,
            models.Object.id,
            models.Object.fold_id,
            models.CrowdDemonstration.step_id,
            models.Part.label,
        )
        .join(models.Object, models.CrowdDemonstration.object_id == models.Object.id)
        .join(models.Part, models.CrowdDemonstration.part_id == models.Part.id)
        .outerjoin(
            models.Assignment, models.CrowdDemonstration.assignment_id == models.Assignment.id
        )
        .where(fold_or_object)
        .where(models.Assignment.kind.is_(None) | (models.Assignment.kind != "tutorial"))
        .where(models.CrowdDemonstration.review == "accepted")  # a rejected one seeds nothing
    ).all()
    out += [SeedCandidate("crowd", d, o, f, s, label) for d, o, f, s, label in crowd]
    experts = db.execute(
        select(
            models.ExpertDemonstration.id,
            models.Object.id,
            models.Object.fold_id,
            models.ExpertDemonstration.step_id,
            models.Part.label,
        )
        .join(models.Object, models.ExpertDemonstration.object_id == models.Object.id)
        .join(models.Part, models.ExpertDemonstration.part_id == models.Part.id)
        .where(fold_or_object)
    ).all()
    out += [SeedCandidate("expert", d, o, f, s, label) for d, o, f, s, label in experts]
    return out


def seed_waypoints(*, db: Session, choice: SeedChoice) -> list[list[float]]:
    """The JSON rows of the chosen trajectory (the default seed when none)."""
    if choice.candidate is None:
        return [list(row) for row in DEFAULT_SEED]
    row: models.CrowdDemonstration | models.ExpertDemonstration | None
    if choice.candidate.source == "crowd":
        row = db.get(models.CrowdDemonstration, choice.candidate.demonstration_id)
    else:
        row = db.get(models.ExpertDemonstration, choice.candidate.demonstration_id)
    assert row is not None, "a seed candidate names a stored demonstration"
    return [list(r) for r in row.waypoints]
