"""``dme``: the deep multimodal embedding of Sung, Lenz and Saxena (2016/17).

The (point cloud, language) pair and the trajectory are embedded in one space,
x ↦ f(p, l) and τ ↦ g(τ), both unit-normalised; similarity is their inner product
(cosine). Training minimises a loss-augmented margin ranking loss whose margin
comes from DTW-MT: for a task i with consensus τ*_i, a positive τ⁺ (a trajectory
below ``positive_below`` DTW-MT to τ*_i) and every pool trajectory τ_j,

    max(0, m·min(Δ(τ*_i, τ_j), cap)/cap + s(x_i, τ_j) − s(x_i, τ⁺)),

averaged over the ``hard_k`` most violating τ_j (loss-augmented inference: the
trajectories that are both far from the consensus and scored high). Trajectories
near the consensus have a near-zero margin, so the noisy crowd is handled by the
margin itself. Each branch's first layer can be pre-trained as a sparse de-noising
auto-encoder (as in ``ours``; off by default: it did not help under inner
cross-validation); epochs are chosen by early stopping on an inner
validation split of the training objects, then the model is refitted on all of them.

Inference: the nearest neighbour (highest similarity) among the pool trajectories,
whose embeddings are computed once; a query is one small matrix-vector product.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn
from tqdm import tqdm

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig, register
from robobarista_core.learning.features import FeatureConfig
from robobarista_core.learning.models.deep import (
    AutoencoderConfig,
    EarlyStopping,
    IntArray,
    Joint,
    Standardizer,
    TorchPoolModel,
    _check,
    check_candidates,
    check_positive_int,
    check_range,
    inner_split,
    language_input,
    point_input,
    pretrain_layer,
    seeded,
    transfer_error,
    trusted_pool,
)
from robobarista_core.learning.progress import report
from robobarista_core.learning.training_data import (
    InsufficientDataError,
    NoiseConfig,
    TrainingData,
    prepare,
)

FloatArray = NDArray[np.float64]
Tensor = torch.Tensor


@dataclass(frozen=True)
class DMEConfig(ModelConfig):
    """Hyper-parameters of ``dme`` (chosen by inner cross-validation on training objects)."""

    noise: NoiseConfig = field(default_factory=lambda: NoiseConfig(8.0, 16.0))
    h1_point: int = 64
    h1_language: int = 32
    h1_trajectory: int = 64
    h2: int = 64
    embedding: int = 32
    dropout: float = 0.0
    margin: float = 1.0
    margin_cap: float = 30.0
    hard_k: int = 3
    max_norm: float = 3.0
    weight_decay: float = 1e-4
    learning_rate: float = 1e-3
    batch_size: int = 16
    epochs: int = 120
    patience: int = 25
    validation_fraction: float = 0.2
    refit: bool = True
    candidates: str = "all"
    pretrain: AutoencoderConfig = field(default_factory=lambda: AutoencoderConfig(epochs=0))
    progress: bool = False

    @classmethod
    def quick(cls) -> DMEConfig:
        """Tiny budgets: trains in about a second on a small dataset."""
        return cls(epochs=5, patience=3)

    def __post_init__(self) -> None:
        _check(isinstance(self.noise, NoiseConfig), "noise must be a NoiseConfig")
        _check(
            isinstance(self.pretrain, AutoencoderConfig), "pretrain must be an AutoencoderConfig"
        )
        for name in (
            "h1_point",
            "h1_language",
            "h1_trajectory",
            "h2",
            "embedding",
            "hard_k",
            "batch_size",
            "patience",
        ):
            check_positive_int(name, getattr(self, name))
        check_positive_int("epochs", self.epochs, 0)
        check_range("dropout", self.dropout, 0.0, 0.9)
        check_range("margin", self.margin, 0.0, 2.0)
        check_range("margin_cap", self.margin_cap, 1e-3, 1e3)
        check_range("max_norm", self.max_norm, 0.0, 1e6)
        check_range("weight_decay", self.weight_decay, 0.0, 1.0)
        check_range("learning_rate", self.learning_rate, 1e-7, 1.0)
        check_range("validation_fraction", self.validation_fraction, 0.0, 0.5)
        check_candidates(self.candidates)
        _check(isinstance(self.refit, bool), "refit must be a bool")
        _check(isinstance(self.progress, bool), "progress must be a bool")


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


@register
class DMEModel(TorchPoolModel):
    name = "dme"
    title = "Deep multimodal embedding (Sung et al. 2017)"
    config_class: ClassVar[type[ModelConfig]] = DMEConfig

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.net_: EmbeddingNet | None = None
        self.pool_embedding_ = torch.zeros(0, 0)

    @property
    def cfg(self) -> DMEConfig:
        assert isinstance(self.config, DMEConfig)
        return self.config

    def make_net(self) -> EmbeddingNet:
        return EmbeddingNet(self.dims_, self.cfg)

    def fit(self, train: Dataset) -> DMEModel:
        cfg = self.cfg
        data = prepare(train)
        labels = data.labels(cfg.noise)
        if not (labels == 1).any():
            raise InsufficientDataError(f"{self.name}: no positive pair under {cfg.noise}")
        self.vocabulary_ = data.vocabulary
        self.standardizer_ = Standardizer.fit(data.trajectory_features)
        xt_np = self.standardizer_(data.trajectory_features)
        arrays = (
            torch.from_numpy(data.point_features.astype(np.float32)),
            torch.from_numpy(language_input(data.language_features)),
            torch.from_numpy(xt_np),
        )
        self.dims_ = (arrays[0].shape[1], arrays[1].shape[1], arrays[2].shape[1])
        split = inner_split(data, cfg.validation_fraction, cfg.seed)
        epochs = cfg.epochs
        history: dict[str, Any] = {"validation": []}
        self.net_ = None
        with seeded(cfg.seed):
            if split.has_validation and cfg.epochs > 0:
                # Validation ranks the candidates inference would rank; training
                # still contrasts against every fitting trajectory.
                val_split = split
                if cfg.candidates == "trusted":
                    val_split = dataclasses.replace(
                        split, fit_pool=trusted_pool(labels, split.fit_tasks, split.fit_pool)
                    )
                net, epochs, curve = self._train(
                    data, labels, arrays, split.fit_tasks, split.fit_pool, cfg.epochs, val_split
                )
                history["validation"] = curve
                if not cfg.refit:
                    self.net_ = net
            if self.net_ is None:
                everything = np.arange(len(data.tasks), dtype=np.int64)
                pool = np.arange(len(data.pool), dtype=np.int64)
                self.net_, _, _ = self._train(data, labels, arrays, everything, pool, epochs, None)
        history["epochs"] = epochs
        self.history_ = history
        keep = np.arange(len(data.pool), dtype=np.int64)
        if cfg.candidates == "trusted":
            keep = trusted_pool(labels, np.arange(len(data.tasks), dtype=np.int64), keep)
        self.pool_features_ = xt_np[keep]
        self.set_pool([data.pool[j].trajectory for j in keep], [data.pool[j].uuid for j in keep])
        self._build_cache()
        self.fitted_ = True
        return self

    def _train(
        self,
        data: TrainingData,
        labels: NDArray[np.int8],
        arrays: tuple[Tensor, Tensor, Tensor],
        tasks: IntArray,
        pool: IntArray,
        epochs: int,
        split: Any,
    ) -> tuple[EmbeddingNet, int, list[float]]:
        cfg = self.cfg
        xp, xl, xt = arrays
        rng = np.random.default_rng([cfg.seed, 2])
        net = self.make_net()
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
        optimiser = torch.optim.Adam(
            net.parameters(), lr=cfg.learning_rate, weight_decay=cfg.weight_decay
        )
        stopper = EarlyStopping(net, cfg.patience, epochs)
        if split is not None:
            stopper.start(self._validate(net, arrays, data, split))
        rows = np.flatnonzero(usable)
        k = min(cfg.hard_k, len(pool))
        xt_pool = xt[p_idx]
        bar = tqdm(range(epochs), desc=f"{self.name} training", disable=not cfg.progress)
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
            report("epoch", epoch + 1, epochs, model=self.name)
            if split is not None:
                error = self._validate(net, arrays, data, split)
                bar.set_postfix(validation=f"{error:.2f}")
                if stopper.update(epoch, error):
                    break
        bar.close()
        epochs_used, curve = stopper.finish()
        return net, epochs_used, curve

    @staticmethod
    @torch.no_grad()
    def _validate(
        net: EmbeddingNet, arrays: tuple[Tensor, Tensor, Tensor], data: TrainingData, split: Any
    ) -> float:
        xp, xl, xt = arrays
        net.eval()
        t = torch.from_numpy(split.val_tasks)
        s = (
            net.embed_query(xp[t], xl[t])
            @ net.embed_trajectory(xt[torch.from_numpy(split.fit_pool)]).T
        )
        net.train()
        dtw = data.consensus_to_pool[np.ix_(split.val_tasks, split.fit_pool)]
        return transfer_error(s.double().numpy(), dtw)

    # -- inference ---------------------------------------------------------------------
    def _build_cache(self) -> None:
        assert self.net_ is not None
        self.net_.eval()
        with torch.no_grad():
            self.pool_embedding_ = self.net_.embed_trajectory(
                torch.from_numpy(self.pool_features_)
            ).contiguous()

    def embed(self, points: PointCloud, instruction: str) -> Tensor:
        """The (1, d) embedding of a query."""
        assert self.net_ is not None
        xp = torch.from_numpy(point_input(points, FeatureConfig()))[None, :]
        xl = torch.from_numpy(language_input(self.vocabulary_.encode(instruction)))[None, :]
        with torch.no_grad():
            return self.net_.embed_query(xp, xl)

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        self.check_fitted()
        with torch.no_grad():
            return (self.embed(points, instruction) @ self.pool_embedding_.T)[0].double().numpy()
