"""The networks of ``ours`` and its ablations: multimodal and concatenated pair
classifiers, and their ensemble. Hand-written: they are the seed paper's."""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from robobarista_core.learning.models.common.configuration import AutoencoderConfig
from robobarista_core.learning.models.common.neural import Joint, pretrain_layer
from robobarista_core.learning.models.deep.configuration import DeepConfig

Tensor = torch.Tensor


class PairNet(nn.Module):
    """Interface of the two pair classifiers (multimodal and concatenated)."""

    #: Number of tensors :meth:`pool_cache` returns.
    cache_size: ClassVar[int] = 1

    def joints(self) -> list[Joint]:
        raise NotImplementedError

    def logits(self, xp: Tensor, xl: Tensor, xt: Tensor) -> Tensor:
        raise NotImplementedError

    def pool_cache(self, xt: Tensor) -> list[Tensor]:
        """Query-independent activations of the pool trajectories."""
        raise NotImplementedError

    def score_queries(self, xp: Tensor, xl: Tensor, cache: Sequence[Tensor]) -> Tensor:
        """(Q, P) logits of Q queries against the cached pool (eval mode)."""
        raise NotImplementedError

    def pretrain(
        self,
        xp: Tensor,
        xl: Tensor,
        xt: Tensor,
        pairs: tuple[Tensor, Tensor],
        config: AutoencoderConfig,
        max_norm: float,
        rng: np.random.Generator,
    ) -> None:
        raise NotImplementedError

    def max_norm_(self, limit: float) -> None:
        for joint in self.joints():
            joint.max_norm_(limit)


class MultimodalNet(PairNet):
    """h1 per modality; h2 over (p, τ) and (l, τ); h3 over both; logistic output."""

    cache_size: ClassVar[int] = 2

    def __init__(self, dims: tuple[int, int, int], config: DeepConfig) -> None:
        super().__init__()
        dp, dl, dt = dims
        self.p1 = Joint([dp], config.h1_point)
        self.l1 = Joint([dl], config.h1_language)
        self.t1 = Joint([dt], config.h1_trajectory)
        self.pt = Joint([config.h1_point, config.h1_trajectory], config.h2)
        self.lt = Joint([config.h1_language, config.h1_trajectory], config.h2)
        self.h3 = Joint([config.h2, config.h2], config.h3)
        self.out = nn.Linear(config.h3, 1)
        self.drop = nn.Dropout(config.dropout)
        self.in_drop = nn.Dropout(config.input_dropout)

    def joints(self) -> list[Joint]:
        return [self.p1, self.l1, self.t1, self.pt, self.lt, self.h3]

    def logits(self, xp: Tensor, xl: Tensor, xt: Tensor) -> Tensor:
        d, i = self.drop, self.in_drop
        hp, hl, ht = d(self.p1([i(xp)])), d(self.l1([i(xl)])), d(self.t1([i(xt)]))
        a, b = d(self.pt([hp, ht])), d(self.lt([hl, ht]))
        return self.out(d(self.h3([a, b]))).squeeze(-1)

    def pool_cache(self, xt: Tensor) -> list[Tensor]:
        ht = self.t1([xt])
        return [self.pt.parts[1](ht), self.lt.parts[1](ht)]

    def score_queries(self, xp: Tensor, xl: Tensor, cache: Sequence[Tensor]) -> Tensor:
        za, zb = cache
        ua = self.pt.parts[0](self.p1([xp]))  # (Q, h2), bias included
        ub = self.lt.parts[0](self.l1([xl]))
        a = torch.relu(za[None, :, :] + ua[:, None, :])
        b = torch.relu(zb[None, :, :] + ub[:, None, :])
        return self.out(self.h3([a, b])).squeeze(-1)

    def pretrain(
        self,
        xp: Tensor,
        xl: Tensor,
        xt: Tensor,
        pairs: tuple[Tensor, Tensor],
        config: AutoencoderConfig,
        max_norm: float,
        rng: np.random.Generator,
    ) -> None:
        pretrain_layer(self.p1, [xp], [True], config, max_norm, rng)
        pretrain_layer(self.l1, [xl], [True], config, max_norm, rng)
        pretrain_layer(self.t1, [xt], [False], config, max_norm, rng)
        ti, pj = pairs
        with torch.no_grad():
            hp, hl, ht = self.p1([xp])[ti], self.l1([xl])[ti], self.t1([xt])[pj]
        pretrain_layer(self.pt, [hp, ht], [False, False], config, max_norm, rng)
        pretrain_layer(self.lt, [hl, ht], [False, False], config, max_norm, rng)
        with torch.no_grad():
            a, b = self.pt([hp, ht]), self.lt([hl, ht])
        pretrain_layer(self.h3, [a, b], [False, False], config, max_norm, rng)


class ConcatNet(PairNet):
    """The ablation without multimodal structure: [p, l, τ] → h1 → h2 → h3 → output."""

    def __init__(self, dims: tuple[int, int, int], config: DeepConfig) -> None:
        super().__init__()
        n1 = config.h1_point + config.h1_language + config.h1_trajectory
        self.c1 = Joint(list(dims), n1)
        self.c2 = Joint([n1], 2 * config.h2)
        self.c3 = Joint([2 * config.h2], config.h3)
        self.out = nn.Linear(config.h3, 1)
        self.drop = nn.Dropout(config.dropout)
        self.in_drop = nn.Dropout(config.input_dropout)

    def joints(self) -> list[Joint]:
        return [self.c1, self.c2, self.c3]

    def logits(self, xp: Tensor, xl: Tensor, xt: Tensor) -> Tensor:
        d, i = self.drop, self.in_drop
        h1 = d(self.c1([i(xp), i(xl), i(xt)]))
        return self.out(d(self.c3([d(self.c2([h1]))]))).squeeze(-1)

    def pool_cache(self, xt: Tensor) -> list[Tensor]:
        return [self.c1.parts[2](xt)]

    def score_queries(self, xp: Tensor, xl: Tensor, cache: Sequence[Tensor]) -> Tensor:
        (zt,) = cache
        u = self.c1.parts[0](xp) + self.c1.parts[1](xl)
        h1 = torch.relu(zt[None, :, :] + u[:, None, :])
        return self.out(self.c3([self.c2([h1])])).squeeze(-1)

    def pretrain(
        self,
        xp: Tensor,
        xl: Tensor,
        xt: Tensor,
        pairs: tuple[Tensor, Tensor],
        config: AutoencoderConfig,
        max_norm: float,
        rng: np.random.Generator,
    ) -> None:
        ti, pj = pairs
        inputs = [xp[ti], xl[ti], xt[pj]]
        pretrain_layer(self.c1, inputs, [True, True, False], config, max_norm, rng)
        with torch.no_grad():
            h1 = self.c1(inputs)
        pretrain_layer(self.c2, [h1], [False], config, max_norm, rng)
        with torch.no_grad():
            h2 = self.c2([h1])
        pretrain_layer(self.c3, [h2], [False], config, max_norm, rng)


class EnsembleNet(PairNet):
    """Several nets of one architecture whose logits are averaged (variance reduction)."""

    def __init__(self, members: Sequence[PairNet]) -> None:
        super().__init__()
        self.members = nn.ModuleList(members)

    def _nets(self) -> list[PairNet]:
        return [m for m in self.members if isinstance(m, PairNet)]

    def joints(self) -> list[Joint]:
        return [j for m in self._nets() for j in m.joints()]

    def logits(self, xp: Tensor, xl: Tensor, xt: Tensor) -> Tensor:
        return torch.stack([m.logits(xp, xl, xt) for m in self._nets()]).mean(dim=0)

    def pool_cache(self, xt: Tensor) -> list[Tensor]:
        return [c for m in self._nets() for c in m.pool_cache(xt)]

    def score_queries(self, xp: Tensor, xl: Tensor, cache: Sequence[Tensor]) -> Tensor:
        total: Tensor | None = None
        start = 0
        nets = self._nets()
        for member in nets:
            size = member.cache_size
            scores = member.score_queries(xp, xl, cache[start : start + size])
            total = scores if total is None else total + scores
            start += size
        assert total is not None
        return total / len(nets)
