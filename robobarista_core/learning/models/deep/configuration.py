"""The configuration of ``ours`` and its ablations."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import check_int, check_range, require
from robobarista_core.learning.models.common.configuration import AutoencoderConfig, NeuralConfig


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
