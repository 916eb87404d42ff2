"""``ssvm``: the joint feature map and the model (see the package docstring)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig, ModelFileError, PoolModel
from robobarista_core.learning.features import Vocabulary, l2_rows
from robobarista_core.learning.models.common.shape_features import (
    descriptor_matrix,
    shape_descriptor,
)
from robobarista_core.learning.models.ssvm.configuration import SSVMConfig
from robobarista_core.learning.models.ssvm.training import train_bilinear_ssvm
from robobarista_core.learning.training_data import TrainingData
from robobarista_core.learning.validation import select_by_inner_cv

FloatArray = NDArray[np.float64]


@dataclass
class QueryEncoder:
    """x(p, l): standardised shape descriptor /√d, unit bag of words, a constant 1."""

    vocabulary: Vocabulary
    mean: FloatArray
    std: FloatArray

    @classmethod
    def fit(cls, data: TrainingData) -> tuple[QueryEncoder, FloatArray]:
        raw = descriptor_matrix([t.part.points for t in data.tasks])
        scaler = StandardScaler().fit(raw)
        encoder = cls(data.vocabulary, scaler.mean_, scaler.scale_)
        return encoder, encoder.combine(raw, data.language_features)

    def combine(self, descriptors: FloatArray, bags: FloatArray) -> FloatArray:
        shape = (descriptors - self.mean) / self.std / math.sqrt(descriptors.shape[1])
        ones = np.ones((len(shape), 1))
        return np.concatenate([shape, l2_rows(bags), ones], axis=1)

    def encode(self, points: PointCloud, instruction: str) -> FloatArray:
        descriptor = shape_descriptor(points)[None, :]
        return self.combine(descriptor, self.vocabulary.encode(instruction)[None, :])[0]

    def state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        return {"vocabulary": list(self.vocabulary.words)}, {
            "shape_mean": self.mean,
            "shape_std": self.std,
        }

    @classmethod
    def from_state(cls, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> QueryEncoder:
        return cls(
            Vocabulary(tuple(str(w) for w in state["vocabulary"])),
            arrays["shape_mean"],
            arrays["shape_std"],
        )


def trajectory_vectors(data: TrainingData, components: int) -> FloatArray:
    """ψ of every pool trajectory (P, components + 1): the first principal components
    (scikit-learn's ``PCA``, signs fixed so that each component's largest loading is
    positive) of the standardised length-normalised trajectory features, scaled to unit
    mean square norm, and a constant 1."""
    z = StandardScaler().fit_transform(data.trajectory_features)
    pca = PCA(n_components=min(components, *z.shape), svd_solver="full")
    psi = pca.fit_transform(z)
    psi /= math.sqrt(max(float((psi**2).sum(1).mean()), 1e-12))
    return np.concatenate([psi, np.ones((len(psi), 1))], axis=1)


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

    def _fit(self, train: Dataset) -> None:
        config = self.config
        assert isinstance(config, SSVMConfig)
        data = self.training_data(train)
        self.encoder_, X = QueryEncoder.fit(data)
        Psi = trajectory_vectors(data, config.trajectory_components)
        loss = data.consensus_to_pool / config.loss_scale

        def train_and_predict(
            lam: float, tr: NDArray[np.int64], te: NDArray[np.int64]
        ) -> NDArray[np.int64]:
            pool = data.pool_of(tr)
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

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        assert self.encoder_ is not None
        x = self.encoder_.encode(points, instruction)
        return np.asarray((x @ self.W_) @ self.psi_.T)

    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        assert self.encoder_ is not None
        encoder_state, encoder_arrays = self.encoder_.state()
        state.update(encoder_state, chosen=self.chosen_)
        arrays.update(encoder_arrays, psi=self.psi_, W=self.W_)
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        try:
            self.encoder_ = QueryEncoder.from_state(state, arrays)
            self.psi_ = arrays["psi"]
            self.W_ = arrays["W"]
            self.chosen_ = dict(state["chosen"])
        except (KeyError, TypeError) as error:
            raise ModelFileError(f"{self.name}: saved state is incomplete ({error})") from None
