"""The configuration of ``chance``: only the seed (and the shared settings)."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import ModelConfig


@dataclass(frozen=True)
class ChanceConfig(ModelConfig):
    """``seed`` chooses the random trajectory of each query."""
