"""``neighbour-vote``: the model (see the package docstring)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import special

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelFileError
from robobarista_core.learning.models.nearest_neighbour.modeling import NearestNeighbourModel
from robobarista_core.learning.models.neighbour_vote.configuration import NeighbourVoteConfig

FloatArray = NDArray[np.float64]


#: How much the weighted mean DTW-MT to the consensuses counts against a vote: enough
#: to order demonstrations of equal votes (the one nearest the voters' consensuses
#: first, so a cold vote is the nearest neighbour's consensus), never enough to outweigh
#: a difference in votes (DTW-MT is finite; votes differ by a task's weight).
TIE_BREAK = 1e-9


def vote_weights(similarity: FloatArray, temperature: float) -> FloatArray:
    """(T,) weights exp((s − max s) / temperature), summing to 1."""
    weights = np.exp((similarity - similarity.max()) / temperature)
    return np.asarray(weights / weights.sum())


def agreement(distances: FloatArray, below: float, softness: float) -> FloatArray:
    """How far trajectories at DTW-MT ``distances`` agree: σ((below − d) / softness),
    or the hard step [d < below] when ``softness`` is 0."""
    if softness == 0:
        return (distances < below).astype(np.float64)
    return np.asarray(special.expit((below - distances) / softness))


def vote_scores(agreements: FloatArray, distances: FloatArray, weights: FloatArray) -> FloatArray:
    """(P,) votes of T weighted tasks for P trajectories, from their (P, T) agreements
    with and DTW-MT to the tasks' consensuses: the weighted agreement, less
    :data:`TIE_BREAK` × the weighted mean DTW-MT."""
    return np.asarray(agreements @ weights - TIE_BREAK * (distances @ weights))


class NeighbourVoteModel(NearestNeighbourModel):
    name = "neighbour-vote"
    title = "Neighbour vote (the demonstration similar tasks agree with)"
    config_class = NeighbourVoteConfig

    def __init__(self, config: NeighbourVoteConfig | None = None) -> None:
        super().__init__(config)
        self.distances_ = np.zeros((0, 0))
        self.agreements_ = np.zeros((0, 0))

    @property
    def vote_cfg(self) -> NeighbourVoteConfig:
        assert isinstance(self.config, NeighbourVoteConfig)
        return self.config

    def _fit(self, train: Dataset) -> None:
        super()._fit(train)
        # (P, T) DTW-MT of each pool trajectory to each task's consensus (the training
        # data is cached: this reads what the nearest neighbour's fit prepared).
        self.distances_ = np.ascontiguousarray(self.training_data(train).consensus_to_pool.T)
        self._agree()

    def _agree(self) -> None:
        cfg = self.vote_cfg
        self.agreements_ = agreement(self.distances_, cfg.dtw.accuracy_threshold, cfg.softness)

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        self.check_fitted()
        weights = vote_weights(self.similarity(points, instruction), self.vote_cfg.temperature)
        return vote_scores(self.agreements_, self.distances_, weights)

    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        arrays.update(consensus_distances=self.distances_)
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        try:
            self.distances_ = np.asarray(arrays["consensus_distances"], dtype=np.float64)
        except KeyError as error:
            raise ModelFileError(f"{self.name}: saved state is incomplete ({error})") from None
        if self.distances_.shape != (len(self.pool_), len(self.bags_)):
            raise ModelFileError(f"{self.name}: saved consensus distances do not match the pool")
        self._agree()
