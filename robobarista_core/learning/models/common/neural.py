"""The small torch toolkit of the neural models (``ours*`` and ``dme``).

Hand-written on purpose: the seed paper's networks are layer-wise pre-trained
sparse de-noising auto-encoders with max-norm constraints, blocks that no library
ships in this form. Here: reproducible seeding, fits with subnormal floats flushed,
the trajectory standardiser, the input encodings, :class:`Joint` (one hidden layer
over several inputs, so that a query-independent input's share can be cached),
layer-wise auto-encoder pre-training, Adam, early stopping, and
:class:`TorchPoolModel` (what the neural pool models save alike).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Self

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig, ModelFileError, PoolModel
from robobarista_core.learning.features import FeatureConfig, Vocabulary, point_cloud_features
from robobarista_core.learning.models.common.configuration import AutoencoderConfig
from robobarista_core.learning.training_data import TrainingData

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Tensor = torch.Tensor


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


@contextlib.contextmanager
def denormals_flushed() -> Iterator[None]:
    """Treat subnormal floats as zero in this thread while the block runs, then go back to
    torch's default (off).

    Adam's second moments of weights that see (almost) no gradient, such as those of
    always-empty occupancy cells, decay geometrically into the subnormal range, where
    every CPU operation on them takes a slow path: without this, a fit of ``ours`` spent
    about 40 % of its time on such values. A fit stays as reproducible as before, but not
    always bit for bit the one made with them kept: on the default set, ``ours`` (folds 1
    and 2), ``dme`` and ``ours-no-multimodal`` (fold 3) scored exactly as before, while on
    ``ours-no-noise``'s fold 5 the lost last bits tipped early stopping (18 epochs, not 23),
    as a change of seed would."""
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


@contextlib.contextmanager
def torch_threads(count: int) -> Iterator[None]:
    """Run the block on ``count`` torch threads, then give back the count found before."""
    previous = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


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


def point_input(points: PointCloud, config: FeatureConfig) -> NDArray[np.float32]:
    """The two occupancy grids of a part-frame point cloud, the point-cloud input."""
    return point_cloud_features(points, config).astype(np.float32)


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
        """Scale each unit's incoming weights (over every input) to norm ≤ ``limit``.

        Runs after every optimiser step, so it skips the scaling when no unit is over
        the limit (multiplying by 1 changes nothing)."""
        if limit <= 0:
            return
        weights = [part.weight for part in self.parts if isinstance(part, nn.Linear)]
        squared = (weights[0] ** 2).sum(dim=1)
        for weight in weights[1:]:
            squared = squared + (weight**2).sum(dim=1)
        factor = torch.clamp(limit / (torch.sqrt(squared) + 1e-12), max=1.0)
        if bool((factor < 1.0).any()):
            for weight in weights:
                weight.mul_(factor[:, None])


def adam(
    params: Iterable[nn.Parameter], learning_rate: float, weight_decay: float = 0.0
) -> torch.optim.Adam:
    """Adam over ``params`` with torch's multi-tensor ("foreach") update. On the CPU
    torch otherwise updates one tensor at a time: some ten small operations per
    parameter and step, which for these small nets was 40 % of a fit. The arithmetic is
    the same, so the weights are bit for bit those of the one-tensor update."""
    return torch.optim.Adam(params, lr=learning_rate, weight_decay=weight_decay, foreach=True)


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
    optimiser = adam(params, config.learning_rate)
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

    def after_epoch(self, epoch: int, bar: Any, validate: Callable[[], float] | None) -> bool:
        """The end of ``epoch`` (0-based) of a training loop with a progress ``bar``: the
        validation error measured (when there is validation), shown and recorded; True
        when training should stop."""
        if validate is None:
            return False
        error = validate()
        bar.set_postfix(validation=f"{error:.2f}")
        return self.update(epoch, error)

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

    def fit(self, train: Dataset) -> Self:
        """The base class's, with subnormal floats flushed to zero (:func:`denormals_flushed`)."""
        with denormals_flushed():
            return super().fit(train)

    def training_data(self, train: Dataset) -> TrainingData:
        """The base class's, with torch's number of threads kept: the DTW-MT matrices run
        on numba's OpenMP threading layer, whose parallel kernels leave OpenMP's thread
        count (which torch shares) at every core. A fit on one torch thread (as in
        cross-validation, a worker or the benchmarks) then trained on two, whose
        barriers on these small matrices cost about as much CPU again."""
        with torch_threads(torch.get_num_threads()):
            return super().training_data(train)

    def make_net(self) -> nn.Module:
        """A fresh, untrained network for ``self.dims_`` and the configuration."""
        raise NotImplementedError

    def _build_cache(self) -> None:
        """Precompute the pool's share of the scores after fitting or loading."""
        raise NotImplementedError

    def query_inputs(self, points: PointCloud, instruction: str) -> tuple[Tensor, Tensor]:
        """The (1, ·) point-cloud and language inputs of a query."""
        xp = point_input(points, self.config.features)
        xl = language_input(self.vocabulary_.encode(instruction))
        return torch.from_numpy(xp)[None, :], torch.from_numpy(xl)[None, :]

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
