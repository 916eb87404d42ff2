"""Aggregate statistics of a dataset, and those of the real crowd data they are calibrated to.

The real figures were measured on held-out real crowd data of the original study
(122 objects, 244 parts, 1225 crowd demonstrations, 5 folds by object), with this
project's DTW-MT on smooth trajectories (see DESIGN.md, "Real crowd data, in
aggregate"). :func:`statistics` measures the same figures on any dataset, so that the
synthetic generator can be held to them (tests/core/test_synth_calibration.py) and a
new dataset can be compared with both.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from robobarista_core.config import DTWConfig
from robobarista_core.dataset.model import Dataset, Task
from robobarista_core.dtw import consensus_index, dtw_mt_cross, dtw_mt_matrix, dtw_mt_paired, pack
from robobarista_core.learning.features import (
    FeatureConfig,
    Vocabulary,
    l2_rows,
    part_grid,
    tokenize,
)
from robobarista_core.trajectory import Trajectory

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CrowdStatistics:
    """What the crowd's trajectories look like, in DTW-MT (accuracy threshold 10)."""

    random_pair_mean: float
    random_pair_below: float  # fraction of random pairs of demonstrations below 10
    same_task_median: float
    same_task_mean: float
    same_task_below: float  # fraction of same-task pairs below 10
    demonstrations_per_task: float
    gripper_changes_per_demonstration: float
    other_fold_consensus_within: float  # fraction of tasks with a near consensus elsewhere


@dataclass(frozen=True)
class TransferStatistics:
    """Accuracy (DTW-MT < 10 to the test task's crowd consensus; mean over the folds by
    object) of copying the consensus of the most similar training task, by cosine of the
    bag of words, of the 2.5 cm occupancy grid, or their sum; and of the best training
    task (an upper bound of any transfer of a training consensus)."""

    nearest_neighbour: float
    language_alone: float
    grid_alone: float
    best_possible: float


@dataclass(frozen=True)
class LanguageStatistics:
    """What the manuals' instructions look like, in content words (:func:`tokenize`)."""

    content_words: int  # distinct content words over all instructions
    content_words_per_instruction: float
    same_bag_in_other_fold: float  # fraction with an identical bag of words elsewhere


#: The real crowd data's figures (DESIGN.md).
REAL_CROWD = CrowdStatistics(
    random_pair_mean=29.7,
    random_pair_below=0.103,
    same_task_median=7.2,
    same_task_mean=8.0,
    same_task_below=0.68,
    demonstrations_per_task=5.0,
    gripper_changes_per_demonstration=0.77,
    other_fold_consensus_within=0.95,
)
REAL_TRANSFER = TransferStatistics(
    nearest_neighbour=0.60,
    language_alone=0.50,
    grid_alone=0.23,
    best_possible=0.93,
)
REAL_LANGUAGE = LanguageStatistics(
    content_words=220,
    content_words_per_instruction=8.3,
    same_bag_in_other_fold=0.20,
)


def crowd_tasks(dataset: Dataset) -> list[Task]:
    """Tasks with at least two crowd demonstrations (those a consensus exists for)."""
    return [t for t in dataset.tasks() if len(t.crowd) >= 2]


def task_consensus(task: Task, config: DTWConfig) -> Trajectory:
    trajectories = [d.trajectory for d in task.crowd]
    return trajectories[consensus_index(dtw_mt_matrix(trajectories, config))]


def gripper_changes(trajectory: Trajectory) -> int:
    """How often the gripper state changes along the trajectory."""
    return int(np.count_nonzero(np.diff(trajectory.gripper.astype(np.int64))))


def crowd_statistics(
    dataset: Dataset,
    config: DTWConfig | None = None,
    *,
    random_pairs: int = 4000,
    seed: int = 0,
) -> CrowdStatistics:
    """The crowd figures of ``dataset`` (``random_pairs`` sampled pairs, seeded)."""
    config = config or DTWConfig()
    threshold = config.accuracy_threshold
    tasks = crowd_tasks(dataset)
    demos = [d.trajectory for t in dataset.tasks() for d in t.crowd]
    rng = np.random.default_rng(seed)
    a = rng.integers(len(demos), size=random_pairs)
    b = (a + rng.integers(1, len(demos), size=random_pairs)) % len(demos)  # never a == b
    random_dtw = dtw_mt_paired(
        pack([demos[i] for i in a], config), pack([demos[i] for i in b], config), config
    )
    within = np.concatenate(
        [
            dtw_mt_matrix([d.trajectory for d in t.crowd], config)[
                np.triu_indices(len(t.crowd), k=1)
            ]
            for t in tasks
        ]
    )
    consensus = [task_consensus(t, config) for t in tasks]
    folds = np.array([dataset.folds.get(t.key.object_id, 0) for t in tasks])
    packed = pack(consensus, config)
    cross = dtw_mt_cross(packed, packed, config)
    other_fold = folds[:, None] != folds[None, :]
    nearest = np.where(other_fold, cross, np.inf).min(axis=1)
    return CrowdStatistics(
        random_pair_mean=float(random_dtw.mean()),
        random_pair_below=float(np.mean(random_dtw < threshold)),
        same_task_median=float(np.median(within)),
        same_task_mean=float(within.mean()),
        same_task_below=float(np.mean(within < threshold)),
        demonstrations_per_task=float(np.mean([len(t.crowd) for t in dataset.tasks()])),
        gripper_changes_per_demonstration=float(np.mean([gripper_changes(d) for d in demos])),
        other_fold_consensus_within=float(np.mean(nearest < threshold)),
    )


def language_statistics(dataset: Dataset) -> LanguageStatistics:
    """The language figures of ``dataset``'s instructions (one per task)."""
    tasks = dataset.tasks()
    words = [tokenize(t.instruction) for t in tasks]
    bags = [frozenset(Counter(w).items()) for w in words]
    folds_of_bag: dict[frozenset[tuple[str, int]], set[int]] = {}
    for task, bag in zip(tasks, bags, strict=True):
        folds_of_bag.setdefault(bag, set()).add(dataset.folds.get(task.key.object_id, 0))
    shared = [
        len(folds_of_bag[bag] - {dataset.folds.get(task.key.object_id, 0)}) > 0
        for task, bag in zip(tasks, bags, strict=True)
    ]
    return LanguageStatistics(
        content_words=len({w for ws in words for w in ws}),
        content_words_per_instruction=float(np.mean([len(ws) for ws in words])),
        same_bag_in_other_fold=float(np.mean(shared)),
    )


def transfer_statistics(
    dataset: Dataset, config: DTWConfig | None = None, features: FeatureConfig | None = None
) -> TransferStatistics:
    """The plain nearest-neighbour transfers of ``dataset``, cross-validated by object."""
    config = config or DTWConfig()
    features = features or FeatureConfig()
    tasks = [t for t in dataset.tasks() if t.crowd]
    consensus = [
        task_consensus(t, config) if len(t.crowd) > 1 else t.crowd[0].trajectory for t in tasks
    ]
    folds = np.array([dataset.folds.get(t.key.object_id, 0) for t in tasks])
    grids = l2_rows(
        np.stack(
            [part_grid(t.part.points, features.grid_cells, features.coarse_cell_m) for t in tasks]
        )
    )
    packed = pack(consensus, config)
    between = dtw_mt_cross(packed, packed, config) < config.accuracy_threshold  # (T, T)
    scores: dict[str, list[float]] = {"nn": [], "language": [], "grid": [], "best": []}
    for fold in np.unique(folds).tolist():
        test, train = np.flatnonzero(folds == fold), np.flatnonzero(folds != fold)
        if not len(test) or not len(train):
            continue
        vocabulary = Vocabulary.fit(tasks[i].instruction for i in train)
        bags = l2_rows(np.stack([vocabulary.encode(t.instruction) for t in tasks]))
        language = bags[test] @ bags[train].T
        grid = grids[test] @ grids[train].T
        hits = between[np.ix_(test, train)]
        for key, similarity in (("nn", language + grid), ("language", language), ("grid", grid)):
            chosen = np.argmax(similarity, axis=1)  # ties: the first training task
            scores[key].append(float(hits[np.arange(len(test)), chosen].mean()))
        scores["best"].append(float(hits.any(axis=1).mean()))
    return TransferStatistics(
        nearest_neighbour=float(np.mean(scores["nn"])),
        language_alone=float(np.mean(scores["language"])),
        grid_alone=float(np.mean(scores["grid"])),
        best_possible=float(np.mean(scores["best"])),
    )


def statistics(dataset: Dataset, config: DTWConfig | None = None) -> dict[str, dict[str, float]]:
    """Every figure of ``dataset`` beside the real one, as JSON-able dicts."""
    return {
        "crowd": asdict(crowd_statistics(dataset, config)),
        "real_crowd": asdict(REAL_CROWD),
        "transfer": asdict(transfer_statistics(dataset, config)),
        "real_transfer": asdict(REAL_TRANSFER),
        "language": asdict(language_statistics(dataset)),
        "real_language": asdict(REAL_LANGUAGE),
    }
