"""One contract, every registered model: the interface users and the evaluator rely on."""

from __future__ import annotations

import numpy as np
import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.learning import create, load, model_class, model_names
from robobarista_core.learning.base import NotFittedError, TransferModel
from robobarista_core.learning.training_data import InsufficientDataError
from robobarista_core.synth import SynthConfig, generate
from robobarista_core.trajectory import Trajectory

MODELS = model_names()


def _quick(name: str) -> TransferModel:
    return create(name, model_class(name).config_class.quick())


@pytest.fixture(scope="module")
def fitted(small_split: tuple[Dataset, Dataset]) -> dict[str, TransferModel]:
    train, _ = small_split
    out = {}
    for name in MODELS:
        model = _quick(name)
        assert model.fit(train) is model
        out[name] = model
    return out


def _trajectory_keys(trajectories: list[Trajectory]) -> set[int]:
    return {hash(t) for t in trajectories}


def test_registry_lists_the_papers_models_in_table_order():
    assert MODELS[0] == "chance"
    for name in ("chance", "ours"):
        assert name in MODELS
    assert len(set(MODELS)) == len(MODELS)


@pytest.mark.parametrize("name", MODELS)
def test_contract_predict_before_fit_is_refused(name, small_split):
    test = small_split[1]
    task = test.tasks()[0]
    with pytest.raises(NotFittedError, match="not fitted"):
        _quick(name).predict(task.part.points, task.instruction)


@pytest.mark.parametrize("name", MODELS)
def test_contract_rank_returns_scored_training_trajectories(name, fitted, small_split):
    train, test = small_split
    model = fitted[name]
    train_keys = _trajectory_keys(
        [d.trajectory for d in train.demonstrations("crowd") + train.demonstrations("expert")]
    )
    test_keys = _trajectory_keys(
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
        keys = _trajectory_keys([c.trajectory for c in every])
        assert keys <= train_keys
        assert not keys & (test_keys - train_keys)


@pytest.mark.parametrize("name", MODELS)
def test_contract_unknown_words_are_handled(name, fitted, small_split):
    task = small_split[1].tasks()[0]
    trajectory = fitted[name].predict(task.part.points, "Frobnicate the zyzzyva quux")
    assert isinstance(trajectory, Trajectory)


@pytest.mark.parametrize("name", MODELS)
def test_contract_save_load_gives_identical_rankings(name, fitted, small_split, tmp_path):
    model = fitted[name]
    folder = model.save(tmp_path / name)
    assert (folder / "model.json").is_file()
    loaded = load(folder)
    assert type(loaded) is type(model)
    assert loaded.config == model.config
    for task in small_split[1].tasks()[:3]:
        before = model.rank(task.part.points, task.instruction, k=5)
        after = loaded.rank(task.part.points, task.instruction, k=5)
        assert [c.trajectory for c in after] == [c.trajectory for c in before]
        np.testing.assert_allclose(
            [c.score for c in after], [c.score for c in before], rtol=1e-6, atol=1e-9
        )


@pytest.mark.parametrize("name", MODELS)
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


@pytest.fixture(scope="module")
def unlabelled() -> Dataset:
    return generate(SynthConfig(objects=10, seed=5, with_labels=False))


@pytest.mark.parametrize("name", MODELS)
def test_contract_models_that_need_labels_say_so(name, unlabelled):
    train = unlabelled.split(1)[0]
    model = _quick(name)
    if model_class(name).needs_part_labels:
        with pytest.raises(InsufficientDataError, match="label"):
            model.fit(train)
    else:
        task = unlabelled.split(1)[1].tasks()[0]
        assert isinstance(model.fit(train).predict(task.part.points, task.instruction), Trajectory)
