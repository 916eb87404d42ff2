"""Training of ``ours`` and its ablations: balanced pair sampling with hard negatives,
layer-wise pre-training, then fine-tuning with early stopping.

Hand-written: the seed paper's procedure (pre-trained sparse de-noising auto-encoder
layers, then NLL fine-tuning on noise-handled pairs) is no library's.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn
from tqdm import tqdm

from robobarista_core.learning.models.common.neural import EarlyStopping, adam
from robobarista_core.learning.models.deep.configuration import DeepConfig
from robobarista_core.learning.models.deep.networks import PairNet
from robobarista_core.learning.progress import report
from robobarista_core.learning.validation import transfer_error

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Tensor = torch.Tensor
Inputs = tuple[Tensor, Tensor, Tensor]
#: Validation tasks, their candidate pool indices, and DTW-MT of consensus to pool.
Validation = tuple[IntArray, IntArray, FloatArray]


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


def train_pair_net(
    net: PairNet,
    arrays: Inputs,
    sampler: PairSampler,
    epochs: int,
    validation: Validation | None,
    seed: int,
    config: DeepConfig,
    *,
    mine: bool,
    description: str,
) -> tuple[PairNet, int, list[float]]:
    """Pre-train ``net``, then fine-tune it for ``epochs`` (with early stopping on
    ``validation`` when given; hard negatives re-mined after each epoch when ``mine``).
    Returns the net, the best epoch count and the validation curve."""
    xp, xl, xt = arrays
    rng = np.random.default_rng([seed, 1])
    ti, pj, _ = sampler.epoch(rng)
    net.pretrain(
        xp,
        xl,
        xt,
        (torch.from_numpy(ti), torch.from_numpy(pj)),
        config.pretrain,
        config.max_norm,
        rng,
    )
    net.max_norm_(config.max_norm)
    optimiser = adam(net.parameters(), config.learning_rate, config.weight_decay)
    stopper = EarlyStopping(net, config.patience, epochs)
    if validation is not None:
        stopper.start(validation_error(net, arrays, validation, config.validation_clip))
    bar = tqdm(range(epochs), desc=f"{description} fine-tuning", disable=not config.progress)
    for epoch in bar:
        net.train()
        tasks, pool, y = sampler.epoch(rng)
        for start in range(0, len(y), config.batch_size):
            t = torch.from_numpy(tasks[start : start + config.batch_size])
            p = torch.from_numpy(pool[start : start + config.batch_size])
            target = torch.from_numpy(y[start : start + config.batch_size])
            loss = nn.functional.binary_cross_entropy_with_logits(
                net.logits(xp[t], xl[t], xt[p]), target
            )
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            net.max_norm_(config.max_norm)
        if mine:
            sampler.mine(pair_scores(net, arrays, sampler.tasks, sampler.pool))
        report("epoch", epoch + 1, epochs, model=description)
        validate = (
            None
            if validation is None
            else partial(validation_error, net, arrays, validation, config.validation_clip)
        )
        if stopper.after_epoch(epoch, bar, validate):
            break
    bar.close()
    epochs_used, curve = stopper.finish()
    return net, epochs_used, curve


@torch.no_grad()
def pair_scores(net: PairNet, arrays: Inputs, tasks: IntArray, pool: IntArray) -> FloatArray:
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


def validation_error(net: PairNet, arrays: Inputs, validation: Validation, clip: float) -> float:
    """Transfer error of the argmax over the validation candidates (clipped DTW-MT)."""
    tasks, pool, dtw = validation
    scores = pair_scores(net, arrays, tasks, pool)
    return transfer_error(scores, dtw[np.ix_(tasks, pool)], clip)
