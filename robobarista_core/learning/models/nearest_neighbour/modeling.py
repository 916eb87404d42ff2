"""``nearest-neighbour``: the model (see the package docstring)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig, ModelFileError, PoolModel
from robobarista_core.learning.features import FeatureConfig, Vocabulary, l2_rows, part_grid
from robobarista_core.learning.models.common.task_transfer import (
    members_best_first,
    task_rank_scores,
)
from robobarista_core.learning.models.nearest_neighbour.configuration import (
    NearestNeighbourConfig,
)

FloatArray = NDArray[np.float64]


def coarse_grid(points: PointCloud, config: FeatureConfig) -> FloatArray:
    """The 2.5 cm grid of a part-frame cloud (grid_cells³,): :func:`part_grid`."""
    return part_grid(points, config.grid_cells, config.coarse_cell_m)


def task_similarity(
    bag: FloatArray,
    grid: FloatArray,
    bags: FloatArray,
    grids: FloatArray,
    config: NearestNeighbourConfig,
) -> FloatArray:
    """(T,) similarity of a query (unit bag (V,), unit grid (G,)) to T tasks' unit rows."""
    return config.language_weight * (bags @ bag) + config.grid_weight * (grids @ grid)


class NearestNeighbourModel(PoolModel):
    name = "nearest-neighbour"
    title = "Nearest neighbour (language + grid cosine)"
    config_class = NearestNeighbourConfig

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.vocabulary_ = Vocabulary(())
        self.bags_ = np.zeros((0, 0))
        self.grids_ = np.zeros((0, 0))
        self.members_: list[list[int]] = []

    @property
    def cfg(self) -> NearestNeighbourConfig:
        assert isinstance(self.config, NearestNeighbourConfig)
        return self.config

    def _fit(self, train: Dataset) -> None:
        data = self.training_data(train)
        self.vocabulary_ = data.vocabulary
        self.bags_ = l2_rows(data.language_features)
        self.grids_ = l2_rows(
            np.stack([coarse_grid(t.part.points, self.config.features) for t in data.tasks])
        )
        self.members_ = members_best_first(data)
        self.set_pool(data.pool_trajectories, [e.uuid for e in data.pool])

    def similarity(self, points: PointCloud, instruction: str) -> FloatArray:
        """(T,) similarity of the query to each training task."""
        bag = l2_rows(self.vocabulary_.encode(instruction)[None, :])[0]
        grid = l2_rows(coarse_grid(points, self.config.features)[None, :])[0]
        return task_similarity(bag, grid, self.bags_, self.grids_, self.cfg)

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        similarity = self.similarity(points, instruction)
        order = np.argsort(-similarity, kind="stable").astype(np.int64)
        return task_rank_scores(order, self.members_, len(self.pool_))

    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        state.update(vocabulary=list(self.vocabulary_.words), members=self.members_)
        arrays.update(bags=self.bags_, grids=self.grids_)
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        try:
            self.vocabulary_ = Vocabulary(tuple(str(w) for w in state["vocabulary"]))
            self.members_ = [list(m) for m in state["members"]]
            self.bags_ = arrays["bags"]
            self.grids_ = arrays["grids"]
        except (KeyError, TypeError) as error:
            raise ModelFileError(f"{self.name}: saved state is incomplete ({error})") from None
