"""``ensemble``: the model (see the package docstring)."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.dtw import dtw_mt_matrix
from robobarista_core.learning.base import ModelConfig, ModelFileError, PoolModel
from robobarista_core.learning.models.ensemble.configuration import EnsembleConfig

FloatArray = NDArray[np.float64]


class EnsembleModel(PoolModel):
    name = "ensemble"
    title = "Ensemble of ours, DME and SSVM (medoid of their picks)"
    config_class = EnsembleConfig

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.members_: list[PoolModel] = []
        self._fitted_elsewhere: Mapping[str, PoolModel] = {}

    @property
    def cfg(self) -> EnsembleConfig:
        assert isinstance(self.config, EnsembleConfig)
        return self.config

    def _member(self, name: str) -> PoolModel:
        from robobarista_core.learning.registry import model_class

        cls = model_class(name)
        base = cls.config_class.quick() if self.cfg.member_budget == "quick" else cls.config_class()
        config = dataclasses.replace(
            base, seed=self.cfg.seed, features=self.cfg.features, dtw=self.cfg.dtw
        )
        model = cls(config)
        if not isinstance(model, PoolModel):
            raise ModelFileError(f"ensemble member {name!r} does not rank a trajectory pool")
        return model

    def reuse(self, fitted: Mapping[str, PoolModel]) -> None:
        """Members already fitted on the same training data (by :func:`member_key`), taken
        instead of fitting again where their configuration is the member's (cross-validation
        fits the members on their own first)."""
        self._fitted_elsewhere = fitted

    def _fit(self, train: Dataset) -> None:
        data = self.training_data(train)
        members = []
        for name in self.cfg.members:
            member = self._member(name)
            done = self._fitted_elsewhere.get(member_key(member))
            members.append(done if done is not None else member.fit(train))
        self.members_ = members
        self._fitted_elsewhere = {}
        self.set_pool(data.pool_trajectories, [e.uuid for e in data.pool])

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        """The proposals' medoid order first (score: minus mean DTW-MT to the other
        proposals), then the first member's order (scores below every proposal's)."""
        index = {source: j for j, source in enumerate(self.pool_sources_)}
        proposals: list[int] = []
        for member in self.members_:
            for candidate in member.rank(points, instruction, k=self.cfg.top_k):
                proposals.append(index[candidate.source])
        unique = list(dict.fromkeys(proposals))
        votes = np.array([proposals.count(j) for j in unique], dtype=np.float64)
        distances = dtw_mt_matrix([self.pool_[j] for j in unique], self.cfg.dtw)
        # Mean DTW-MT to the other proposals, each counted as often as it was proposed.
        agreement = (distances * votes[None, :]).sum(axis=1) / max(len(proposals) - 1, 1)
        first = self.members_[0].score_pool(points, instruction)
        scores = first - first.max() - float(agreement.max()) - 1.0
        scores[unique] = -agreement
        return scores

    # -- persistence: each member in a folder of its own -----------------------------------
    def save_weights(self, directory: Path) -> None:
        for name, member in zip(self.cfg.members, self.members_, strict=True):
            member.save(directory / "members" / name)

    def load_weights(self, directory: Path) -> None:
        from robobarista_core.learning.registry import load

        members = []
        for name in self.cfg.members:
            member = load(directory / "members" / name)
            if not isinstance(member, PoolModel) or member.name != name:
                raise ModelFileError(f"{directory}: member {name!r} is missing or another model")
            members.append(member)
        self.members_ = members


def member_key(model: PoolModel) -> str:
    """A model's name and configuration: equal keys, fitted on the same data, are the
    same fitted model (training is deterministic given the configuration's seed)."""
    return json.dumps([model.name, model.config.to_json()], sort_keys=True)
