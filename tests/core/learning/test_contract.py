"""One contract, every registered model: the interface users and the evaluator rely on.

The per-family test files test only what is particular to a family; everything every
model promises is here, parametrised over the registry.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from robobarista_core.config import DTWConfig
from robobarista_core.dataset import Dataset
from robobarista_core.errors import ConfigError, RobobaristaError
from robobarista_core.learning import create, load, model_class, model_names
from robobarista_core.learning.base import NotFittedError, PoolModel, TransferModel
from robobarista_core.learning.features import FeatureConfig
from robobarista_core.learning.registry import MODELS
from robobarista_core.learning.training_data import InsufficientDataError
from robobarista_core.synth import SynthConfig, generate
from robobarista_core.trajectory import Trajectory

NAMES = model_names()
UNKNOWN = "zyzzyva frobnicate quux"


def _quick(name: str, **changes: Any) -> TransferModel:
    config = model_class(name).config_class.quick()
    return create(name, dataclasses.replace(config, **changes))


@pytest.fixture(scope="module")
def fitted(small_split: tuple[Dataset, Dataset]) -> dict[str, TransferModel]:
    train, _ = small_split
    out: dict[str, TransferModel] = {}
    for name in NAMES:
        model = _quick(name)
        assert not model.fitted_
        assert model.fit(train) is model
        assert model.fitted_  # set by the base class's fit, for every model
        out[name] = model
    return out


def _keys(trajectories: list[Trajectory]) -> set[int]:
    return {hash(t) for t in trajectories}


# -- the registry -------------------------------------------------------------------------
def test_registry_lists_the_papers_models_in_table_order():
    assert NAMES[:2] == ["chance", "part-classifier"]
    assert NAMES.index("ssvm") < NAMES.index("lssvm-kinematic") < NAMES.index("ours")
    assert len(set(NAMES)) == len(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_registry_entry_is_the_model_of_that_name(name):
    cls = model_class(name)
    assert cls.name == name
    assert cls.title
    assert isinstance(cls.config_class(), cls.config_class)


def test_registry_unknown_name_lists_the_known_ones():
    with pytest.raises(RobobaristaError, match="unknown model 'espresso'; known models: chance"):
        model_class("espresso")


def _imports_after(code: str) -> set[str]:
    """Top-level modules a fresh interpreter has imported after running ``code``."""
    probe = f"{code}\nimport sys, json\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout
    return {name.split(".")[0] for name in json.loads(out.splitlines()[-1])}


def test_looking_up_a_model_imports_only_what_it_needs():
    modules = _imports_after(
        "from robobarista_core.learning import model_names, model_class\n"
        "model_names(); model_class('chance'); model_class('ssvm')"
    )
    assert "torch" not in modules
    for light in ("chance", "nearest-neighbour"):
        modules = _imports_after(
            f"from robobarista_core.learning import model_class; model_class({light!r})"
        )
        assert not {"torch", "open3d", "sklearn"} & modules, light
    assert "torch" in _imports_after(
        "from robobarista_core.learning import model_class; model_class('ours')"
    )


@pytest.mark.parametrize("target", sorted({t.split(":")[0] for t in MODELS.values()}))
def test_model_modules_import_first_without_a_cycle(target):
    """Each family's module imports on its own in a fresh interpreter (no import cycle
    between learning/base.py and learning/models/ that only a lucky order hides)."""
    _imports_after(f"import {target}")


# -- fitting --------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_contract_predict_before_fit_is_refused(name, small_split):
    task = small_split[1].tasks()[0]
    with pytest.raises(NotFittedError, match="not fitted"):
        _quick(name).predict(task.part.points, task.instruction)


@pytest.mark.parametrize("name", NAMES)
def test_contract_a_failed_fit_leaves_the_model_unfitted(name, fitted, small_split):
    model = copy.copy(fitted[name])  # a fitted model, refitted on data it cannot use
    with pytest.raises(InsufficientDataError):
        model.fit(Dataset(objects={}, folds={}))
    assert not model.fitted_
    with pytest.raises(NotFittedError):
        model.predict(small_split[1].tasks()[0].part.points, "push")


@pytest.mark.parametrize("name", NAMES)
def test_contract_rank_returns_scored_training_trajectories(name, fitted, small_split):
    train, test = small_split
    model = fitted[name]
    train_keys = _keys(
        [d.trajectory for d in train.demonstrations("crowd") + train.demonstrations("expert")]
    )
    test_keys = _keys(
        [d.trajectory for d in test.demonstrations("crowd") + test.demonstrations("expert")]
    )
    for task in test.tasks()[:4]:
        candidates = model.rank(task.part.points, task.instruction, k=5)
        assert 1 <= len(candidates) <= 5
        scores = [c.score for c in candidates]
        assert scores == sorted(scores, reverse=True)
        assert all(np.isfinite(scores))
        best = model.predict(task.part.points, task.instruction)
        assert isinstance(best, Trajectory)
        assert best == candidates[0].trajectory
        # Leakage: no test-fold trajectory is ever a candidate.
        every = model.rank(task.part.points, task.instruction, k=100_000)
        keys = _keys([c.trajectory for c in every])
        assert keys <= train_keys
        assert not keys & (test_keys - train_keys)
        assert isinstance(model, PoolModel)
        assert len(every) == len(model.pool_)
        sources = dict(zip(model.pool_sources_, model.pool_, strict=True))
        assert all(sources[c.source] == c.trajectory for c in every)
    with pytest.raises(ConfigError, match="k must be >= 1"):
        model.rank(task.part.points, task.instruction, k=0)


@pytest.mark.parametrize("name", NAMES)
def test_contract_unknown_words_are_ignored(name, fitted, small_split):
    """Words outside the training vocabulary change nothing: the ranking with them is
    the ranking without them."""
    model = fitted[name]
    for task in small_split[1].tasks()[:3]:
        points, text = task.part.points, task.instruction
        plain = model.rank(points, text, k=5)
        for noisy in (f"{text} {UNKNOWN}", f"{UNKNOWN}. {text}"):
            ranked = model.rank(points, noisy, k=5)
            assert [c.source for c in ranked] == [c.source for c in plain]
            np.testing.assert_array_equal([c.score for c in ranked], [c.score for c in plain])
    only_unknown = model.rank(points, UNKNOWN, k=5)
    assert [c.source for c in only_unknown] == [c.source for c in model.rank(points, "", k=5)]


@pytest.mark.parametrize("name", NAMES)
def test_contract_save_load_gives_identical_rankings(name, fitted, small_split, tmp_path):
    model = fitted[name]
    folder = model.save(tmp_path / name)
    assert (folder / "model.json").is_file()
    json.loads((folder / "model.json").read_text())  # JSON config and state
    loaded = load(folder)
    assert type(loaded) is type(model)
    assert loaded.config == model.config
    assert loaded.fitted_
    for task in small_split[1].tasks()[:3]:
        before = model.rank(task.part.points, task.instruction, k=5)
        after = loaded.rank(task.part.points, task.instruction, k=5)
        assert [c.trajectory for c in after] == [c.trajectory for c in before]
        np.testing.assert_allclose(
            [c.score for c in after], [c.score for c in before], rtol=1e-6, atol=1e-9
        )


@pytest.mark.parametrize("name", NAMES)
def test_contract_seeded_fit_is_deterministic(name, fitted, small_split):
    train, test = small_split
    again = _quick(name).fit(train)
    for task in test.tasks()[:3]:
        first = fitted[name].rank(task.part.points, task.instruction, k=3)
        second = again.rank(task.part.points, task.instruction, k=3)
        assert [c.trajectory for c in first] == [c.trajectory for c in second]
        np.testing.assert_allclose(
            [c.score for c in first], [c.score for c in second], rtol=1e-9, atol=1e-12
        )


@pytest.mark.parametrize("name", ["chance", "ssvm", "similarity-weights", "dme"])
def test_contract_feature_and_dtw_settings_are_trained_saved_and_loaded(
    name, small_split, tmp_path
):
    """A model's feature and DTW settings are what it trains with, and come back on load
    (a model trained with another trajectory length or α_T is not silently read with
    the defaults)."""
    features = FeatureConfig(trajectory_length=9, grid_cells=8)
    dtw = DTWConfig(alpha_t_m=0.01)
    model = _quick(name, features=features, dtw=dtw).fit(small_split[0])
    assert isinstance(model, PoolModel)
    data = model.training_data(small_split[0])
    assert data.feature_config == features
    assert data.dtw_config == dtw
    saved = json.loads((model.save(tmp_path / name) / "model.json").read_text())
    assert saved["config"]["features"]["trajectory_length"] == 9
    assert saved["config"]["dtw"]["alpha_t_m"] == 0.01
    loaded = load(tmp_path / name)
    assert loaded.config.features == features
    assert loaded.config.dtw == dtw
    task = small_split[1].tasks()[0]
    assert loaded.predict(task.part.points, task.instruction) == model.predict(
        task.part.points, task.instruction
    )


@pytest.fixture(scope="module")
def unlabelled() -> Dataset:
    return generate(SynthConfig(objects=10, seed=5, with_labels=False))


@pytest.mark.parametrize("name", NAMES)
def test_contract_models_that_need_labels_say_so(name, unlabelled):
    train = unlabelled.split(1)[0]
    model = _quick(name)
    if model_class(name).needs_part_labels:
        with pytest.raises(InsufficientDataError, match="label"):
            model.fit(train)
    else:
        task = unlabelled.split(1)[1].tasks()[0]
        assert isinstance(model.fit(train).predict(task.part.points, task.instruction), Trajectory)
