"""The seed paper's deep multimodal model (``ours``) and its ablations.

``ours`` is a binary classifier of ((p, l), τ) → good / bad match:

- h1: one layer per modality (point cloud, language, trajectory);
- h2: two layers, one over (point cloud, trajectory), one over (language, trajectory);
- h3: one layer over both h2 layers; logistic output. ReLU everywhere.

Pre-training: stacked sparse de-noising auto-encoders, layer by layer (binomial
corruption of the inputs, L1 on the hidden activations, max-norm on the weights).
Fine-tuning: mini-batch negative log-likelihood with dropout, on balanced batches of
the noise-handled pairs (positives below ``positive_below`` DTW-MT to the task's
consensus, negatives above ``negative_above``): every positive once per epoch, each
with a negative of its task, half of them *hard* — at first the task's negatives
nearest its consensus in DTW-MT, then, after each epoch, those the current model
scores highest (hard-negative mining, which targets the argmax used at inference).
The number of fine-tuning epochs is chosen
by early stopping on an inner validation split of the training *objects* (transfer
DTW-MT of the argmax over the inner-training pool), then the model is refitted on
all training objects for that many epochs.

Options: ``ensemble`` > 1 trains that many nets of the same architecture from different
seeds and averages their logits (variance reduction; with ``refit`` the first member's
early stopping sets every member's epoch count, else each member keeps its own
early-stopped net). ``candidates="trusted"`` applies the training noise model to the
candidate pool too: only trajectories within t_g (``positive_below``) of some training
task's consensus are candidates; ``"all"`` keeps every training trajectory (the
ablation without noise handling always does).

Inference: the argmax of P(good | (p, l), τ) over the candidate trajectories. The
trajectory branch is query independent, so its contribution to h2 is computed once
per pool (at fit and at load); a query costs a few small matrix products.
``score_pool`` returns the logit (monotone in P(good), and free of ties where the
sigmoid saturates).

Ablations (same code, architecture and budget): ``ours-no-multimodal`` (inputs
concatenated, three hidden layers), ``ours-no-noise`` (each crowd trajectory a positive
of its own task only, every other a negative; its negatives are drawn uniformly, with no
hard negatives: those are defined by DTW-MT to the consensus, which is noise handling,
and mined ones are, under these labels, mostly false negatives, the demonstrations of
other tasks of the same motion, which drove the net to memorise task identity and
stopped early at a barely trained net) and ``ours-experts`` (trained on expert
demonstrations, whose trajectories are then the pool).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn
from tqdm import tqdm

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.errors import ConfigError
from robobarista_core.learning.base import ModelConfig, ModelFileError, PoolModel, register
from robobarista_core.learning.features import Vocabulary, point_cloud_features
from robobarista_core.learning.progress import report
from robobarista_core.learning.training_data import (
    InsufficientDataError,
    NoiseConfig,
    PoolSource,
    TrainingData,
    prepare,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Tensor = torch.Tensor

#: Validation transfer errors are clipped here (twice the accuracy threshold), so that
#: early stopping follows accuracy more than a few wild outliers.
VALIDATION_CLIP = 20.0


# -- shared helpers (also used by the DME models) ------------------------------------------
def _check(condition: bool, message: str) -> None:
    if not condition:
        raise ConfigError(message)


def check_positive_int(name: str, value: int, minimum: int = 1) -> None:
    _check(
        isinstance(value, int) and not isinstance(value, bool) and value >= minimum,
        f"{name} must be an integer >= {minimum}, got {value!r}",
    )


def check_range(name: str, value: float, low: float, high: float) -> None:
    _check(
        isinstance(value, int | float) and math.isfinite(value) and low <= value <= high,
        f"{name} must lie in [{low}, {high}], got {value!r}",
    )


CANDIDATE_SETS = ("all", "trusted")


def check_candidates(value: str) -> None:
    _check(value in CANDIDATE_SETS, f"candidates must be one of {CANDIDATE_SETS}, got {value!r}")


def trusted_pool(labels: NDArray[np.int8], tasks: IntArray, pool: IntArray) -> IntArray:
    """The trajectories of ``pool`` that are a positive (within t_g of the consensus) of
    at least one of ``tasks``: the noise model of training applied to the candidates."""
    keep = (labels[np.ix_(tasks, pool)] == 1).any(axis=0)
    return pool[keep] if keep.any() else pool


@contextlib.contextmanager
def seeded(seed: int) -> Iterator[None]:
    """Seed torch's global generator (dropout, initialisation) for a reproducible fit,
    restoring the caller's generator state afterwards."""
    state = torch.random.get_rng_state()
    torch.manual_seed(seed)
    try:
        yield
    finally:
        torch.random.set_rng_state(state)


@dataclass(frozen=True)
class Standardizer:
    """Per-column mean and scale of the trajectory features (part of the saved state)."""

    mean: NDArray[np.float32]
    scale: NDArray[np.float32]

    @classmethod
    def fit(cls, x: FloatArray) -> Standardizer:
        scale = x.std(axis=0)
        scale = np.where(scale > 1e-6, scale, 1.0)
        return cls(x.mean(axis=0).astype(np.float32), scale.astype(np.float32))

    def __call__(self, x: FloatArray) -> NDArray[np.float32]:
        return ((x - self.mean) / self.scale).astype(np.float32)


def language_input(counts: FloatArray) -> NDArray[np.float32]:
    """Bag of words as presence (0/1), the input of the language branch."""
    return np.minimum(counts, 1.0).astype(np.float32)


def point_input(points: PointCloud, data_config: Any) -> NDArray[np.float32]:
    return point_cloud_features(points, data_config).astype(np.float32)


@dataclass(frozen=True)
class InnerSplit:
    """Training tasks split by object into a fitting part and a validation part."""

    fit_tasks: IntArray
    val_tasks: IntArray
    fit_pool: IntArray

    @property
    def has_validation(self) -> bool:
        return len(self.val_tasks) > 0 and len(self.fit_pool) > 0


def inner_split(data: TrainingData, fraction: float, seed: int) -> InnerSplit:
    """A seeded split of the training objects: ``fraction`` of them for validation."""
    objects = sorted({t.key.object_id for t in data.tasks})
    n_val = round(fraction * len(objects)) if len(objects) >= 3 else 0
    rng = np.random.default_rng([seed, 7])
    val_objects = set(rng.permutation(objects)[:n_val].tolist())
    task_object = [t.key.object_id for t in data.tasks]
    is_val = np.array([o in val_objects for o in task_object], dtype=bool)
    fit_tasks = np.flatnonzero(~is_val).astype(np.int64)
    val_tasks = np.flatnonzero(is_val).astype(np.int64)
    fit_pool = np.array([j for j, e in enumerate(data.pool) if not is_val[e.task]], dtype=np.int64)
    return InnerSplit(fit_tasks, val_tasks, fit_pool)


def transfer_error(scores: FloatArray, dtw: FloatArray) -> float:
    """Mean clipped DTW-MT of the argmax trajectory of each row of ``scores``."""
    best = np.argmax(scores, axis=1)
    chosen = dtw[np.arange(len(best)), best]
    return float(np.mean(np.minimum(chosen, VALIDATION_CLIP)))


class Joint(nn.Module):
    """One hidden layer over several inputs: relu(Σ_k W_k x_k + b).

    Kept as separate blocks so that the contribution of a query-independent input
    (the trajectory) can be computed once per pool.
    """

    def __init__(self, sizes: Sequence[int], out: int) -> None:
        super().__init__()
        self.sizes = list(sizes)
        self.out = out
        self.parts = nn.ModuleList(
            [nn.Linear(n, out, bias=(k == 0)) for k, n in enumerate(self.sizes)]
        )

    def pre(self, xs: Sequence[Tensor]) -> Tensor:
        total = self.parts[0](xs[0])
        for part, x in zip(self.parts[1:], xs[1:], strict=True):
            total = total + part(x)
        return total

    def forward(self, xs: Sequence[Tensor]) -> Tensor:
        return torch.relu(self.pre(xs))

    @torch.no_grad()
    def max_norm_(self, limit: float) -> None:
        """Scale each unit's incoming weights (over every input) to norm ≤ ``limit``."""
        if limit <= 0:
            return
        linears = [part for part in self.parts if isinstance(part, nn.Linear)]
        squared = torch.stack([(p.weight**2).sum(dim=1) for p in linears]).sum(dim=0)
        factor = torch.clamp(limit / (torch.sqrt(squared) + 1e-12), max=1.0)
        for p in linears:
            p.weight.mul_(factor[:, None])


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
        check_positive_int("pretrain.epochs", self.epochs, 0)
        check_range("pretrain.corruption", self.corruption, 0.0, 0.95)
        check_range("pretrain.l1", self.l1, 0.0, 10.0)
        check_range("pretrain.learning_rate", self.learning_rate, 1e-7, 1.0)
        check_positive_int("pretrain.batch_size", self.batch_size)
        check_positive_int("pretrain.max_samples", self.max_samples)


def pretrain_layer(
    layer: Joint,
    inputs: Sequence[Tensor],
    binary: Sequence[bool],
    config: AutoencoderConfig,
    max_norm: float,
    rng: np.random.Generator,
) -> None:
    """Train ``layer`` as the encoder of a sparse de-noising auto-encoder of ``inputs``.

    Binomial corruption zeroes each input value with probability ``corruption``;
    the loss is reconstruction (cross-entropy for binary inputs, squared error else)
    plus L1 on the hidden activations; encoder weights are max-norm constrained.
    """
    if config.epochs == 0:
        return
    n = int(inputs[0].shape[0])
    if n > config.max_samples:
        keep = torch.from_numpy(np.sort(rng.choice(n, config.max_samples, replace=False)))
        inputs = [x[keep] for x in inputs]
        n = config.max_samples
    decoders = nn.ModuleList([nn.Linear(layer.out, size) for size in layer.sizes])
    params = list(layer.parameters()) + list(decoders.parameters())
    optimiser = torch.optim.Adam(params, lr=config.learning_rate)
    keep_p = 1.0 - config.corruption
    for _ in range(config.epochs):
        order = torch.from_numpy(rng.permutation(n))
        for start in range(0, n, config.batch_size):
            idx = order[start : start + config.batch_size]
            clean = [x[idx] for x in inputs]
            noisy = [x * torch.bernoulli(torch.full_like(x, keep_p)) for x in clean]
            hidden = layer(noisy)
            loss = config.l1 * hidden.abs().sum(dim=1).mean()
            for decoder, target, is_binary in zip(decoders, clean, binary, strict=True):
                out = decoder(hidden)
                if is_binary:
                    rec = nn.functional.binary_cross_entropy_with_logits(out, target)
                else:
                    rec = nn.functional.mse_loss(out, target)
                loss = loss + rec
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            layer.max_norm_(max_norm)


# -- the networks --------------------------------------------------------------------------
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


# -- configuration -------------------------------------------------------------------------
@dataclass(frozen=True)
class DeepConfig(ModelConfig):
    """Hyper-parameters of ``ours`` and its ablations (chosen by inner cross-validation
    on training objects; see the module docstring and the evaluation report)."""

    noise: NoiseConfig = field(default_factory=lambda: NoiseConfig(8.0, 16.0))
    h1_point: int = 64
    h1_language: int = 32
    h1_trajectory: int = 64
    h2: int = 64
    h3: int = 32
    dropout: float = 0.1
    input_dropout: float = 0.0
    max_norm: float = 3.0
    weight_decay: float = 1e-4
    learning_rate: float = 3e-3
    batch_size: int = 128
    epochs: int = 40
    patience: int = 10
    hard_negative_fraction: float = 0.5
    hard_negatives_per_task: int = 20
    mine_negatives: bool = True
    min_positives_per_epoch: int = 3000
    validation_fraction: float = 0.2
    refit: bool = True
    ensemble: int = 3
    candidates: str = "all"
    pretrain: AutoencoderConfig = field(default_factory=lambda: AutoencoderConfig(epochs=10))
    progress: bool = False

    @classmethod
    def quick(cls) -> DeepConfig:
        """Tiny budgets: trains in about a second on a small dataset."""
        return cls(epochs=3, patience=2, ensemble=1, pretrain=AutoencoderConfig(epochs=1))

    def __post_init__(self) -> None:
        _check(isinstance(self.noise, NoiseConfig), "noise must be a NoiseConfig")
        _check(
            isinstance(self.pretrain, AutoencoderConfig), "pretrain must be an AutoencoderConfig"
        )
        for name in ("h1_point", "h1_language", "h1_trajectory", "h2", "h3", "batch_size"):
            check_positive_int(name, getattr(self, name))
        check_positive_int("epochs", self.epochs, 0)
        check_positive_int("patience", self.patience)
        check_positive_int("hard_negatives_per_task", self.hard_negatives_per_task)
        check_positive_int("min_positives_per_epoch", self.min_positives_per_epoch, 0)
        check_positive_int("ensemble", self.ensemble)
        check_candidates(self.candidates)
        check_range("dropout", self.dropout, 0.0, 0.9)
        check_range("input_dropout", self.input_dropout, 0.0, 0.9)
        check_range("max_norm", self.max_norm, 0.0, 1e6)
        check_range("weight_decay", self.weight_decay, 0.0, 1.0)
        check_range("learning_rate", self.learning_rate, 1e-7, 1.0)
        check_range("hard_negative_fraction", self.hard_negative_fraction, 0.0, 1.0)
        check_range("validation_fraction", self.validation_fraction, 0.0, 0.5)
        _check(isinstance(self.refit, bool), "refit must be a bool")
        _check(isinstance(self.mine_negatives, bool), "mine_negatives must be a bool")
        _check(isinstance(self.progress, bool), "progress must be a bool")


# -- the models ----------------------------------------------------------------------------
class PairSampler:
    """Balanced mini-batches of (task, pool) pairs: every positive once per epoch, each
    with a negative of the same task (a hard one with ``hard_fraction``)."""

    def __init__(
        self,
        labels: NDArray[np.int8],
        dtw: FloatArray,
        tasks: IntArray,
        pool: IntArray,
        hard_fraction: float,
        hard_per_task: int,
        min_positives: int = 0,
    ) -> None:
        sub = labels[np.ix_(tasks, pool)]
        ti, pj = np.nonzero(sub == 1)
        self.positives = (tasks[ti], pool[pj])
        self.negatives: list[IntArray] = []
        self.hard: list[IntArray] = []
        for row, t in enumerate(tasks):
            neg = np.flatnonzero(sub[row] == 0)
            self.negatives.append(pool[neg])
            order = np.argsort(dtw[t, pool[neg]], kind="stable")[:hard_per_task]
            self.hard.append(pool[neg[order]])
        self.hard_fraction = hard_fraction
        self.task_row = {int(t): r for r, t in enumerate(tasks)}
        self.tasks, self.pool, self.sub = tasks, pool, sub
        self.hard_per_task = hard_per_task
        self.min_positives = min_positives

    def mine(self, scores: FloatArray) -> None:
        """Replace the hard negatives by the best-scoring negatives under ``scores``
        ((len(tasks), len(pool)), the current model's)."""
        masked = np.where(self.sub == 0, scores, -np.inf)
        k = min(self.hard_per_task, masked.shape[1])
        top = np.argsort(-masked, axis=1, kind="stable")[:, :k]
        for row in range(len(self.tasks)):
            keep = top[row][np.isfinite(masked[row, top[row]])]
            if len(keep):
                self.hard[row] = self.pool[keep]

    @property
    def usable(self) -> bool:
        return len(self.positives[0]) > 0 and any(len(n) for n in self.negatives)

    def epoch(self, rng: np.random.Generator) -> tuple[IntArray, IntArray, NDArray[np.float32]]:
        pt, pp = self.positives
        keep = np.array([len(self.negatives[self.task_row[int(t)]]) > 0 for t in pt])
        pt, pp = pt[keep], pp[keep]
        if 0 < len(pt) < self.min_positives:
            # Few positives (no noise handling, experts): resample them, so that an
            # epoch has enough optimiser steps for early stopping to see progress.
            extra = rng.integers(len(pt), size=self.min_positives - len(pt))
            pt, pp = np.concatenate([pt, pt[extra]]), np.concatenate([pp, pp[extra]])
        neg = np.empty(len(pt), dtype=np.int64)
        hard = rng.random(len(pt)) < self.hard_fraction
        for k, t in enumerate(pt):
            row = self.task_row[int(t)]
            choices = self.hard[row] if hard[k] else self.negatives[row]
            neg[k] = choices[rng.integers(len(choices))]
        tasks = np.concatenate([pt, pt])
        pool = np.concatenate([pp, neg])
        y = np.concatenate([np.ones(len(pt)), np.zeros(len(pt))]).astype(np.float32)
        order = rng.permutation(len(tasks))
        return tasks[order], pool[order], y[order]


class EarlyStopping:
    """Keeps the weights of the epoch with the least validation error, and says when
    ``patience`` epochs have passed without improvement. Without validation the net
    trains for all ``epochs`` and keeps its last weights."""

    def __init__(self, net: nn.Module, patience: int, epochs: int) -> None:
        self.net = net
        self.patience = patience
        self.curve: list[float] = []
        self.best_error = math.inf
        self.best_epoch = epochs
        self.since_best = 0
        self.best_state: dict[str, Tensor] | None = None

    def _keep(self, error: float, epochs_done: int) -> None:
        self.best_error, self.best_epoch, self.since_best = error, epochs_done, 0
        self.best_state = {k: v.clone() for k, v in self.net.state_dict().items()}

    def start(self, error: float) -> None:
        """The validation error before the first epoch."""
        self.curve.append(error)
        self._keep(error, 0)

    def update(self, epoch: int, error: float) -> bool:
        """Record the error after ``epoch`` (0-based); True when training should stop."""
        self.curve.append(error)
        if error < self.best_error - 1e-9:
            self._keep(error, epoch + 1)
            return False
        self.since_best += 1
        return self.since_best >= self.patience

    def finish(self) -> tuple[int, list[float]]:
        """Restore the best weights; (epochs to train for on all data, validation curve)."""
        if self.best_state is not None:
            self.net.load_state_dict(self.best_state)
        self.net.eval()
        return max(self.best_epoch, 1), self.curve


class TorchPoolModel(PoolModel):
    """A pool model with a torch network over standardised trajectory features.

    Holds what ``ours*`` and ``dme`` save alike: vocabulary, input sizes, training
    history, the trajectory standardiser, the pool's features and the weights.
    Subclasses build the network (:meth:`make_net`) and whatever they precompute
    over the pool for fast scoring (:meth:`_build_cache`).
    """

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.net_: nn.Module | None = None
        self.vocabulary_ = Vocabulary(())
        self.standardizer_: Standardizer | None = None
        self.pool_features_ = np.zeros((0, 0), dtype=np.float32)
        self.dims_: tuple[int, int, int] = (0, 0, 0)
        self.history_: dict[str, Any] = {}

    def make_net(self) -> nn.Module:
        """A fresh, untrained network for ``self.dims_`` and the configuration."""
        raise NotImplementedError

    def _build_cache(self) -> None:
        """Precompute the pool's share of the scores after fitting or loading."""
        raise NotImplementedError

    # -- persistence -------------------------------------------------------------------
    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        assert self.standardizer_ is not None
        state["vocabulary"] = list(self.vocabulary_.words)
        state["dims"] = list(self.dims_)
        state["history"] = self.history_
        arrays["trajectory_mean"] = self.standardizer_.mean
        arrays["trajectory_scale"] = self.standardizer_.scale
        arrays["pool_features"] = self.pool_features_
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        try:
            self.vocabulary_ = Vocabulary(tuple(str(w) for w in state["vocabulary"]))
            dims = [int(d) for d in state["dims"]]
            self.dims_ = (dims[0], dims[1], dims[2])
            self.history_ = dict(state.get("history", {}))
            self.standardizer_ = Standardizer(
                arrays["trajectory_mean"].astype(np.float32),
                arrays["trajectory_scale"].astype(np.float32),
            )
            self.pool_features_ = arrays["pool_features"].astype(np.float32)
        except (KeyError, IndexError, TypeError) as error:
            raise ModelFileError(f"{self.name}: saved state is incomplete ({error})") from None

    def save_weights(self, directory: Path) -> None:
        assert self.net_ is not None
        torch.save(self.net_.state_dict(), directory / "weights.pt")

    def load_weights(self, directory: Path) -> None:
        path = directory / "weights.pt"
        if not path.is_file():
            raise ModelFileError(f"{directory} has no weights.pt")
        try:
            net = self.make_net()
            net.load_state_dict(torch.load(path, weights_only=True))
        except (RuntimeError, OSError, KeyError) as error:
            raise ModelFileError(f"{path}: cannot load weights ({error})") from None
        self.net_ = net
        self._build_cache()


class DeepModelBase(TorchPoolModel):
    """Shared training and inference of the four ``ours*`` models."""

    config_class: ClassVar[type[ModelConfig]] = DeepConfig
    source: ClassVar[PoolSource] = "crowd"
    multimodal: ClassVar[bool] = True
    noise_handling: ClassVar[bool] = True

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.net_: PairNet | None = None
        self.cache_: list[Tensor] = []

    @property
    def cfg(self) -> DeepConfig:
        assert isinstance(self.config, DeepConfig)
        return self.config

    # -- training ----------------------------------------------------------------------
    def training_data(self, train: Dataset) -> TrainingData:
        return prepare(train, source=self.source)

    def training_labels(self, data: TrainingData) -> NDArray[np.int8]:
        return data.labels(self.cfg.noise) if self.noise_handling else data.own_labels()

    def candidate_set(self) -> str:
        """The candidate pool at inference: ``"trusted"`` applies the noise model (so only
        with noise handling); the ablation without it always uses every trajectory."""
        return self.cfg.candidates if self.noise_handling else "all"

    def make_member(self) -> PairNet:
        cls = MultimodalNet if self.multimodal else ConcatNet
        return cls(self.dims_, self.cfg)

    def make_net(self) -> PairNet:
        if self.cfg.ensemble == 1:
            return self.make_member()
        return EnsembleNet([self.make_member() for _ in range(self.cfg.ensemble)])

    def _sampler(
        self, data: TrainingData, labels: NDArray[np.int8], tasks: IntArray, pool: IntArray
    ) -> PairSampler:
        cfg = self.cfg
        return PairSampler(
            labels,
            data.consensus_to_pool,
            tasks,
            pool,
            cfg.hard_negative_fraction if self.noise_handling else 0.0,
            cfg.hard_negatives_per_task,
            cfg.min_positives_per_epoch,
        )

    def fit(self, train: Dataset) -> DeepModelBase:
        cfg = self.cfg
        data = self.training_data(train)
        labels = self.training_labels(data)
        if not (labels == 1).any() or not (labels == 0).any():
            raise InsufficientDataError(
                f"{self.name}: the training data gives no positive or no negative pair "
                f"(thresholds {cfg.noise})"
            )
        self.vocabulary_ = data.vocabulary
        self.standardizer_ = Standardizer.fit(data.trajectory_features)
        xp = torch.from_numpy(data.point_features.astype(np.float32))
        xl = torch.from_numpy(language_input(data.language_features))
        xt_np = self.standardizer_(data.trajectory_features)
        xt = torch.from_numpy(xt_np)
        self.dims_ = (xp.shape[1], xl.shape[1], xt.shape[1])
        arrays = (xp, xl, xt)
        all_tasks = np.arange(len(data.tasks), dtype=np.int64)
        all_pool = np.arange(len(data.pool), dtype=np.int64)
        trusted = self.candidate_set() == "trusted"
        history: dict[str, Any] = {"validation": [], "epochs": []}
        members: list[PairNet] = []
        with seeded(cfg.seed):
            epochs = cfg.epochs
            for k in range(cfg.ensemble):
                seed = cfg.seed + 1000 * k
                split = inner_split(data, cfg.validation_fraction, seed)
                net: PairNet | None = None
                # With refitting, the first member's early stopping sets the epoch count
                # of every member; without, each member stops on its own inner split.
                validate = k == 0 or not cfg.refit
                if validate and split.has_validation and cfg.epochs > 0:
                    sampler = self._sampler(data, labels, split.fit_tasks, split.fit_pool)
                    if sampler.usable:
                        candidates = (
                            trusted_pool(labels, split.fit_tasks, split.fit_pool)
                            if trusted
                            else split.fit_pool
                        )
                        val = (split.val_tasks, candidates, data.consensus_to_pool)
                        net, epochs, curve = self._train(arrays, sampler, cfg.epochs, val, seed)
                        history["validation"].append(curve)
                        if cfg.refit:
                            net = None
                if net is None:
                    sampler = self._sampler(data, labels, all_tasks, all_pool)
                    net, _, _ = self._train(arrays, sampler, epochs, None, seed)
                history["epochs"].append(epochs)
                members.append(net)
        self.net_ = members[0] if len(members) == 1 else EnsembleNet(members)
        self.net_.eval()
        self.history_ = history
        keep = trusted_pool(labels, all_tasks, all_pool) if trusted else all_pool
        self.pool_features_ = xt_np[keep]
        self.set_pool([data.pool[j].trajectory for j in keep], [data.pool[j].uuid for j in keep])
        self._build_cache()
        self.fitted_ = True
        return self

    def _train(
        self,
        arrays: tuple[Tensor, Tensor, Tensor],
        sampler: PairSampler,
        epochs: int,
        validation: tuple[IntArray, IntArray, FloatArray] | None,
        seed: int,
    ) -> tuple[PairNet, int, list[float]]:
        """Pre-train, then fine-tune for ``epochs`` (with early stopping on
        ``validation`` when given). Returns the net, the best epoch count and the
        validation curve."""
        cfg = self.cfg
        xp, xl, xt = arrays
        rng = np.random.default_rng([seed, 1])
        net = self.make_member()
        ti, pj, _ = sampler.epoch(rng)
        net.pretrain(
            xp,
            xl,
            xt,
            (torch.from_numpy(ti), torch.from_numpy(pj)),
            cfg.pretrain,
            cfg.max_norm,
            rng,
        )
        net.max_norm_(cfg.max_norm)
        optimiser = torch.optim.Adam(
            net.parameters(), lr=cfg.learning_rate, weight_decay=cfg.weight_decay
        )
        stopper = EarlyStopping(net, cfg.patience, epochs)
        if validation is not None:
            stopper.start(self._validate(net, arrays, validation))
        bar = tqdm(range(epochs), desc=f"{self.name} fine-tuning", disable=not cfg.progress)
        for epoch in bar:
            net.train()
            tasks, pool, y = sampler.epoch(rng)
            for start in range(0, len(y), cfg.batch_size):
                t = torch.from_numpy(tasks[start : start + cfg.batch_size])
                p = torch.from_numpy(pool[start : start + cfg.batch_size])
                target = torch.from_numpy(y[start : start + cfg.batch_size])
                loss = nn.functional.binary_cross_entropy_with_logits(
                    net.logits(xp[t], xl[t], xt[p]), target
                )
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                net.max_norm_(cfg.max_norm)
            if cfg.mine_negatives and self.noise_handling:
                sampler.mine(self._scores(net, arrays, sampler.tasks, sampler.pool))
            report("epoch", epoch + 1, epochs, model=self.name)
            if validation is not None:
                error = self._validate(net, arrays, validation)
                bar.set_postfix(validation=f"{error:.2f}")
                if stopper.update(epoch, error):
                    break
        bar.close()
        epochs_used, curve = stopper.finish()
        return net, epochs_used, curve

    @staticmethod
    @torch.no_grad()
    def _scores(
        net: PairNet, arrays: tuple[Tensor, Tensor, Tensor], tasks: IntArray, pool: IntArray
    ) -> FloatArray:
        """(len(tasks), len(pool)) logits in eval mode, in chunks of queries."""
        xp, xl, xt = arrays
        net.eval()
        cache = net.pool_cache(xt[torch.from_numpy(pool)])
        out = []
        for start in range(0, len(tasks), 32):
            t = torch.from_numpy(tasks[start : start + 32])
            out.append(net.score_queries(xp[t], xl[t], cache).double().numpy())
        net.train()
        return np.concatenate(out) if out else np.zeros((0, len(pool)))

    @classmethod
    def _validate(
        cls,
        net: PairNet,
        arrays: tuple[Tensor, Tensor, Tensor],
        validation: tuple[IntArray, IntArray, FloatArray],
    ) -> float:
        tasks, pool, dtw = validation
        scores = cls._scores(net, arrays, tasks, pool)
        return transfer_error(scores, dtw[np.ix_(tasks, pool)])

    # -- inference ---------------------------------------------------------------------
    def _build_cache(self) -> None:
        assert self.net_ is not None
        self.net_.eval()
        with torch.no_grad():
            self.cache_ = [
                c.contiguous() for c in self.net_.pool_cache(torch.from_numpy(self.pool_features_))
            ]

    def query_features(self, points: PointCloud, instruction: str) -> tuple[Tensor, Tensor]:
        from robobarista_core.learning.features import FeatureConfig

        xp = point_input(points, FeatureConfig())
        xl = language_input(self.vocabulary_.encode(instruction))
        return torch.from_numpy(xp)[None, :], torch.from_numpy(xl)[None, :]

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        self.check_fitted()
        assert self.net_ is not None
        xp, xl = self.query_features(points, instruction)
        with torch.no_grad():
            return self.net_.score_queries(xp, xl, self.cache_)[0].double().numpy()


@register
class OursNoMultimodal(DeepModelBase):
    name = "ours-no-multimodal"
    title = "Ours w/o multi-modal"
    multimodal = False


@register
class OursNoNoise(DeepModelBase):
    name = "ours-no-noise"
    title = "Ours w/o noise handling"
    noise_handling = False


@register
class OursExperts(DeepModelBase):
    name = "ours-experts"
    title = "Ours with experts"
    source = "expert"
    needs_experts = True

    def training_data(self, train: Dataset) -> TrainingData:
        if not any(obj.expert for obj in train.objects.values()):
            raise InsufficientDataError(
                f"{self.name} is trained on expert demonstrations, and the training set "
                f"({len(train.objects)} objects) has none"
            )
        return super().training_data(train)


@register
class Ours(DeepModelBase):
    name = "ours"
    title = "Ours (deep multimodal)"
