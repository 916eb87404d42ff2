"""``chance``: a random training trajectory, the same for the same query and seed."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig, PoolModel, query_digest
from robobarista_core.learning.features import Vocabulary
from robobarista_core.learning.models.chance.configuration import ChanceConfig


class ChanceModel(PoolModel):
    name = "chance"
    title = "Chance"
    config_class = ChanceConfig

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.vocabulary_ = Vocabulary(())

    def _fit(self, train: Dataset) -> None:
        data = self.training_data(train)
        self.vocabulary_ = data.vocabulary
        self.set_pool(data.pool_trajectories, [e.uuid for e in data.pool])

    def score_pool(self, points: PointCloud, instruction: str) -> NDArray[np.float64]:
        digest = query_digest(points, self.vocabulary_.encode(instruction))
        rng = np.random.default_rng([self.config.seed, digest])
        return rng.random(len(self.pool_))

    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        state["vocabulary"] = list(self.vocabulary_.words)
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        self.vocabulary_ = Vocabulary(tuple(str(w) for w in state["vocabulary"]))
