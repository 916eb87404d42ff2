"""The configuration of ``similarity-random`` and ``similarity-weights``."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import ModelConfig, check_grid, check_int, check_range


@dataclass(frozen=True)
class SimilarityConfig(ModelConfig):
    """``language_weights``: the w_lang grid; ``voxel_m``/``max_points``: ICP clouds."""

    language_weights: tuple[float, ...] = (0.0, 0.5, 1.0, 2.0, 4.0, 8.0)
    shortlist: int = 8
    voxel_m: float = 0.005
    max_points: int = 400
    icp_max_distance_m: float = 0.02
    icp_iterations: int = 30

    def __post_init__(self) -> None:
        super().__post_init__()
        weights = check_grid("language_weights", self.language_weights, allow_zero=True)
        object.__setattr__(self, "language_weights", weights)
        for name in ("shortlist", "max_points", "icp_iterations"):
            check_int(name, getattr(self, name))
        for name in ("voxel_m", "icp_max_distance_m"):
            check_range(name, getattr(self, name), 1e-6, 1.0)

    @classmethod
    def quick(cls) -> SimilarityConfig:
        return cls(language_weights=(0.0, 1.0, 4.0), shortlist=4)
