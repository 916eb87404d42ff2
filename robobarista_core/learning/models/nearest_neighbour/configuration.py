"""The configuration of ``nearest-neighbour``."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import ModelConfig, check_range, require


@dataclass(frozen=True)
class NearestNeighbourConfig(ModelConfig):
    """Weights of the language and the point-cloud cosine (``grid_weight`` 0: language
    alone; ``language_weight`` 0: the grid alone)."""

    language_weight: float = 1.0
    grid_weight: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range("language_weight", self.language_weight, 0.0, 1e6)
        check_range("grid_weight", self.grid_weight, 0.0, 1e6)
        require(
            self.language_weight + self.grid_weight > 0,
            "language_weight and grid_weight cannot both be 0",
        )
