"""The one interface of every transfer model, and saving it.

A transfer model learns f : P × L → T. Following scikit-learn, ``__init__`` only
stores the configuration; :meth:`TransferModel.fit` learns from a training
:class:`~robobarista_core.dataset.Dataset` (each model's :meth:`TransferModel._fit`)
and returns ``self``, fitted; :meth:`TransferModel.rank` scores candidate
trajectories for a part-frame point cloud and an instruction;
:meth:`TransferModel.predict` returns the best one.

A model folder written by :meth:`TransferModel.save` holds ``model.json``
(registry name, library version, configuration, vocabulary, JSON state),
``arrays.npz`` (numeric state, including the candidate trajectories) and, for
torch models, ``weights.pt``; :func:`robobarista_core.learning.registry.load` reads it.
The registry of models by name is :mod:`robobarista_core.learning.registry`.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import shutil
import tempfile
import zlib
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np
from numpy.typing import NDArray

from robobarista_core.config import DTWConfig
from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.errors import ConfigError, RobobaristaError
from robobarista_core.learning.features import FeatureConfig
from robobarista_core.learning.training_data import PoolSource, TrainingData, prepare
from robobarista_core.trajectory import Trajectory

FORMAT_VERSION = 1


class NotFittedError(RobobaristaError):
    """A model was asked to predict before :meth:`TransferModel.fit`."""


class ModelFileError(RobobaristaError):
    """A saved model folder is missing, corrupt or of another version."""


@dataclass(frozen=True)
class Candidate:
    """A ranked trajectory: higher ``score`` is better; ``source`` names its origin."""

    trajectory: Trajectory
    score: float
    source: str


@dataclass(frozen=True)
class ModelConfig:
    """Base of every model's configuration: a dataclass validated in ``__post_init__``.

    Every model holds the feature sizes it computes its inputs with and the DTW-MT
    parameters of its training targets (consensus, noise labels, validation); both are
    saved with the model and used again when it is loaded.
    """

    seed: int = 0
    features: FeatureConfig = field(default_factory=FeatureConfig)
    dtw: DTWConfig = field(default_factory=DTWConfig)

    def __post_init__(self) -> None:
        check_int("seed", self.seed, 0)
        require(isinstance(self.features, FeatureConfig), "features must be a FeatureConfig")
        require(isinstance(self.dtw, DTWConfig), "dtw must be a DTWConfig")

    @classmethod
    def quick(cls) -> ModelConfig:
        """A configuration that trains in seconds (for demos and smoke runs); models with
        long training override it with smaller budgets."""
        return cls()

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ModelConfig:
        names = {f.name: f for f in dataclasses.fields(cls)}
        unknown = set(data) - set(names)
        if unknown:
            raise ConfigError(f"{cls.__name__} has no option(s) {sorted(unknown)}")
        return cls(**_revive(cls, data))


def require(condition: bool, message: str) -> None:
    """Raise :class:`ConfigError` with ``message`` unless ``condition``."""
    if not condition:
        raise ConfigError(message)


def check_int(name: str, value: int, minimum: int = 1) -> None:
    """``value`` is a whole number (not a bool) >= ``minimum``."""
    require(
        isinstance(value, int) and not isinstance(value, bool) and value >= minimum,
        f"{name} must be an integer >= {minimum}, got {value!r}",
    )


def check_range(name: str, value: float, low: float, high: float) -> None:
    """``value`` is a finite number in [low, high]."""
    require(
        isinstance(value, int | float) and math.isfinite(value) and low <= value <= high,
        f"{name} must lie in [{low}, {high}], got {value!r}",
    )


def check_grid(
    name: str, values: Sequence[float], *, allow_zero: bool = False
) -> tuple[float, ...]:
    """A non-empty grid of finite positive numbers (or >= 0), as a tuple of floats."""
    require(
        bool(values)
        and all(
            isinstance(v, int | float) and math.isfinite(v) and (v > 0 or (allow_zero and v == 0))
            for v in values
        ),
        f"{name} must be a non-empty list of numbers {'>=' if allow_zero else '>'} 0",
    )
    return tuple(float(v) for v in values)


def _revive(kind: Any, data: dict[str, Any]) -> dict[str, Any]:
    """Keyword arguments of dataclass ``kind`` from JSON, nested dataclasses rebuilt."""
    out = dict(data)
    defaults = kind()
    for f in dataclasses.fields(kind):
        default = getattr(defaults, f.name)
        if dataclasses.is_dataclass(default) and isinstance(out.get(f.name), dict):
            nested: Any = type(default)
            out[f.name] = nested(**_revive(nested, out[f.name]))
    return out


class TransferModel(ABC):
    """Base class of every transfer model. Subclasses set the class attributes."""

    #: Registry name, e.g. ``"ours"``.
    name: ClassVar[str]
    #: One-line description, as in the paper's table.
    title: ClassVar[str]
    config_class: ClassVar[type[ModelConfig]] = ModelConfig
    #: Models that cannot work without part labels or expert demonstrations say so.
    needs_part_labels: ClassVar[bool] = False
    needs_experts: ClassVar[bool] = False

    def __init__(self, config: ModelConfig | None = None) -> None:
        self.config = config if config is not None else self.config_class()
        if not isinstance(self.config, self.config_class):
            raise ConfigError(
                f"{self.name} takes a {self.config_class.__name__}, "
                f"got {type(self.config).__name__}"
            )
        self.fitted_ = False

    # -- the interface ---------------------------------------------------------------
    def fit(self, train: Dataset) -> Self:
        """Learn from ``train``; returns ``self``, fitted (a failed fit leaves it unfitted)."""
        self.fitted_ = False
        self._fit(train)
        self.fitted_ = True
        return self

    @abstractmethod
    def _fit(self, train: Dataset) -> None:
        """Learn the fitted attributes (names ending in ``_``) from ``train``."""

    @abstractmethod
    def rank(self, points: PointCloud, instruction: str, k: int = 10) -> list[Candidate]:
        """The ``k`` best candidate trajectories, best first. ``points`` in the part frame."""

    def predict(self, points: PointCloud, instruction: str) -> Trajectory:
        """The best trajectory (part frame) for this part and instruction."""
        return self.rank(points, instruction, k=1)[0].trajectory

    def check_fitted(self) -> None:
        if not self.fitted_:
            raise NotFittedError(f"model {self.name!r} is not fitted: call fit(train) first")

    # -- persistence -------------------------------------------------------------------
    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        """JSON-able state and named arrays; subclasses extend."""
        return {}, {}

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:  # noqa: B027
        """Restore what :meth:`get_state` returned; subclasses extend."""

    def save_weights(self, directory: Path) -> None:  # noqa: B027
        """Write framework weights (torch) into ``directory``; subclasses extend."""

    def load_weights(self, directory: Path) -> None:  # noqa: B027
        """Read what :meth:`save_weights` wrote; subclasses extend."""

    def save(self, directory: str | Path) -> Path:
        """Write the fitted model to ``directory`` (created; replaced atomically)."""
        from robobarista_core import __version__

        self.check_fitted()
        directory = Path(directory)
        directory.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=directory.parent))
        try:
            state, arrays = self.get_state()
            meta = {
                "format_version": FORMAT_VERSION,
                "library_version": __version__,
                "model": self.name,
                "config": self.config.to_json(),
                "state": state,
            }
            (staging / "model.json").write_text(json.dumps(meta, indent=1), encoding="utf-8")
            np.savez_compressed(staging / "arrays.npz", allow_pickle=False, **arrays)
            self.save_weights(staging)
            if directory.exists():
                shutil.rmtree(directory)
            staging.rename(directory)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
        return directory

    @classmethod
    def restore(cls, directory: Path, meta: dict[str, Any]) -> Self:
        """The fitted model saved in ``directory``, whose ``model.json`` held ``meta``."""
        model = cls(cls.config_class.from_json(meta["config"]))
        try:
            with np.load(directory / "arrays.npz", allow_pickle=False) as npz:
                arrays = {key: npz[key] for key in npz.files}
        except (OSError, ValueError) as error:
            raise ModelFileError(f"{directory / 'arrays.npz'}: {error}") from None
        model.set_state(meta.get("state", {}), arrays)
        model.load_weights(directory)
        model.fitted_ = True
        return model


# -- helpers for models whose candidates are training trajectories ---------------------
def query_digest(points: PointCloud, bag: NDArray[np.float64]) -> int:
    """A number that identifies a query by its points and its bag of known words
    (``Vocabulary.encode``), so that a seeded random choice is the same whatever the
    call order, and unknown words, which every model ignores, change nothing."""
    return zlib.crc32(points.xyz.tobytes() + np.ascontiguousarray(bag).tobytes())


def pack_trajectories(trajectories: list[Trajectory]) -> dict[str, NDArray[Any]]:
    """Trajectories as three arrays and offsets, for ``arrays.npz``."""
    lengths = np.array([len(t) for t in trajectories], dtype=np.int64)
    return {
        "traj_offsets": np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
        "traj_gripper": np.concatenate([t.gripper for t in trajectories]),
        "traj_translations": np.concatenate([t.translations for t in trajectories]),
        "traj_rotations": np.concatenate([t.rotations for t in trajectories]),
    }


def unpack_trajectories(arrays: dict[str, NDArray[Any]]) -> list[Trajectory]:
    offsets = arrays["traj_offsets"]
    return [
        Trajectory(
            arrays["traj_gripper"][a:b],
            arrays["traj_translations"][a:b],
            arrays["traj_rotations"][a:b],
        )
        for a, b in itertools.pairwise(offsets.tolist())
    ]


class PoolModel(TransferModel):
    """A model whose candidates are the trajectories seen in training (the pool).

    Subclasses implement :meth:`_fit` (learning from :meth:`training_data`, ending with
    :meth:`set_pool`) and :meth:`score_pool` (one score per pool trajectory, higher is
    better).
    """

    #: Which demonstrations the model learns from and draws its candidates from.
    source: ClassVar[PoolSource] = "crowd"

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.pool_: list[Trajectory] = []
        self.pool_sources_: list[str] = []

    def training_data(self, train: Dataset) -> TrainingData:
        """The prepared training data of ``train`` under this model's feature and DTW
        settings (cached, so the models of one fold share it)."""
        return prepare(
            train,
            source=self.source,
            feature_config=self.config.features,
            dtw_config=self.config.dtw,
        )

    def set_pool(self, trajectories: list[Trajectory], sources: list[str]) -> None:
        self.pool_ = list(trajectories)
        self.pool_sources_ = list(sources)

    @abstractmethod
    def score_pool(self, points: PointCloud, instruction: str) -> NDArray[np.float64]:
        """(P,) scores of the pool trajectories for this query."""

    def rank(self, points: PointCloud, instruction: str, k: int = 10) -> list[Candidate]:
        self.check_fitted()
        if k < 1:
            raise ConfigError(f"k must be >= 1, got {k}")
        scores = np.asarray(self.score_pool(points, instruction), dtype=np.float64)
        k = min(k, len(scores))
        # Stable: equal scores keep pool order, so rankings are deterministic.
        order = np.argsort(-scores, kind="stable")[:k]
        return [Candidate(self.pool_[i], float(scores[i]), self.pool_sources_[i]) for i in order]

    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        state["pool_sources"] = self.pool_sources_
        arrays.update(pack_trajectories(self.pool_))
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        self.set_pool(unpack_trajectories(arrays), list(state["pool_sources"]))
