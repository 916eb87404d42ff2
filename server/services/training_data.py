"""What a model learns from, read from the database as a core :class:`Dataset`.

Training data are the accepted crowd demonstrations (never rejected ones, never the
tutorial's practice), and the expert demonstrations for models that learn from
experts, with every object's parts, manuals and fold. The *record* of a training set
lists exactly which demonstrations it holds (their ids, and a SHA-256 of them), so
that a model version says what it was trained on and the promotion guard can train
the same recipe on the same data again, fold by fold.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

from sqlalchemy.orm import Session

from robobarista_core.dataset.model import Dataset
from robobarista_core.learning import model_class
from server.blobstore import BlobStore
from server.services.datasets import Exported, export_selection


@dataclass(frozen=True)
class TrainingSet:
    dataset: Dataset
    record: dict[str, Any]


def uses_experts(model_name: str) -> bool:
    """Whether the model learns from expert demonstrations (else they are left out)."""
    return model_class(model_name).needs_experts


def ids_digest(crowd_ids: list[int], expert_ids: list[int]) -> str:
    """SHA-256 of the sorted demonstration ids: equal digests, equal training sets."""
    text = json.dumps({"crowd": sorted(crowd_ids), "expert": sorted(expert_ids)})
    return hashlib.sha256(text.encode()).hexdigest()


def _training_set(exported: Exported) -> TrainingSet:
    dataset = exported.dataset
    tasks = [t for t in dataset.tasks() if t.crowd or t.expert]
    record = {
        "crowd_ids": sorted(exported.crowd_ids),
        "expert_ids": sorted(exported.expert_ids),
        "ids_sha256": ids_digest(exported.crowd_ids, exported.expert_ids),
        "crowd_demonstrations": len(exported.crowd_ids),
        "expert_demonstrations": len(exported.expert_ids),
        "objects": len(dataset.objects),
        "tasks": len(tasks),
        "folds": {str(f): len(dataset.objects_in_fold(f)) for f in dataset.fold_ids},
        "skipped": exported.skipped,
    }
    return TrainingSet(dataset, record)


def current_training_set(*, db: Session, blobs: BlobStore, model_name: str) -> TrainingSet:
    """Today's training data for ``model_name``: accepted crowd demonstrations, and the
    expert ones if the model learns from experts."""
    exported = export_selection(
        db=db, blobs=blobs, experts=uses_experts(model_name), trainable_only=True
    )
    return _training_set(exported)


def recorded_training_set(*, db: Session, blobs: BlobStore, record: dict[str, Any]) -> TrainingSet:
    """The training set of a record: exactly its demonstrations (whatever their review
    today; demonstrations are never edited). Ids that are gone are left out, and the
    record returned says how many it holds."""
    exported = export_selection(
        db=db,
        blobs=blobs,
        crowd_ids=record.get("crowd_ids", []),
        experts=record.get("expert_ids", []),
        trainable_only=True,
    )
    return _training_set(exported)


def evaluation_dataset(*, db: Session, blobs: BlobStore) -> Dataset:
    """Today's data to test against: accepted crowd demonstrations (for the consensus)
    and every expert demonstration (the ground truth where one exists), those that
    cannot be learnt from left out."""
    return export_selection(db=db, blobs=blobs, trainable_only=True).dataset
