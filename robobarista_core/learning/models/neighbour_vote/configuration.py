"""The configuration of ``neighbour-vote``."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import check_range, require
from robobarista_core.learning.models.nearest_neighbour.configuration import (
    NearestNeighbourConfig,
)


@dataclass(frozen=True)
class NeighbourVoteConfig(NearestNeighbourConfig):
    """The similarity of :class:`NearestNeighbourConfig` (language and grid weights),
    the ``temperature`` that turns it into vote weights, and ``agreement_below``, the
    DTW-MT under which a demonstration agrees with a task's consensus (the accuracy
    threshold by default)."""

    temperature: float = 0.05
    agreement_below: float = 10.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range("temperature", self.temperature, 1e-4, 1e3)
        check_range("agreement_below", self.agreement_below, 0.0, 1e6)
        require(self.agreement_below > 0, "agreement_below must be > 0")
