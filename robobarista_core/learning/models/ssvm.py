"""``ssvm``: a structured SVM over the trajectory pool, trained with DTW-MT as its loss.

Joint feature map φ(p, l, τ) = x(p, l) ⊗ ψ(τ), the outer product of a query vector
x = [point-cloud descriptor (standardised, /√d), bag of words (unit length), 1] and
a trajectory vector ψ = [the first principal components of the standardised
length-normalised trajectory features, 1];
so w·φ = xᵀ W ψ, which covers every pairwise product of query and trajectory
features, a trajectory prior (x's constant) and a query-only part (ψ's constant, which
cancels in the argmax).

Training: margin-rescaled n-slack SSVM (Tsochantaridis et al.), the ground truth of a
task its crowd consensus τ*, Δ(τ*, τ) the DTW-MT of ``consensus_to_pool`` (divided by
``loss_scale``), minimised in the primal by full-batch subgradient descent
(Pegasos-style steps 1/(λ(t + t₀)), iterate averaging over the second half) with
exact loss-augmented inference over the whole pool. λ is chosen by cross-validation
by object inside the training data (mean DTW-MT of the inner held-out predictions).
Inference: argmax over pool trajectories of w·φ.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.errors import ConfigError
from robobarista_core.learning.base import ModelConfig, PoolModel, register
from robobarista_core.learning.features import Vocabulary
from robobarista_core.learning.models.shape_features import (
    descriptor_matrix,
    l2_rows,
    object_folds,
    shape_descriptor,
    standardizer,
)
from robobarista_core.learning.training_data import TrainingData, prepare

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SSVMConfig(ModelConfig):
    """``lambdas``: the regularisation grid searched by ``inner_folds``-fold CV by object."""

    lambdas: tuple[float, ...] = (1e-3, 1e-2, 1e-1)
    iterations: int = 200
    trajectory_components: int = 32
    loss_scale: float = 10.0
    inner_folds: int = 3

    def __post_init__(self) -> None:
        if not self.lambdas or not all(math.isfinite(v) and v > 0 for v in self.lambdas):
            raise ConfigError("lambdas must be a non-empty list of positive numbers")
        object.__setattr__(self, "lambdas", tuple(float(v) for v in self.lambdas))
        if self.iterations < 1:
            raise ConfigError(f"iterations must be >= 1, got {self.iterations}")
        if self.trajectory_components < 1:
            raise ConfigError(
                f"trajectory_components must be >= 1, got {self.trajectory_components}"
            )
        if not (math.isfinite(self.loss_scale) and self.loss_scale > 0):
            raise ConfigError(f"loss_scale must be > 0, got {self.loss_scale}")
        if self.inner_folds < 2:
            raise ConfigError(f"inner_folds must be >= 2, got {self.inner_folds}")

    @classmethod
    def quick(cls) -> SSVMConfig:
        return cls(lambdas=(1e-2,), iterations=60)


@dataclass
class QueryEncoder:
    """x(p, l): standardised shape descriptor /√d, unit bag of words, a constant 1."""

    vocabulary: Vocabulary
    mean: FloatArray
    std: FloatArray

    @classmethod
    def fit(cls, data: TrainingData) -> tuple[QueryEncoder, FloatArray]:
        raw = descriptor_matrix([t.part.points for t in data.tasks])
        mean, std = standardizer(raw)
        encoder = cls(data.vocabulary, mean, std)
        return encoder, encoder.combine(raw, data.language_features)

    def combine(self, descriptors: FloatArray, bags: FloatArray) -> FloatArray:
        shape = (descriptors - self.mean) / self.std / math.sqrt(descriptors.shape[1])
        ones = np.ones((len(shape), 1))
        return np.concatenate([shape, l2_rows(bags), ones], axis=1)

    def encode(self, points: PointCloud, instruction: str) -> FloatArray:
        descriptor = shape_descriptor(points)[None, :]
        return self.combine(descriptor, self.vocabulary.encode(instruction)[None, :])[0]


def trajectory_vectors(data: TrainingData, components: int) -> FloatArray:
    """ψ of every pool trajectory (P, components + 1): the first principal components of
    the standardised length-normalised trajectory features, scaled to unit mean square
    norm, and a constant 1."""
    raw = data.trajectory_features
    mean, std = standardizer(raw)
    z = (raw - mean) / std
    _, _, vt = np.linalg.svd(z, full_matrices=False)
    # Sign convention: the largest entry of each component is positive (deterministic).
    signs = np.sign(vt[np.arange(len(vt)), np.argmax(np.abs(vt), axis=1)])
    basis = (vt * signs[:, None])[:components].T
    psi = z @ basis
    psi /= math.sqrt(max(float((psi**2).sum(1).mean()), 1e-12))
    return np.concatenate([psi, np.ones((len(psi), 1))], axis=1)


def train_bilinear_ssvm(
    X: FloatArray,
    Psi: FloatArray,
    truth: NDArray[np.int64],
    loss: FloatArray,
    lam: float,
    iterations: int,
) -> FloatArray:
    """W (dx, dψ) minimising λ/2‖W‖² + mean_i max_j [Δ_ij + x_iᵀWψ_j] − x_iᵀWψ_{y_i}.

    ``loss`` (n, P) is Δ, already scaled; ``truth`` (n,) the pool index of each y_i.
    """
    n = len(X)
    W = np.zeros((X.shape[1], Psi.shape[1]))
    average = np.zeros_like(W)
    counted = 0
    t0 = 1.0 / lam  # first step 1/(λ(1 + t0)) ≈ 1
    psi_truth = Psi[truth]
    for t in range(1, iterations + 1):
        scores = (X @ W) @ Psi.T + loss
        worst = np.argmax(scores, axis=1)
        gradient = X.T @ (Psi[worst] - psi_truth) / n
        step = 1.0 / (lam * (t + t0))
        W *= 1.0 - step * lam
        W -= step * gradient
        if t > iterations // 2:
            average += W
            counted += 1
    return average / max(counted, 1)


def restricted(data: TrainingData, tasks: NDArray[np.int64]) -> NDArray[np.int64]:
    """Pool indices of the demonstrations of ``tasks``."""
    return np.array(sorted(i for t in tasks.tolist() for i in data.pool_of_task[t]), np.int64)


def select_by_inner_cv(
    data: TrainingData,
    candidates: list[Any],
    train_and_predict: Callable[[Any, NDArray[np.int64], NDArray[np.int64]], NDArray[np.int64]],
    folds: int,
) -> tuple[Any, list[float]]:
    """The candidate of least inner-CV mean DTW-MT, and every candidate's value.

    ``train_and_predict(candidate, train_tasks, test_tasks)`` returns the predicted pool
    index (into the full pool, among the train tasks' demonstrations) of each test task.
    """
    objects = [t.key.object_id for t in data.tasks]
    if len(candidates) == 1 or len(set(objects)) < folds:
        return candidates[0], []
    fold_of = object_folds(objects, folds)
    errors = []
    for candidate in candidates:
        total = 0.0
        for f in range(folds):
            train = np.flatnonzero(fold_of != f)
            test = np.flatnonzero(fold_of == f)
            chosen = train_and_predict(candidate, train, test)
            total += float(data.consensus_to_pool[test, chosen].sum())
        errors.append(total / len(objects))
    return candidates[int(np.argmin(errors))], errors


@register
class SSVMModel(PoolModel):
    name = "ssvm"
    title = "Structured SVM"
    config_class = SSVMConfig

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.encoder_: QueryEncoder | None = None
        self.psi_ = np.zeros((0, 0))
        self.W_ = np.zeros((0, 0))
        self.chosen_: dict[str, Any] = {}

    def fit(self, train: Dataset) -> SSVMModel:
        config = self.config
        assert isinstance(config, SSVMConfig)
        data = prepare(train)
        self.encoder_, X = QueryEncoder.fit(data)
        Psi = trajectory_vectors(data, config.trajectory_components)
        loss = data.consensus_to_pool / config.loss_scale

        def train_and_predict(
            lam: float, tr: NDArray[np.int64], te: NDArray[np.int64]
        ) -> NDArray[np.int64]:
            pool = restricted(data, tr)
            truth = np.searchsorted(pool, data.consensus[tr])
            W = train_bilinear_ssvm(
                X[tr], Psi[pool], truth, loss[np.ix_(tr, pool)], lam, config.iterations
            )
            return pool[np.argmax(X[te] @ W @ Psi[pool].T, axis=1)]

        lam, errors = select_by_inner_cv(
            data, list(config.lambdas), train_and_predict, config.inner_folds
        )
        self.chosen_ = {"lambda": lam, "inner_cv_dtw": errors}
        self.W_ = train_bilinear_ssvm(X, Psi, data.consensus, loss, lam, config.iterations)
        self.psi_ = Psi
        self.set_pool(data.pool_trajectories, [e.uuid for e in data.pool])
        self.fitted_ = True
        return self

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        assert self.encoder_ is not None
        x = self.encoder_.encode(points, instruction)
        return np.asarray((x @ self.W_) @ self.psi_.T)

    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        assert self.encoder_ is not None
        state.update(vocabulary=list(self.encoder_.vocabulary.words), chosen=self.chosen_)
        arrays.update(
            shape_mean=self.encoder_.mean, shape_std=self.encoder_.std, psi=self.psi_, W=self.W_
        )
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        self.encoder_ = QueryEncoder(
            Vocabulary(tuple(state["vocabulary"])), arrays["shape_mean"], arrays["shape_std"]
        )
        self.psi_ = arrays["psi"]
        self.W_ = arrays["W"]
        self.chosen_ = dict(state["chosen"])
