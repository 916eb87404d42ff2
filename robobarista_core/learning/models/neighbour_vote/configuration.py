"""The configuration of ``neighbour-vote``."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import check_range
from robobarista_core.learning.models.nearest_neighbour.configuration import (
    NearestNeighbourConfig,
)


@dataclass(frozen=True)
class NeighbourVoteConfig(NearestNeighbourConfig):
    """The similarity of :class:`NearestNeighbourConfig` (language and grid weights),
    the ``temperature`` that turns it into vote weights, and how a demonstration agrees
    with a task's consensus at DTW-MT d: σ((θ − d) / ``softness``), a logistic step at
    the accuracy threshold θ of its DTW-MT settings (``dtw.accuracy_threshold``: a
    demonstration agrees where it would be an accurate transfer), 0.5 DTW-MT wide
    (``softness`` 0: the hard step [d < θ]). The default temperature is the one nested
    cross-validation chose on every fold of the real crowd data (docs/evaluation-real/)."""

    temperature: float = 0.1
    softness: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range("temperature", self.temperature, 1e-4, 1e3)
        check_range("softness", self.softness, 0.0, 1e3)
