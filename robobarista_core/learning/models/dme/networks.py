"""The two embedding branches of ``dme``."""

from __future__ import annotations

import torch
from torch import nn

from robobarista_core.learning.models.common.neural import Joint
from robobarista_core.learning.models.dme.configuration import DMEConfig

Tensor = torch.Tensor


class EmbeddingNet(nn.Module):
    """f(p, l) and g(τ), unit-normalised, in one ``embedding``-dimensional space."""

    def __init__(self, dims: tuple[int, int, int], config: DMEConfig) -> None:
        super().__init__()
        dp, dl, dt = dims
        self.p1 = Joint([dp], config.h1_point)
        self.l1 = Joint([dl], config.h1_language)
        self.x2 = Joint([config.h1_point, config.h1_language], config.h2)
        self.x3 = nn.Linear(config.h2, config.embedding)
        self.t1 = Joint([dt], config.h1_trajectory)
        self.t2 = Joint([config.h1_trajectory], config.h2)
        self.t3 = nn.Linear(config.h2, config.embedding)
        self.drop = nn.Dropout(config.dropout)

    def joints(self) -> list[Joint]:
        return [self.p1, self.l1, self.x2, self.t1, self.t2]

    def max_norm_(self, limit: float) -> None:
        for joint in self.joints():
            joint.max_norm_(limit)

    def embed_query(self, xp: Tensor, xl: Tensor) -> Tensor:
        d = self.drop
        h = d(self.x2([d(self.p1([xp])), d(self.l1([xl]))]))
        return nn.functional.normalize(self.x3(h), dim=-1)

    def embed_trajectory(self, xt: Tensor) -> Tensor:
        d = self.drop
        return nn.functional.normalize(self.t3(d(self.t2([d(self.t1([xt]))]))), dim=-1)
