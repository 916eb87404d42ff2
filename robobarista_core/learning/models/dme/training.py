"""Training of ``dme``: a loss-augmented margin ranking loss with DTW-MT margins.

Hand-written: the loss is Sung et al.'s (margins from DTW-MT to the consensus,
averaged over the most violating trajectories), no library's.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import torch
from numpy.typing import NDArray
from tqdm import tqdm

from robobarista_core.learning.models.common.neural import EarlyStopping, adam, pretrain_layer
from robobarista_core.learning.models.dme.configuration import DMEConfig
from robobarista_core.learning.models.dme.networks import EmbeddingNet
from robobarista_core.learning.progress import report
from robobarista_core.learning.training_data import TrainingData
from robobarista_core.learning.validation import InnerSplit, transfer_error

IntArray = NDArray[np.int64]
Tensor = torch.Tensor
Inputs = tuple[Tensor, Tensor, Tensor]


def train_embedding(
    net: EmbeddingNet,
    data: TrainingData,
    labels: NDArray[np.int8],
    arrays: Inputs,
    tasks: IntArray,
    pool: IntArray,
    epochs: int,
    split: InnerSplit | None,
    config: DMEConfig,
    description: str,
) -> tuple[EmbeddingNet, int, list[float]]:
    """Train ``net`` on ``tasks`` against the trajectories ``pool`` for ``epochs`` (with
    early stopping on ``split``'s validation tasks when given). Returns the net, the best
    epoch count and the validation curve."""
    cfg = config
    xp, xl, xt = arrays
    rng = np.random.default_rng([cfg.seed, 2])
    t_idx = torch.from_numpy(tasks)
    p_idx = torch.from_numpy(pool)
    pretrain_layer(net.p1, [xp[t_idx]], [True], cfg.pretrain, cfg.max_norm, rng)
    pretrain_layer(net.l1, [xl[t_idx]], [True], cfg.pretrain, cfg.max_norm, rng)
    pretrain_layer(net.t1, [xt[p_idx]], [False], cfg.pretrain, cfg.max_norm, rng)
    sub_labels = labels[np.ix_(tasks, pool)]
    positives = [np.flatnonzero(row == 1) for row in sub_labels]
    usable = np.array([len(p) > 0 for p in positives])
    margin_all = torch.from_numpy(
        (
            cfg.margin
            * np.minimum(data.consensus_to_pool[np.ix_(tasks, pool)], cfg.margin_cap)
            / cfg.margin_cap
        ).astype(np.float32)
    )
    optimiser = adam(net.parameters(), cfg.learning_rate, cfg.weight_decay)
    stopper = EarlyStopping(net, cfg.patience, epochs)
    if split is not None:
        stopper.start(validation_error(net, arrays, data, split, cfg.validation_clip))
    rows = np.flatnonzero(usable)
    k = min(cfg.hard_k, len(pool))
    xt_pool = xt[p_idx]
    bar = tqdm(range(epochs), desc=f"{description} training", disable=not cfg.progress)
    for epoch in bar:
        net.train()
        order = rng.permutation(rows)
        for start in range(0, len(order), cfg.batch_size):
            batch = order[start : start + cfg.batch_size]
            pos = np.array([positives[r][rng.integers(len(positives[r]))] for r in batch])
            b = torch.from_numpy(batch)
            q = net.embed_query(xp[t_idx[b]], xl[t_idx[b]])  # (B, d)
            e = net.embed_trajectory(xt_pool)  # (P, d)
            s = q @ e.T  # (B, P)
            s_pos = s[torch.arange(len(batch)), torch.from_numpy(pos)]
            violation = torch.relu(margin_all[b] + s - s_pos[:, None])
            loss = torch.topk(violation, k, dim=1).values.mean()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            net.max_norm_(cfg.max_norm)
        report("epoch", epoch + 1, epochs, model=description)
        validate = (
            None
            if split is None
            else partial(validation_error, net, arrays, data, split, cfg.validation_clip)
        )
        if stopper.after_epoch(epoch, bar, validate):
            break
    bar.close()
    epochs_used, curve = stopper.finish()
    return net, epochs_used, curve


@torch.no_grad()
def validation_error(
    net: EmbeddingNet, arrays: Inputs, data: TrainingData, split: InnerSplit, clip: float
) -> float:
    """Transfer error of the nearest trajectory of the fitting pool, per validation task."""
    xp, xl, xt = arrays
    net.eval()
    t = torch.from_numpy(split.val_tasks)
    s = net.embed_query(xp[t], xl[t]) @ net.embed_trajectory(xt[torch.from_numpy(split.fit_pool)]).T
    net.train()
    dtw = data.consensus_to_pool[np.ix_(split.val_tasks, split.fit_pool)]
    return transfer_error(s.double().numpy(), dtw, clip)
