"""The configuration of ``ours`` and its ablations."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import check_int, check_range, require
from robobarista_core.learning.models.common.configuration import AutoencoderConfig, NeuralConfig
from robobarista_core.learning.training_data import NoiseConfig


@dataclass(frozen=True)
class DeepConfig(NeuralConfig):
    """Hyper-parameters of ``ours`` and its ablations (chosen by inner cross-validation
    on training objects; see the package docstring and the evaluation report)."""

    h3: int = 32
    input_dropout: float = 0.0
    hard_negative_fraction: float = 0.5
    hard_negatives_per_task: int = 20
    mine_negatives: bool = True
    min_positives_per_epoch: int = 3000
    ensemble: int = 3
    #: Other noise thresholds to try, as (positive_below, negative_above) pairs: the
    #: first member's early-stopped fit on the inner split runs with ``noise`` and with
    #: each of these, and the thresholds of least validation error train the model
    #: (``noise`` on a tie). Empty: ``noise`` alone, without the search.
    noise_grid: tuple[tuple[float, float], ...] = ()

    @classmethod
    def quick(cls) -> DeepConfig:
        """Tiny budgets: trains in about a second on a small dataset."""
        return cls(epochs=3, patience=2, ensemble=1, pretrain=AutoencoderConfig(epochs=1))

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("h3", self.h3)
        check_int("hard_negatives_per_task", self.hard_negatives_per_task)
        check_int("min_positives_per_epoch", self.min_positives_per_epoch, 0)
        check_int("ensemble", self.ensemble)
        check_range("input_dropout", self.input_dropout, 0.0, 0.9)
        check_range("hard_negative_fraction", self.hard_negative_fraction, 0.0, 1.0)
        require(isinstance(self.mine_negatives, bool), "mine_negatives must be a bool")
        require(
            isinstance(self.noise_grid, list | tuple)
            and all(isinstance(pair, list | tuple) and len(pair) == 2 for pair in self.noise_grid),
            f"noise_grid must be a list of (positive_below, negative_above) pairs, "
            f"got {self.noise_grid!r}",
        )
        grid = tuple((float(low), float(high)) for low, high in self.noise_grid)
        for low, high in grid:
            NoiseConfig(low, high)  # says what is wrong with a pair
        object.__setattr__(self, "noise_grid", grid)

    def noise_candidates(self) -> list[NoiseConfig]:
        """``noise``, then each of ``noise_grid`` that differs from it."""
        grid = [NoiseConfig(low, high) for low, high in self.noise_grid]
        return [self.noise, *[n for n in grid if n != self.noise]]
