"""``similarity-random`` and ``similarity-weights``: the models (see the package docstring)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from sklearn.preprocessing import StandardScaler

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig, PoolModel, query_digest
from robobarista_core.learning.features import Vocabulary, l2_rows
from robobarista_core.learning.models.common.shape_features import (
    descriptor_matrix,
    downsample,
    pack_clouds,
    shape_descriptor,
    unpack_clouds,
)
from robobarista_core.learning.models.common.task_transfer import (
    members_best_first,
    task_rank_scores,
)
from robobarista_core.learning.models.similarity.configuration import SimilarityConfig

FloatArray = NDArray[np.float64]


def _cloud(xyz: FloatArray) -> Any:
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(xyz, dtype=np.float64)))


def icp_distance(
    source: FloatArray,
    target: FloatArray,
    target_tree: Any,
    max_distance: float,
    iterations: int,
) -> float:
    """Symmetric mean nearest-neighbour distance (m) after aligning source to target."""
    if len(source) == 0 or len(target) == 0:
        return math.inf
    result = o3d.pipelines.registration.registration_icp(
        _cloud(source),
        _cloud(target),
        max_distance,
        np.eye(4),
        o3d.pipelines.registration.TransformationEstimationPointToPoint(),
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=iterations),
    )
    T = np.asarray(result.transformation)
    moved = source @ T[:3, :3].T + T[:3, 3]
    forward, _ = target_tree.query(moved)
    backward, _ = cKDTree(moved).query(target)
    return 0.5 * (float(np.mean(forward)) + float(np.mean(backward)))


class _SimilarityBase(PoolModel):
    config_class = SimilarityConfig

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.vocabulary_ = Vocabulary(())
        self.mean_ = np.zeros(0)
        self.std_ = np.ones(0)
        self.descriptors_ = np.zeros((0, 0))
        self.bags_ = np.zeros((0, 0))
        self.clouds_: list[FloatArray] = []
        self.trees_: list[Any] = []
        self.members_: list[list[int]] = []
        self.scale_ = 1.0
        self.language_weight_ = 1.0
        self.chosen_: dict[str, Any] = {}

    # -- similarity -----------------------------------------------------------------------
    def _shortlist(self, descriptor: FloatArray, bag: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Descriptor distance (T,) and language cosine (T,) of a query to every task."""
        distance = np.linalg.norm(self.descriptors_ - descriptor, axis=1)
        cosine = self.bags_ @ bag
        return distance, cosine

    def _candidates(self, distance: FloatArray, cosine: FloatArray, exclude: Any) -> list[int]:
        config = self.config
        assert isinstance(config, SimilarityConfig)
        allowed = np.flatnonzero(~exclude)
        by_shape = allowed[np.argsort(distance[allowed], kind="stable")][: config.shortlist]
        by_words = allowed[np.lexsort((distance[allowed], -cosine[allowed]))][: config.shortlist]
        return sorted(set(by_shape.tolist()) | set(by_words.tolist()))

    def _icp_to(self, cloud: FloatArray, tasks: list[int]) -> FloatArray:
        config = self.config
        assert isinstance(config, SimilarityConfig)
        return np.array(
            [
                icp_distance(
                    cloud,
                    self.clouds_[t],
                    self.trees_[t],
                    config.icp_max_distance_m,
                    config.icp_iterations,
                )
                for t in tasks
            ]
        )

    def _downsample(self, xyz: FloatArray) -> FloatArray:
        config = self.config
        assert isinstance(config, SimilarityConfig)
        return downsample(xyz, config.voxel_m, config.max_points)

    def task_similarity(self, points: PointCloud, instruction: str) -> FloatArray:
        """(T,) similarity of the query to every training task (ICP'd ones rank first)."""
        self.check_fitted()
        descriptor = (shape_descriptor(points) - self.mean_) / self.std_
        bag = l2_rows(self.vocabulary_.encode(instruction)[None, :])[0]
        distance, cosine = self._shortlist(descriptor, bag)
        shortlist = self._candidates(distance, cosine, np.zeros(len(distance), dtype=bool))
        icp = self._icp_to(self._downsample(points.xyz), shortlist)
        cheap = self.language_weight_ * cosine - distance / max(float(np.median(distance)), 1e-9)
        # Tasks not ICP'd rank below every ICP'd one, ordered by the cheap score.
        out = cheap - (cheap.max() - cheap.min() + 1.0) - 1e6
        out[shortlist] = self.language_weight_ * cosine[shortlist] - icp / self.scale_
        return out

    # -- training -------------------------------------------------------------------------
    def _fit(self, train: Dataset) -> None:
        config = self.config
        assert isinstance(config, SimilarityConfig)
        data = self.training_data(train)
        raw = descriptor_matrix([t.part.points for t in data.tasks])
        scaler = StandardScaler().fit(raw)
        self.mean_, self.std_ = scaler.mean_, scaler.scale_
        self.descriptors_ = scaler.transform(raw)
        self.vocabulary_ = data.vocabulary
        self.bags_ = l2_rows(data.language_features)
        self.clouds_ = [self._downsample(t.part.points.xyz) for t in data.tasks]
        self.trees_ = [cKDTree(c) for c in self.clouds_]
        self.members_ = members_best_first(data)
        # Leave-object-out: each training task against the tasks of other objects.
        objects = np.array([t.key.object_id for t in data.tasks])
        shortlists, icps, cosines = [], [], []
        for i in range(len(data.tasks)):
            distance, cosine = self._shortlist(self.descriptors_[i], self.bags_[i])
            candidates = self._candidates(distance, cosine, objects == objects[i])
            shortlists.append(candidates)
            icps.append(self._icp_to(self.clouds_[i], candidates))
            cosines.append(cosine[candidates])
        finite = np.concatenate([d[np.isfinite(d)] for d in icps] + [np.zeros(0)])
        self.scale_ = max(float(np.median(finite)), 1e-6) if len(finite) else 1.0
        errors = []
        consensus_dtw = data.consensus_to_pool[:, data.consensus]  # (T, T) τ*_i vs τ*_j
        for w in config.language_weights:
            total, counted = 0.0, 0
            for i, candidates in enumerate(shortlists):
                if not candidates:
                    continue
                best = candidates[int(np.argmax(w * cosines[i] - icps[i] / self.scale_))]
                total += float(consensus_dtw[i, best])
                counted += 1
            errors.append(total / max(counted, 1))
        self.language_weight_ = config.language_weights[int(np.argmin(errors))]
        self.chosen_ = {
            "language_weight": self.language_weight_,
            "icp_scale_m": self.scale_,
            "inner_cv_dtw": errors,
        }
        self.set_pool(data.pool_trajectories, [e.uuid for e in data.pool])

    # -- persistence ------------------------------------------------------------------------
    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        cloud_data, cloud_offsets = pack_clouds(self.clouds_)
        state.update(
            vocabulary=list(self.vocabulary_.words),
            members=self.members_,
            scale=self.scale_,
            language_weight=self.language_weight_,
            chosen=self.chosen_,
        )
        arrays.update(
            mean=self.mean_,
            std=self.std_,
            descriptors=self.descriptors_,
            bags=self.bags_,
            cloud_data=cloud_data,
            cloud_offsets=cloud_offsets,
        )
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        self.vocabulary_ = Vocabulary(tuple(state["vocabulary"]))
        self.members_ = [list(m) for m in state["members"]]
        self.scale_ = float(state["scale"])
        self.language_weight_ = float(state["language_weight"])
        self.chosen_ = dict(state["chosen"])
        self.mean_ = arrays["mean"]
        self.std_ = arrays["std"]
        self.descriptors_ = arrays["descriptors"]
        self.bags_ = arrays["bags"]
        self.clouds_ = unpack_clouds(arrays["cloud_data"], arrays["cloud_offsets"])
        self.trees_ = [cKDTree(c) for c in self.clouds_]


class SimilarityRandomModel(_SimilarityBase):
    name = "similarity-random"
    title = "Similarity + random"

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        similarity = self.task_similarity(points, instruction)
        digest = query_digest(points, self.vocabulary_.encode(instruction))
        rng = np.random.default_rng([self.config.seed, digest])
        members = [[m[k] for k in rng.permutation(len(m))] for m in self.members_]
        order = np.argsort(-similarity, kind="stable").astype(np.int64)
        return task_rank_scores(order, members, len(self.pool_))


class SimilarityWeightsModel(_SimilarityBase):
    name = "similarity-weights"
    title = "Similarity + weights"

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        similarity = self.task_similarity(points, instruction)
        order = np.argsort(-similarity, kind="stable").astype(np.int64)
        return task_rank_scores(order, self.members_, len(self.pool_))
