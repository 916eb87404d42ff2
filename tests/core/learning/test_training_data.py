import numpy as np
import pytest

from robobarista_core.dtw import dtw_mt
from robobarista_core.errors import ConfigError
from robobarista_core.learning.features import tokenize
from robobarista_core.learning.training_data import (
    InsufficientDataError,
    NoiseConfig,
    build,
    prepare,
)


def test_prepare_is_cached_per_dataset_object(small_split):
    train, _ = small_split
    assert prepare(train) is prepare(train)
    assert prepare(train, source="expert") is not prepare(train)


def test_training_data_uses_training_folds_only(small_dataset, small_split):
    train, test = small_split
    data = prepare(train)
    test_objects = set(test.objects)
    assert all(t.key.object_id not in test_objects for t in data.tasks)
    test_uuids = {(d.object_id, d.uuid) for d in test.demonstrations("crowd")}
    pool = {(data.tasks[e.task].key.object_id, e.uuid) for e in data.pool}
    assert not pool & test_uuids
    assert len(data.pool) == len(train.demonstrations("crowd"))


def test_vocabulary_comes_from_training_instructions_only(small_split):
    train, test = small_split
    vocab = set(prepare(train).vocabulary.words)
    train_words = {w for t in train.tasks() for w in tokenize(t.instruction)}
    only_test = {w for t in test.tasks() for w in tokenize(t.instruction)} - train_words
    assert only_test, "the test fold should have words of its own for this test to bite"
    assert vocab == train_words
    assert not vocab & only_test


def test_consensus_is_least_mean_dtw_of_each_crowd_set(small_split):
    data = prepare(small_split[0])
    for k in (0, 3, 7):
        members = data.pool_of_task[k]
        trajectories = [data.pool[i].trajectory for i in members]
        means = [np.mean([dtw_mt(a, b) for b in trajectories if b is not a]) for a in trajectories]
        assert data.consensus[k] == members[int(np.argmin(means))]
        assert data.consensus_to_pool[k, data.consensus[k]] == 0.0


def test_labels_follow_thresholds(small_split):
    data = prepare(small_split[0])
    labels = data.labels(NoiseConfig(positive_below=5.0, negative_above=15.0))
    distances = data.consensus_to_pool
    assert np.all(distances[labels == 1] < 5.0)
    assert np.all(distances[labels == 0] > 15.0)
    assert np.all((distances[labels == -1] >= 5.0) & (distances[labels == -1] <= 15.0))
    own = data.demonstrations_to_pool()
    for t, members in enumerate(data.pool_of_task[:5]):
        assert np.all(own[t, members] == 0.0)  # each demonstration is its own nearest
        others = [j for j in range(len(data.pool)) if j not in members][:3]
        for j in others:
            expected = min(
                dtw_mt(data.pool[m].trajectory, data.pool[j].trajectory) for m in members
            )
            assert own[t, j] == pytest.approx(expected, rel=1e-9)
    unhandled = data.threshold_labels(own, NoiseConfig(5.0, 15.0))
    assert np.all(unhandled[own < 5.0] == 1) and np.all(unhandled[own > 15.0] == 0)


def test_noise_config_rejects_inverted_thresholds():
    with pytest.raises(ConfigError, match="negative_above"):
        NoiseConfig(positive_below=10.0, negative_above=5.0)


def test_expert_pool_without_experts_is_insufficient_data():
    from robobarista_core.synth import SynthConfig, generate

    dataset = generate(SynthConfig(objects=6, seed=2, with_experts=False))
    with pytest.raises(InsufficientDataError, match="no expert demonstrations"):
        build(dataset, source="expert")
