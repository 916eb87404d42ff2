"""The configuration of ``ssvm``."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import ModelConfig, check_grid, check_int, check_range


@dataclass(frozen=True)
class SSVMConfig(ModelConfig):
    """``lambdas``: the regularisation grid searched by ``inner_folds``-fold CV by object."""

    lambdas: tuple[float, ...] = (1e-3, 1e-2, 1e-1)
    iterations: int = 200
    trajectory_components: int = 32
    loss_scale: float = 10.0
    inner_folds: int = 3

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "lambdas", check_grid("lambdas", self.lambdas))
        check_int("iterations", self.iterations)
        check_int("trajectory_components", self.trajectory_components)
        check_range("loss_scale", self.loss_scale, 1e-9, 1e9)
        check_int("inner_folds", self.inner_folds, 2)

    @classmethod
    def quick(cls) -> SSVMConfig:
        return cls(lambdas=(1e-2,), iterations=60)
