"""``part-classifier``: classify the part, then copy its nearest neighbour of that class.

The seed paper's second row: a multiclass SVM on point-cloud features (local
shape, curvature histogram, point distribution: :func:`shape_descriptor`)
predicts the part's class (handle, knob, ...); the nearest training part *of that
class* in the same (standardised) feature space gives the trajectory: the crowd
consensus of that training task. It uses no language, which is the point of the
baseline: knowing the class of a part does not say how to operate it.

The SVM is one-vs-rest with an RBF kernel (a bias through a constant added to the
kernel), each binary problem solved by dual coordinate descent (as LIBLINEAR /
LIBSVM without shrinking). ``C`` and the kernel width are chosen by
cross-validation by object inside the training data.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.errors import ConfigError
from robobarista_core.learning.base import ModelConfig, PoolModel, register
from robobarista_core.learning.models.shape_features import (
    object_folds,
    shape_descriptor,
    standardizer,
)
from robobarista_core.learning.training_data import InsufficientDataError, TrainingData, prepare

FloatArray = NDArray[np.float64]


@numba.njit(cache=True, nogil=True)
def _dual_cd(
    K: FloatArray, y: FloatArray, C: float, epochs: int, tol: float, seed: int
) -> FloatArray:  # pragma: no cover - compiled
    """Dual coordinate descent of the hinge-loss SVM with kernel ``K`` (n, n); α (n,)."""
    n = K.shape[0]
    alpha = np.zeros(n)
    grad = -np.ones(n)  # (Qα)_i − 1 with Q_ij = y_i y_j K_ij
    np.random.seed(seed)
    order = np.arange(n)
    for _ in range(epochs):
        np.random.shuffle(order)
        largest = 0.0
        for i in order:
            g = grad[i]
            if alpha[i] <= 0.0:
                pg = min(g, 0.0)
            elif alpha[i] >= C:
                pg = max(g, 0.0)
            else:
                pg = g
            largest = max(largest, abs(pg))
            if pg != 0.0 and K[i, i] > 0.0:
                old = alpha[i]
                new = min(max(old - g / K[i, i], 0.0), C)
                delta = (new - old) * y[i]
                if delta != 0.0:
                    alpha[i] = new
                    for j in range(n):
                        grad[j] += delta * y[j] * K[i, j]
        if largest < tol:
            break
    return alpha


def rbf_kernel(a: FloatArray, b: FloatArray, gamma: float) -> FloatArray:
    """exp(−γ‖a − b‖²) + 1 (the 1 acts as an unregularised-ish bias)."""
    sq = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return np.exp(-gamma * np.maximum(sq, 0.0)) + 1.0


@dataclass
class KernelSVM:
    """One-vs-rest RBF SVM: ``coef`` (classes, n) = α·y per class, ``support`` (n, d)."""

    classes: list[str]
    support: FloatArray
    coef: FloatArray
    gamma: float

    @classmethod
    def fit(cls, X: FloatArray, labels: list[str], C: float, gamma: float, seed: int) -> KernelSVM:
        classes = sorted(set(labels))
        K = rbf_kernel(X, X, gamma)
        coef = np.zeros((len(classes), len(X)))
        label_array = np.array(labels)
        if len(classes) > 1:
            for k, name in enumerate(classes):
                y = np.where(label_array == name, 1.0, -1.0)
                alpha = _dual_cd(K, y, C, 200, 1e-3, seed + k)
                coef[k] = alpha * y
        return cls(classes, X.copy(), coef, gamma)

    def decision(self, X: FloatArray) -> FloatArray:
        """(n, classes) decision values."""
        if len(self.classes) == 1:
            return np.zeros((len(X), 1))
        return np.asarray(rbf_kernel(X, self.support, self.gamma) @ self.coef.T)

    def predict(self, X: FloatArray) -> list[str]:
        # Stable argmax: ties go to the first class in sorted order.
        return [self.classes[int(k)] for k in np.argmax(self.decision(X), axis=1)]


@dataclass(frozen=True)
class PartClassifierConfig(ModelConfig):
    """Grids searched by inner cross-validation by object (``inner_folds`` folds).

    ``gamma_scales`` multiply 1/dimension for the RBF width of standardised features.
    """

    c_grid: tuple[float, ...] = (1.0, 10.0, 100.0)
    gamma_scales: tuple[float, ...] = (0.25, 1.0, 4.0)
    inner_folds: int = 3

    def __post_init__(self) -> None:
        for name in ("c_grid", "gamma_scales"):
            values = getattr(self, name)
            if not values or not all(math.isfinite(v) and v > 0 for v in values):
                raise ConfigError(f"{name} must be a non-empty list of positive numbers")
            object.__setattr__(self, name, tuple(float(v) for v in values))
        if self.inner_folds < 2:
            raise ConfigError(f"inner_folds must be >= 2, got {self.inner_folds}")

    @classmethod
    def quick(cls) -> PartClassifierConfig:
        return cls(c_grid=(10.0,), gamma_scales=(1.0,))


def task_rank_scores(
    task_order: NDArray[np.int64], members_by_task: list[list[int]], pool_size: int
) -> FloatArray:
    """Pool scores from an order of tasks (best first) and each task's members, best
    first: every member of a better task outranks every member of a worse one."""
    scores = np.full(pool_size, -np.inf)
    width = max((len(m) for m in members_by_task), default=1) + 1
    for rank, task in enumerate(task_order.tolist()):
        for position, index in enumerate(members_by_task[task]):
            scores[index] = -float(rank * width + position)
    return scores


def members_best_first(data: TrainingData) -> list[list[int]]:
    """Each task's pool indices: its consensus first, then by mean DTW-MT to the consensus."""
    out = []
    for t, members in enumerate(data.pool_of_task):
        c = int(data.consensus[t])
        rest = sorted((m for m in members if m != c), key=lambda m: data.consensus_to_pool[t, m])
        out.append([c, *rest])
    return out


@register
class PartClassifierModel(PoolModel):
    name = "part-classifier"
    title = "Object part classifier"
    config_class = PartClassifierConfig
    needs_part_labels = True

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.mean_ = np.zeros(0)
        self.std_ = np.ones(0)
        self.task_features_ = np.zeros((0, 0))
        self.task_labels_: list[str] = []
        self.task_members_: list[list[int]] = []
        self.svm_: KernelSVM | None = None
        self.chosen_: dict[str, float] = {}

    def fit(self, train: Dataset) -> PartClassifierModel:
        config = self.config
        assert isinstance(config, PartClassifierConfig)
        data = prepare(train)
        labelled = [k for k, t in enumerate(data.tasks) if t.part.label]
        if not labelled:
            raise InsufficientDataError(
                "part-classifier needs part labels (Part.label); the training data has none"
            )
        raw = np.stack([shape_descriptor(data.tasks[k].part.points) for k in labelled])
        self.mean_, self.std_ = standardizer(raw)
        X = (raw - self.mean_) / self.std_
        labels = [str(data.tasks[k].part.label) for k in labelled]
        objects = [data.tasks[k].key.object_id for k in labelled]
        C, gamma = self._select(X, labels, objects)
        self.chosen_ = {"C": C, "gamma": gamma}
        self.svm_ = KernelSVM.fit(X, labels, C, gamma, config.seed)
        members = members_best_first(data)
        self.task_features_ = X
        self.task_labels_ = labels
        self.task_members_ = [members[k] for k in labelled]
        self.set_pool(data.pool_trajectories, [e.uuid for e in data.pool])
        self.fitted_ = True
        return self

    def _select(self, X: FloatArray, labels: list[str], objects: list[str]) -> tuple[float, float]:
        """(C, γ) of best inner cross-validated class accuracy (first best on ties)."""
        config = self.config
        assert isinstance(config, PartClassifierConfig)
        grid = [
            (c, s / X.shape[1]) for c, s in itertools.product(config.c_grid, config.gamma_scales)
        ]
        n_objects = len(set(objects))
        if len(grid) == 1 or n_objects < config.inner_folds or len(set(labels)) < 2:
            return grid[0]
        folds = object_folds(objects, config.inner_folds)
        label_array = np.array(labels)
        best, best_accuracy = grid[0], -1.0
        for C, gamma in grid:
            correct = 0
            for f in range(config.inner_folds):
                train, test = folds != f, folds == f
                svm = KernelSVM.fit(X[train], list(label_array[train]), C, gamma, config.seed)
                correct += int(np.sum(np.array(svm.predict(X[test])) == label_array[test]))
            accuracy = correct / len(labels)
            if accuracy > best_accuracy + 1e-12:
                best, best_accuracy = (C, gamma), accuracy
        return best

    # -- inference ----------------------------------------------------------------------
    def _features(self, points: PointCloud) -> FloatArray:
        return np.asarray((shape_descriptor(points) - self.mean_) / self.std_)

    def predict_label(self, points: PointCloud) -> str:
        """The predicted part class of a part-frame point cloud."""
        self.check_fitted()
        assert self.svm_ is not None
        return self.svm_.predict(self._features(points)[None, :])[0]

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        assert self.svm_ is not None
        x = self._features(points)
        label = self.svm_.predict(x[None, :])[0]
        distance = np.linalg.norm(self.task_features_ - x, axis=1)
        other_class = np.array([lab != label for lab in self.task_labels_])
        # Tasks of the predicted class first, each group nearest first.
        order = np.lexsort((distance, other_class)).astype(np.int64)
        return task_rank_scores(order, self.task_members_, len(self.pool_))

    # -- persistence ----------------------------------------------------------------------
    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        assert self.svm_ is not None
        state.update(
            classes=self.svm_.classes,
            gamma=self.svm_.gamma,
            task_labels=self.task_labels_,
            task_members=self.task_members_,
            chosen=self.chosen_,
        )
        arrays.update(
            mean=self.mean_,
            std=self.std_,
            task_features=self.task_features_,
            support=self.svm_.support,
            coef=self.svm_.coef,
        )
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        self.mean_ = arrays["mean"]
        self.std_ = arrays["std"]
        self.task_features_ = arrays["task_features"]
        self.task_labels_ = list(state["task_labels"])
        self.task_members_ = [list(m) for m in state["task_members"]]
        self.chosen_ = dict(state["chosen"])
        self.svm_ = KernelSVM(
            list(state["classes"]), arrays["support"], arrays["coef"], float(state["gamma"])
        )
