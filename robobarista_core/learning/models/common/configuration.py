"""Configuration shared by the neural models (``ours*`` and ``dme``); no torch here."""

from __future__ import annotations

from dataclasses import dataclass, field

from robobarista_core.learning.base import ModelConfig, check_int, check_range, require
from robobarista_core.learning.training_data import NoiseConfig

#: Candidate pools at inference: every training trajectory, or only those within t_g
#: of some training task's consensus (the training noise model applied at inference).
CANDIDATE_SETS = ("all", "trusted")


@dataclass(frozen=True)
class AutoencoderConfig:
    """One stacked sparse de-noising auto-encoder stage (shared by every layer)."""

    epochs: int = 15
    corruption: float = 0.2
    l1: float = 1e-4
    learning_rate: float = 2e-3
    batch_size: int = 64
    max_samples: int = 4000

    def __post_init__(self) -> None:
        check_int("pretrain.epochs", self.epochs, 0)
        check_range("pretrain.corruption", self.corruption, 0.0, 0.95)
        check_range("pretrain.l1", self.l1, 0.0, 10.0)
        check_range("pretrain.learning_rate", self.learning_rate, 1e-7, 1.0)
        check_int("pretrain.batch_size", self.batch_size)
        check_int("pretrain.max_samples", self.max_samples)


@dataclass(frozen=True)
class NeuralConfig(ModelConfig):
    """What every neural model's configuration holds: noise thresholds, layer widths,
    optimisation, early stopping on an inner split of the training objects
    (``validation_fraction`` of them; transfer errors clipped at ``validation_clip``)."""

    noise: NoiseConfig = field(default_factory=NoiseConfig)
    h1_point: int = 64
    h1_language: int = 32
    h1_trajectory: int = 64
    h2: int = 64
    dropout: float = 0.1
    max_norm: float = 3.0
    weight_decay: float = 1e-4
    learning_rate: float = 3e-3
    batch_size: int = 128
    epochs: int = 40
    patience: int = 10
    validation_fraction: float = 0.2
    validation_clip: float = 20.0
    refit: bool = True
    candidates: str = "all"
    pretrain: AutoencoderConfig = field(default_factory=lambda: AutoencoderConfig(epochs=10))
    progress: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        require(isinstance(self.noise, NoiseConfig), "noise must be a NoiseConfig")
        require(
            isinstance(self.pretrain, AutoencoderConfig), "pretrain must be an AutoencoderConfig"
        )
        for name in ("h1_point", "h1_language", "h1_trajectory", "h2", "batch_size", "patience"):
            check_int(name, getattr(self, name))
        check_int("epochs", self.epochs, 0)
        check_range("dropout", self.dropout, 0.0, 0.9)
        check_range("max_norm", self.max_norm, 0.0, 1e6)
        check_range("weight_decay", self.weight_decay, 0.0, 1.0)
        check_range("learning_rate", self.learning_rate, 1e-7, 1.0)
        check_range("validation_fraction", self.validation_fraction, 0.0, 0.5)
        check_range("validation_clip", self.validation_clip, 1e-3, 1e6)
        require(
            self.candidates in CANDIDATE_SETS,
            f"candidates must be one of {CANDIDATE_SETS}, got {self.candidates!r}",
        )
        for name in ("refit", "progress"):
            require(isinstance(getattr(self, name), bool), f"{name} must be a bool")
