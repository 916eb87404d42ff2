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


def clearly_better(
    errors: FloatArray, than: FloatArray, *, alpha: float = 0.05, draws: int = 2000
) -> NDArray[np.bool_]:
    """Which of K candidates' per-task errors (``errors``, (K, T)) lie clearly below
    ``than`` ((T,), the same tasks' errors of the simpler model): a max-T sign-flip test
    (Westfall and Young's single-step method) at level ``alpha``.

    A candidate's statistic is its paired mean improvement over ``than`` in standard
    errors. Under "no better", each task's differences are as likely to have the other
    sign, so flipping the sign of a task's differences (for every candidate at once, which
    keeps their correlation) gives the null; a candidate is clearly better if its
    statistic beats the 1 - ``alpha`` quantile of the *largest* statistic over the K
    candidates in ``draws`` seeded flips. Taking the best of K candidates is what that
    corrects: the best of several noisy inner-CV means is low by chance, and a fixed
    margin such as one standard error lets it through. Fewer than 2 tasks say nothing."""
    diff = np.asarray(than, dtype=np.float64)[None, :] - np.atleast_2d(
        np.asarray(errors, dtype=np.float64)
    )
    count, tasks = diff.shape
    if tasks < 2:
        return np.zeros(count, dtype=bool)
    rng = np.random.default_rng(0)
    largest = np.concatenate(
        [
            _improvement_in_standard_errors(
                rng.choice((-1.0, 1.0), size=(min(200, draws - start), 1, tasks)) * diff
            ).max(axis=1)
            for start in range(0, draws, 200)
        ]
    )
    return _improvement_in_standard_errors(diff) > np.quantile(largest, 1.0 - alpha)


def _improvement_in_standard_errors(diff: FloatArray) -> FloatArray:
    """The mean over the last axis in standard errors of the mean (±inf where the
    differences are all equal and not zero)."""
    mean = diff.mean(axis=-1)
    standard_error = diff.std(axis=-1, ddof=1) / np.sqrt(diff.shape[-1])
    flat = np.where(mean > 0, np.inf, np.where(mean < 0, -np.inf, 0.0))
    return np.where(standard_error > 1e-12, mean / np.maximum(standard_error, 1e-12), flat)
