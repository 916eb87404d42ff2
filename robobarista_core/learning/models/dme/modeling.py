"""``dme``: the model (training set-up, candidate pool, inference).

See the package docstring for the model and its loss.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np
import torch
from numpy.typing import NDArray

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig
from robobarista_core.learning.models.common.neural import (
    Standardizer,
    TorchPoolModel,
    language_input,
    seeded,
    trusted_pool,
)
from robobarista_core.learning.models.dme.configuration import DMEConfig
from robobarista_core.learning.models.dme.networks import EmbeddingNet
from robobarista_core.learning.models.dme.training import train_embedding
from robobarista_core.learning.training_data import InsufficientDataError, TrainingData
from robobarista_core.learning.validation import InnerSplit, inner_split

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Tensor = torch.Tensor


class DMEModel(TorchPoolModel):
    name = "dme"
    title = "Deep multimodal embedding (Sung et al. 2017)"
    config_class: ClassVar[type[ModelConfig]] = DMEConfig

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.net_: EmbeddingNet | None = None
        self.pool_embedding_ = torch.zeros(0, 0)

    @property
    def cfg(self) -> DMEConfig:
        assert isinstance(self.config, DMEConfig)
        return self.config

    def make_net(self) -> EmbeddingNet:
        return EmbeddingNet(self.dims_, self.cfg)

    def _fit(self, train: Dataset) -> None:
        cfg = self.cfg
        data = self.training_data(train)
        labels = data.labels(cfg.noise)
        if not (labels == 1).any():
            raise InsufficientDataError(f"{self.name}: no positive pair under {cfg.noise}")
        self.vocabulary_ = data.vocabulary
        self.standardizer_ = Standardizer.fit(data.trajectory_features)
        xt_np = self.standardizer_(data.trajectory_features)
        arrays = (
            torch.from_numpy(data.point_features.astype(np.float32)),
            torch.from_numpy(language_input(data.language_features)),
            torch.from_numpy(xt_np),
        )
        self.dims_ = (arrays[0].shape[1], arrays[1].shape[1], arrays[2].shape[1])
        split = inner_split(data, cfg.validation_fraction, cfg.seed)
        epochs = cfg.epochs
        history: dict[str, Any] = {"validation": []}
        self.net_ = None
        with seeded(cfg.seed):
            if split.has_validation and cfg.epochs > 0:
                # Validation ranks the candidates inference would rank; training
                # still contrasts against every fitting trajectory.
                val_split = split
                if cfg.candidates == "trusted":
                    val_split = dataclasses.replace(
                        split, fit_pool=trusted_pool(labels, split.fit_tasks, split.fit_pool)
                    )
                net, epochs, curve = self._train(
                    data, labels, arrays, split.fit_tasks, split.fit_pool, cfg.epochs, val_split
                )
                history["validation"] = curve
                if not cfg.refit:
                    self.net_ = net
            if self.net_ is None:
                everything = np.arange(len(data.tasks), dtype=np.int64)
                pool = np.arange(len(data.pool), dtype=np.int64)
                self.net_, _, _ = self._train(data, labels, arrays, everything, pool, epochs, None)
        history["epochs"] = epochs
        self.history_ = history
        keep = np.arange(len(data.pool), dtype=np.int64)
        if cfg.candidates == "trusted":
            keep = trusted_pool(labels, np.arange(len(data.tasks), dtype=np.int64), keep)
        self.pool_features_ = xt_np[keep]
        self.set_pool([data.pool[j].trajectory for j in keep], [data.pool[j].uuid for j in keep])
        self._build_cache()

    def _train(
        self,
        data: TrainingData,
        labels: NDArray[np.int8],
        arrays: tuple[Tensor, Tensor, Tensor],
        tasks: IntArray,
        pool: IntArray,
        epochs: int,
        split: InnerSplit | None,
    ) -> tuple[EmbeddingNet, int, list[float]]:
        return train_embedding(
            self.make_net(), data, labels, arrays, tasks, pool, epochs, split, self.cfg, self.name
        )

    # -- inference ---------------------------------------------------------------------
    def _build_cache(self) -> None:
        assert self.net_ is not None
        self.net_.eval()
        with torch.no_grad():
            self.pool_embedding_ = self.net_.embed_trajectory(
                torch.from_numpy(self.pool_features_)
            ).contiguous()

    def embed(self, points: PointCloud, instruction: str) -> Tensor:
        """The (1, d) embedding of a query."""
        assert self.net_ is not None
        xp, xl = self.query_inputs(points, instruction)
        with torch.no_grad():
            return self.net_.embed_query(xp, xl)

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        self.check_fitted()
        with torch.no_grad():
            return (self.embed(points, instruction) @ self.pool_embedding_.T)[0].double().numpy()
