"""Learning trajectory transfer: features, noise handling, models and evaluation."""

from robobarista_core.learning.base import Candidate, ModelConfig, TransferModel
from robobarista_core.learning.registry import create, load, model_class, model_names

__all__ = [
    "Candidate",
    "ModelConfig",
    "TransferModel",
    "create",
    "load",
    "model_class",
    "model_names",
]
