"""What every model learns from, prepared once per training set.

For each training (part, instruction) *task* with crowd demonstrations: its
point-cloud features, its crowd consensus τ* (least mean DTW-MT to the rest of
its set), and the DTW-MT from τ* to every trajectory of the candidate *pool*
(all training trajectories). With the noise thresholds of
:class:`NoiseConfig`, a pool trajectory is a positive for a task below
``positive_below`` and a negative above ``negative_above``.

Building this is the expensive part of training (one DTW-MT matrix of
tasks × pool); :func:`prepare` caches it, so that the models of one fold share it.
"""

from __future__ import annotations

import json
import math
import weakref
from dataclasses import asdict, dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from robobarista_core.config import DTWConfig
from robobarista_core.dataset.model import Dataset, Task
from robobarista_core.dtw import consensus_index, dtw_mt_cross, dtw_mt_matrix, pack
from robobarista_core.errors import ConfigError, RobobaristaError
from robobarista_core.learning.features import (
    FeatureConfig,
    Vocabulary,
    point_cloud_features,
    trajectory_feature_matrix,
)
from robobarista_core.trajectory import Trajectory

FloatArray = NDArray[np.float64]
PoolSource = Literal["crowd", "expert"]


class InsufficientDataError(RobobaristaError):
    """The training data lacks what a model needs (labels, experts, demonstrations)."""


@dataclass(frozen=True)
class NoiseConfig:
    """Thresholds of the noise handling on DTW-MT to the consensus τ*.

    Set by an expert in the seed paper (values unpublished); ours are chosen by
    cross-validation on training folds and reported with every result.
    """

    positive_below: float = 8.0
    negative_above: float = 16.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.positive_below) and self.positive_below > 0):
            raise ConfigError(f"positive_below must be > 0, got {self.positive_below}")
        if not self.negative_above >= self.positive_below:
            raise ConfigError(
                f"negative_above ({self.negative_above}) must be >= positive_below "
                f"({self.positive_below})"
            )


@dataclass(frozen=True)
class PoolEntry:
    """One candidate trajectory and where it came from."""

    trajectory: Trajectory
    task: int
    uuid: str


@dataclass
class TrainingData:
    """Tasks, candidate pool, features and DTW-MT targets of one training set.

    Shapes: ``point_features`` (T, 2·cells³), ``language_features`` (T, V),
    ``trajectory_features`` (P, 10·L), ``consensus_to_pool`` (T, P) DTW-MT,
    ``consensus`` (T,) pool index of each task's τ*.
    """

    tasks: list[Task]
    pool: list[PoolEntry]
    vocabulary: Vocabulary
    point_features: FloatArray
    language_features: FloatArray
    trajectory_features: FloatArray
    consensus: NDArray[np.int64]
    consensus_to_pool: FloatArray
    feature_config: FeatureConfig
    dtw_config: DTWConfig
    source: PoolSource
    pool_of_task: list[list[int]] = field(default_factory=list)
    _demonstrations_to_pool: FloatArray | None = field(default=None, repr=False)

    @property
    def pool_trajectories(self) -> list[Trajectory]:
        return [entry.trajectory for entry in self.pool]

    def labels(self, noise: NoiseConfig) -> NDArray[np.int8]:
        """(T, P) noise-handled labels, by DTW-MT to each task's consensus: 1 positive,
        0 negative, −1 neither (ignored in training)."""
        return self.threshold_labels(self.consensus_to_pool, noise)

    def pool_of(self, tasks: NDArray[np.int64]) -> NDArray[np.int64]:
        """Pool indices of the demonstrations of ``tasks``, in pool order."""
        return np.array(sorted(i for t in tasks.tolist() for i in self.pool_of_task[t]), np.int64)

    def demonstrations_to_pool(self) -> FloatArray:
        """(T, P): DTW-MT from each pool trajectory to the *nearest* of the task's own
        demonstrations: the reference of training without noise handling, where every
        demonstration, good or bad, stands for its task (computed once, then kept)."""
        if self._demonstrations_to_pool is None:
            between = dtw_mt_matrix(self.pool_trajectories, self.dtw_config)  # (P, P)
            self._demonstrations_to_pool = np.stack(
                [between[members].min(axis=0) for members in self.pool_of_task]
            )
        return self._demonstrations_to_pool

    @staticmethod
    def threshold_labels(distances: FloatArray, noise: NoiseConfig) -> NDArray[np.int8]:
        """(T, P) labels of distances to a reference: 1 below ``positive_below``, 0 above
        ``negative_above``, −1 between (ignored in training)."""
        out = np.full(distances.shape, -1, dtype=np.int8)
        out[distances < noise.positive_below] = 1
        out[distances > noise.negative_above] = 0
        return out


def _demonstrations(task: Task, source: PoolSource) -> list[tuple[str, Trajectory]]:
    demos = task.crowd if source == "crowd" else task.expert
    return [(d.uuid, d.trajectory) for d in demos]


def build(
    dataset: Dataset,
    *,
    source: PoolSource = "crowd",
    feature_config: FeatureConfig | None = None,
    dtw_config: DTWConfig | None = None,
) -> TrainingData:
    """Prepare the training data of ``dataset`` (no caching; see :func:`prepare`)."""
    feature_config = feature_config or FeatureConfig()
    dtw_config = dtw_config or DTWConfig()
    tasks = [t for t in dataset.tasks() if _demonstrations(t, source)]
    if not tasks:
        raise InsufficientDataError(f"the training data has no {source} demonstrations")
    pool: list[PoolEntry] = []
    pool_of_task: list[list[int]] = []
    consensus = np.zeros(len(tasks), dtype=np.int64)
    for k, task in enumerate(tasks):
        demos = _demonstrations(task, source)
        members = list(range(len(pool), len(pool) + len(demos)))
        pool.extend(PoolEntry(traj, k, uuid) for uuid, traj in demos)
        pool_of_task.append(members)
        within = dtw_mt_matrix([traj for _, traj in demos], dtw_config)
        consensus[k] = members[consensus_index(within)]
    packed_pool = pack([e.trajectory for e in pool], dtw_config)
    packed_consensus = pack([pool[int(i)].trajectory for i in consensus], dtw_config)
    consensus_to_pool = dtw_mt_cross(packed_consensus, packed_pool, dtw_config)
    vocabulary = Vocabulary.fit((t.instruction for t in tasks), feature_config.min_word_count)
    return TrainingData(
        tasks=tasks,
        pool=pool,
        vocabulary=vocabulary,
        point_features=np.stack(
            [point_cloud_features(t.part.points, feature_config) for t in tasks]
        ),
        language_features=np.stack([vocabulary.encode(t.instruction) for t in tasks]),
        trajectory_features=trajectory_feature_matrix([e.trajectory for e in pool], feature_config),
        consensus=consensus,
        consensus_to_pool=consensus_to_pool,
        feature_config=feature_config,
        dtw_config=dtw_config,
        source=source,
        pool_of_task=pool_of_task,
    )


_CACHE: dict[tuple[int, str], tuple[weakref.ref[Dataset], TrainingData]] = {}
_CACHE_SIZE = 4


def prepare(
    dataset: Dataset,
    *,
    source: PoolSource = "crowd",
    feature_config: FeatureConfig | None = None,
    dtw_config: DTWConfig | None = None,
) -> TrainingData:
    """:func:`build`, cached per dataset object and configuration.

    The cache holds the few most recent training sets; a dataset must not be
    changed after it was prepared.
    """
    feature_config = feature_config or FeatureConfig()
    dtw_config = dtw_config or DTWConfig()
    key_config = json.dumps([source, asdict(feature_config), asdict(dtw_config)], sort_keys=True)
    key = (id(dataset), key_config)
    hit = _CACHE.get(key)
    if hit is not None and hit[0]() is dataset:
        return hit[1]
    data = build(dataset, source=source, feature_config=feature_config, dtw_config=dtw_config)
    _CACHE[key] = (weakref.ref(dataset), data)
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    return data
