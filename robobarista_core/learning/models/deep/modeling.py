"""``ours`` and its ablations: the models (training set-up, candidate pool, inference).

See the package docstring for the model and its training.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch
from numpy.typing import NDArray

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig
from robobarista_core.learning.models.common.neural import (
    Standardizer,
    TorchPoolModel,
    language_input,
    seeded,
    trusted_pool,
)
from robobarista_core.learning.models.deep.configuration import DeepConfig
from robobarista_core.learning.models.deep.networks import (
    ConcatNet,
    EnsembleNet,
    MultimodalNet,
    PairNet,
)
from robobarista_core.learning.models.deep.training import (
    Inputs,
    PairSampler,
    Validation,
    train_pair_net,
)
from robobarista_core.learning.training_data import (
    InsufficientDataError,
    NoiseConfig,
    TrainingData,
)
from robobarista_core.learning.validation import InnerSplit, inner_split

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Tensor = torch.Tensor


class DeepModelBase(TorchPoolModel):
    """Shared training and inference of the four ``ours*`` models."""

    config_class: ClassVar[type[ModelConfig]] = DeepConfig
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
    def reference_distances(self, data: TrainingData) -> FloatArray:
        """(T, P) what the labels and hard negatives are measured against: DTW-MT to each
        task's consensus (noise handling), else to the nearest of its own demonstrations
        (every demonstration trusted, bad ones too: the ablation)."""
        return data.consensus_to_pool if self.noise_handling else data.demonstrations_to_pool()

    def training_labels(self, data: TrainingData) -> NDArray[np.int8]:
        return data.threshold_labels(self.reference_distances(data), self.cfg.noise)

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
            self.reference_distances(data),
            tasks,
            pool,
            cfg.hard_negative_fraction,
            cfg.hard_negatives_per_task,
            cfg.min_positives_per_epoch,
        )

    def _fit(self, train: Dataset) -> None:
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
            epochs, noise = cfg.epochs, cfg.noise
            for k in range(cfg.ensemble):
                seed = cfg.seed + 1000 * k
                split = inner_split(data, cfg.validation_fraction, seed)
                net: PairNet | None = None
                # With refitting, the first member's early stopping sets the epoch count
                # (and, with a noise grid, the thresholds) of every member; without,
                # each member stops on its own inner split.
                validate = k == 0 or not cfg.refit
                if validate and split.has_validation and cfg.epochs > 0:
                    options = self._noise_options(data, labels) if k == 0 else [(noise, labels)]
                    fits = [
                        (candidate, option, fit)
                        for candidate, option in options
                        if (fit := self._validated_fit(data, arrays, option, split, seed, trusted))
                    ]
                    if fits:
                        # min() keeps the first of equals: ``noise`` on a tie.
                        noise, labels, (net, epochs, curve) = min(fits, key=lambda f: min(f[2][2]))
                        history["validation"].append(curve)
                        if len(options) > 1:
                            history["noise"] = [noise.positive_below, noise.negative_above]
                            history["noise_validation"] = {
                                f"{n.positive_below:g}/{n.negative_above:g}": min(f[2])
                                for n, _, f in fits
                            }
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

    def _noise_options(
        self, data: TrainingData, labels: NDArray[np.int8]
    ) -> list[tuple[NoiseConfig, NDArray[np.int8]]]:
        """The thresholds to validate and their labels: ``noise`` (whose ``labels`` are
        given), then those of ``noise_grid`` that give positive and negative pairs."""
        reference = self.reference_distances(data)
        options = [(self.cfg.noise, labels)]
        for noise in self.cfg.noise_candidates()[1:]:
            option = data.threshold_labels(reference, noise)
            if (option == 1).any() and (option == 0).any():
                options.append((noise, option))
        return options

    def _validated_fit(
        self,
        data: TrainingData,
        arrays: Inputs,
        labels: NDArray[np.int8],
        split: InnerSplit,
        seed: int,
        trusted: bool,
    ) -> tuple[PairNet, int, list[float]] | None:
        """A member fitted on ``split``'s fitting objects with early stopping on its
        validation objects (the net, its best epoch count, the validation curve); None
        when the split gives no usable pair."""
        sampler = self._sampler(data, labels, split.fit_tasks, split.fit_pool)
        if not sampler.usable:
            return None
        candidates = (
            trusted_pool(labels, split.fit_tasks, split.fit_pool) if trusted else split.fit_pool
        )
        val = (split.val_tasks, candidates, data.consensus_to_pool)
        return self._train(arrays, sampler, self.cfg.epochs, val, seed)

    def _train(
        self,
        arrays: Inputs,
        sampler: PairSampler,
        epochs: int,
        validation: Validation | None,
        seed: int,
    ) -> tuple[PairNet, int, list[float]]:
        return train_pair_net(
            self.make_member(),
            arrays,
            sampler,
            epochs,
            validation,
            seed,
            self.cfg,
            mine=self.cfg.mine_negatives,
            description=self.name,
        )

    # -- inference ---------------------------------------------------------------------
    def _build_cache(self) -> None:
        assert self.net_ is not None
        self.net_.eval()
        with torch.no_grad():
            self.cache_ = [
                c.contiguous() for c in self.net_.pool_cache(torch.from_numpy(self.pool_features_))
            ]

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        self.check_fitted()
        assert self.net_ is not None
        xp, xl = self.query_inputs(points, instruction)
        with torch.no_grad():
            return self.net_.score_queries(xp, xl, self.cache_)[0].double().numpy()


class OursNoMultimodal(DeepModelBase):
    name = "ours-no-multimodal"
    title = "Ours w/o multi-modal"
    multimodal = False


class OursNoNoise(DeepModelBase):
    name = "ours-no-noise"
    title = "Ours w/o noise handling"
    noise_handling = False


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


class Ours(DeepModelBase):
    name = "ours"
    title = "Ours (deep multimodal)"
