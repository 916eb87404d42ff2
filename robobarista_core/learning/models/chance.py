"""``chance``: a random training trajectory (the paper's first row)."""

from __future__ import annotations

import zlib

import numpy as np
from numpy.typing import NDArray

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig, PoolModel, register
from robobarista_core.learning.training_data import prepare


@register
class ChanceModel(PoolModel):
    name = "chance"
    title = "Chance"
    config_class = ModelConfig

    def fit(self, train: Dataset) -> ChanceModel:
        data = prepare(train)
        self.set_pool(data.pool_trajectories, [e.uuid for e in data.pool])
        self.fitted_ = True
        return self

    def score_pool(self, points: PointCloud, instruction: str) -> NDArray[np.float64]:
        # Random, but the same for the same query and seed whatever the call order.
        digest = zlib.crc32(instruction.encode() + points.xyz.tobytes())
        rng = np.random.default_rng([self.config.seed, digest])
        return rng.random(len(self.pool_))
