"""The configuration of ``dme``."""

from __future__ import annotations

from dataclasses import dataclass, field

from robobarista_core.learning.base import check_int, check_range
from robobarista_core.learning.models.common.configuration import AutoencoderConfig, NeuralConfig


@dataclass(frozen=True)
class DMEConfig(NeuralConfig):
    """Hyper-parameters of ``dme`` (chosen by inner cross-validation on training objects)."""

    dropout: float = 0.0
    learning_rate: float = 1e-3
    batch_size: int = 16
    epochs: int = 120
    patience: int = 25
    pretrain: AutoencoderConfig = field(default_factory=lambda: AutoencoderConfig(epochs=0))
    embedding: int = 32
    margin: float = 1.0
    margin_cap: float = 30.0
    hard_k: int = 3

    @classmethod
    def quick(cls) -> DMEConfig:
        """Tiny budgets: trains in about a second on a small dataset."""
        return cls(epochs=5, patience=3)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("embedding", self.embedding)
        check_int("hard_k", self.hard_k)
        check_range("margin", self.margin, 0.0, 2.0)
        check_range("margin_cap", self.margin_cap, 1e-3, 1e3)
