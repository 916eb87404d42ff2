"""The configuration of ``part-classifier``."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import ModelConfig, check_grid, check_int


@dataclass(frozen=True)
class PartClassifierConfig(ModelConfig):
    """Grids searched by inner cross-validation by object (``inner_folds`` folds).

    ``gamma_scales`` multiply 1/dimension for the RBF width of standardised features.
    """

    c_grid: tuple[float, ...] = (1.0, 10.0, 100.0)
    gamma_scales: tuple[float, ...] = (0.25, 1.0, 4.0)
    inner_folds: int = 3

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "c_grid", check_grid("c_grid", self.c_grid))
        object.__setattr__(self, "gamma_scales", check_grid("gamma_scales", self.gamma_scales))
        check_int("inner_folds", self.inner_folds, 2)

    @classmethod
    def quick(cls) -> PartClassifierConfig:
        return cls(c_grid=(10.0,), gamma_scales=(1.0,))
