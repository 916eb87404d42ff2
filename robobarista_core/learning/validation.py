"""Validation inside the training data, always by object (no object on both sides).

Every model that chooses something (hyper-parameters, an epoch count, a weight) on
its training data does it here: :func:`group_folds` (k folds by object) for grid
searches, :func:`inner_split` (a held-out share of the objects) for early stopping,
and :func:`transfer_error`, the score both use: the DTW-MT to the held-out task's
consensus of the trajectory a model would transfer.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.model_selection import GroupKFold, GroupShuffleSplit

from robobarista_core.learning.training_data import TrainingData

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def group_folds(object_ids: Sequence[str], n_folds: int) -> list[tuple[IntArray, IntArray]]:
    """(train, test) item indices of ``n_folds`` folds by object (scikit-learn's
    ``GroupKFold``: every object's items in one test fold, folds of balanced size;
    deterministic). Needs at least ``n_folds`` objects."""
    groups = np.asarray(object_ids)
    splitter = GroupKFold(n_splits=n_folds)
    return [
        (train.astype(np.int64), test.astype(np.int64))
        for train, test in splitter.split(np.zeros((len(groups), 1)), groups=groups)
    ]


@dataclass(frozen=True)
class InnerSplit:
    """Training tasks split by object into a fitting part and a validation part."""

    fit_tasks: IntArray
    val_tasks: IntArray
    fit_pool: IntArray

    @property
    def has_validation(self) -> bool:
        return len(self.val_tasks) > 0 and len(self.fit_pool) > 0


def inner_split(data: TrainingData, fraction: float, seed: int) -> InnerSplit:
    """A seeded split of the training objects: ``fraction`` of them (rounded up) for
    validation (scikit-learn's ``GroupShuffleSplit``); none with fewer than 3 objects."""
    objects = np.array([t.key.object_id for t in data.tasks])
    is_val = np.zeros(len(objects), dtype=bool)
    if fraction > 0 and len(set(objects.tolist())) >= 3:
        splitter = GroupShuffleSplit(n_splits=1, test_size=fraction, random_state=seed)
        _, val = next(splitter.split(np.zeros((len(objects), 1)), groups=objects))
        is_val[val] = True
    fit_tasks = np.flatnonzero(~is_val).astype(np.int64)
    val_tasks = np.flatnonzero(is_val).astype(np.int64)
    fit_pool = np.array([j for j, e in enumerate(data.pool) if not is_val[e.task]], dtype=np.int64)
    return InnerSplit(fit_tasks, val_tasks, fit_pool)


def transfer_error(scores: FloatArray, dtw: FloatArray, clip: float) -> float:
    """Mean DTW-MT, clipped at ``clip``, of the argmax trajectory of each row of ``scores``
    ((Q, P) scores of Q validation tasks against P candidates; ``dtw`` (Q, P) the DTW-MT
    of each candidate to the task's consensus). The clip makes the error follow
    accuracy more than a few wild outliers."""
    best = np.argmax(scores, axis=1)
    chosen = dtw[np.arange(len(best)), best]
    return float(np.mean(np.minimum(chosen, clip)))


def inner_cv_errors(
    data: TrainingData,
    candidates: list[Any],
    train_and_predict: Callable[[Any, IntArray, IntArray], IntArray],
    folds: int,
) -> FloatArray | None:
    """(C, T) the DTW-MT to each task's consensus of what each candidate transfers to it,
    held out in ``folds`` folds by object; None with one candidate or fewer objects than
    folds (nothing to choose, or no inner CV possible).

    ``train_and_predict(candidate, train_tasks, test_tasks)`` returns the predicted pool
    index (into the full pool, among the train tasks' demonstrations) of each test task.
    """
    objects = [t.key.object_id for t in data.tasks]
    if len(candidates) == 1 or len(set(objects)) < folds:
        return None
    splits = group_folds(objects, folds)
    errors = np.zeros((len(candidates), len(objects)))
    for c, candidate in enumerate(candidates):
        for train, test in splits:
            chosen = train_and_predict(candidate, train, test)
            errors[c, test] = data.consensus_to_pool[test, chosen]
    return errors


def select_by_inner_cv(
    data: TrainingData,
    candidates: list[Any],
    train_and_predict: Callable[[Any, IntArray, IntArray], IntArray],
    folds: int,
) -> tuple[Any, list[float]]:
    """The candidate of least inner-CV mean DTW-MT (:func:`inner_cv_errors`), and every
    candidate's mean; the first candidate, and no means, when there is nothing to choose."""
    errors = inner_cv_errors(data, candidates, train_and_predict, folds)
    if errors is None:
        return candidates[0], []
    means = errors.mean(axis=1)
    return candidates[int(np.argmin(means))], means.tolist()


def clearly_better(errors: FloatArray, than: FloatArray) -> bool:
    """Whether per-task ``errors`` are lower than ``than`` (the same tasks) by more than
    one standard error of their paired difference: the one-standard-error rule, which
    keeps the simpler model unless the held-out tasks say clearly otherwise."""
    difference = np.asarray(errors, dtype=np.float64) - np.asarray(than, dtype=np.float64)
    if len(difference) < 2:
        return False
    standard_error = float(difference.std(ddof=1) / np.sqrt(len(difference)))
    return float(difference.mean()) < -standard_error
