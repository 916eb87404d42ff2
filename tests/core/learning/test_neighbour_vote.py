"""``neighbour-vote``: every training task votes for the demonstrations that agree with
its consensus, weighted by its similarity to the query.

The training set is made as the public crowd arrays are (bags of pseudo-words, one grid
per part, 15-waypoint rows): task A has the query's exact words and its crowd pushes
along x; tasks B, C and D share half of them and their crowds push along y (DTW-MT
about 30 between the two kinds, 1 mm within one). Every part
has the same grid, so only the words tell the tasks apart.
"""

from __future__ import annotations

import numpy as np
import pytest

from robobarista_core.config import DTWConfig
from robobarista_core.dataset import PointCloud
from robobarista_core.dataset.arrays import CrowdArrays, dataset_from_arrays, pseudo_instruction
from robobarista_core.errors import ConfigError
from robobarista_core.learning import create, load
from robobarista_core.learning.base import ModelFileError
from robobarista_core.learning.models.neighbour_vote.configuration import NeighbourVoteConfig
from robobarista_core.learning.models.neighbour_vote.modeling import (
    NeighbourVoteModel,
    agreement,
    vote_weights,
)

#: Task A, then B, C, D: A's words are the query's, B–D share one of its two words.
BAGS = [{1: 1, 2: 1}, {1: 1, 3: 1}, {1: 1, 4: 1}, {1: 1, 5: 1}]
QUERY_BAG = {1: 1, 2: 1}
DEMOS_PER_TASK = 3


def _bag(words: dict[int, int]) -> np.ndarray:
    bag = np.zeros(250)
    for k, count in words.items():
        bag[k] = count
    return bag


def _row(direction: np.ndarray, task: int, n: int) -> np.ndarray:
    """A straight push from 8 cm away to the part, 1 mm apart per demonstration (and
    0.3 mm per task, so that no two demonstrations are the same), the
    gripper turned to face along the push (a quarter turn about z between x and y)."""
    waypoints = np.zeros((15, 10))
    waypoints[:, 0] = 1.0  # open throughout
    steps = np.linspace(1.0, 0.0, 15)[:, None]
    waypoints[:, 3:6] = 0.08 * steps * direction + 0.001 * n + 0.0003 * task
    turn = np.arctan2(direction[1], direction[0]) / 2
    waypoints[:, 6:] = [0.0, 0.0, np.sin(turn), np.cos(turn)]
    return waypoints.ravel()


def _arrays() -> CrowdArrays:
    grid = np.zeros((10, 10, 10))
    grid[4:6, 4:6, 4:6] = 1.0
    rows, bags = [], []
    for task, words in enumerate(BAGS):
        direction = np.array([1.0, 0.0, 0.0]) if task == 0 else np.array([0.0, 1.0, 0.0])
        for n in range(DEMOS_PER_TASK):
            rows.append(_row(direction, task, n))
            bags.append(_bag(words))
    return CrowdArrays(
        pair_bags=np.stack([_bag(b) for b in BAGS]),
        pair_grids=np.stack([grid.ravel()] * len(BAGS)),
        demo_bags=np.stack(bags),
        demo_rows=np.stack(rows),
    )


@pytest.fixture(scope="module")
def train():
    return dataset_from_arrays(_arrays(), pairs_per_object=1, folds=2).dataset


@pytest.fixture(scope="module")
def query(train) -> tuple[PointCloud, str]:
    points = train.tasks()[0].part.points
    return points, pseudo_instruction(_bag(QUERY_BAG))


def _pushes_along(trajectory, axis: int) -> bool:
    start = trajectory.translations[0]
    return abs(start[axis]) > 0.07 and abs(start[1 - axis]) < 0.01


def test_a_cold_vote_is_the_nearest_neighbour(train, query):
    """At a low temperature the most similar task alone votes: its consensus wins, as the
    nearest neighbour's."""
    vote = NeighbourVoteModel(NeighbourVoteConfig(temperature=0.01)).fit(train)
    nearest = create("nearest-neighbour").fit(train)
    assert vote.predict(*query) == nearest.predict(*query)
    assert _pushes_along(vote.predict(*query), axis=0)


def test_a_warm_vote_follows_the_many_similar_tasks(train, query):
    """At a high temperature B, C and D (three tasks, half the words) outvote A (one
    task, all the words): the prediction pushes along y, which the nearest neighbour
    never transfers here."""
    vote = NeighbourVoteModel(NeighbourVoteConfig(temperature=10.0)).fit(train)
    assert _pushes_along(vote.predict(*query), axis=1)
    ranked = vote.rank(query[0], query[1], k=len(vote.pool_))
    # Scores are the similarity-weighted share of tasks each demonstration agrees with:
    # a y push agrees with B, C and D; an x push with A alone.
    y_scores = {round(c.score, 6) for c in ranked if _pushes_along(c.trajectory, 1)}
    x_scores = {round(c.score, 6) for c in ranked if _pushes_along(c.trajectory, 0)}
    assert len(y_scores) == 1 and len(x_scores) == 1
    (y_score,), (x_score,) = y_scores, x_scores
    assert y_score > x_score > 0
    assert y_score + x_score == pytest.approx(1.0)  # weights sum to 1, each task once


def test_the_agreement_threshold_decides_who_agrees(train, query):
    """The vote agrees at the DTW-MT settings' accuracy threshold: below the crowd's own
    spread no demonstration but a task's own consensus agrees with it, and the scores
    are then each consensus' task weight."""
    model = NeighbourVoteModel(
        NeighbourVoteConfig(temperature=10.0, softness=0.0, dtw=DTWConfig(accuracy_threshold=1e-6))
    ).fit(train)
    agreeing = (model.distances_ < 1e-6).sum(axis=0)
    assert agreeing.tolist() == [1] * len(BAGS)
    ranked = model.rank(query[0], query[1], k=len(BAGS))
    weights = vote_weights(model.similarity(*query), 10.0)
    assert sorted(round(c.score, 6) for c in ranked) == sorted(np.round(weights, 6).tolist())


def test_a_soft_agreement_prefers_the_wider_margin(train, query):
    """With a soft step, of the demonstrations that agree with the same tasks the one
    nearest their consensuses wins; the hard step ties them (then the tie-break, which
    is far smaller than any difference of agreement, decides)."""
    soft = NeighbourVoteModel(NeighbourVoteConfig(temperature=10.0, softness=2.0)).fit(train)
    ranked = soft.rank(query[0], query[1], k=len(soft.pool_))
    y_pushes = [c for c in ranked if _pushes_along(c.trajectory, 1)]
    assert len({round(c.score, 9) for c in y_pushes}) == len(y_pushes)  # all differ
    margins = [float(soft.distances_[soft.pool_.index(c.trajectory), 1:].mean()) for c in y_pushes]
    assert margins == sorted(margins)  # best first = nearest B–D's consensuses
    hard = NeighbourVoteModel(NeighbourVoteConfig(temperature=10.0, softness=0.0)).fit(train)
    hard_y = [
        c.score
        for c in hard.rank(query[0], query[1], k=len(hard.pool_))
        if _pushes_along(c.trajectory, 1)
    ]
    assert max(hard_y) - min(hard_y) < 1e-6


def test_agreement_is_a_logistic_step_at_the_threshold():
    d = np.array([0.0, 9.0, 10.0, 11.0, 30.0])
    soft = agreement(d, 10.0, 1.0)
    assert soft[2] == pytest.approx(0.5)
    assert soft[1] == pytest.approx(1 / (1 + np.exp(-1.0)))
    assert np.all(np.diff(soft) < 0)
    assert agreement(d, 10.0, 0.0).tolist() == [1.0, 1.0, 0.0, 0.0, 0.0]


def test_vote_weights_are_a_softmax_of_the_similarity():
    weights = vote_weights(np.array([1.0, 0.5, 0.5]), temperature=0.5)
    assert weights.sum() == pytest.approx(1.0)
    assert weights[0] / weights[1] == pytest.approx(np.e)


def test_a_saved_vote_predicts_the_same_and_a_bad_state_is_refused(train, query, tmp_path):
    model = NeighbourVoteModel(NeighbourVoteConfig(temperature=10.0)).fit(train)
    restored = load(model.save(tmp_path / "vote"))
    assert isinstance(restored, NeighbourVoteModel)
    assert restored.predict(*query) == model.predict(*query)
    assert np.array_equal(restored.distances_, model.distances_)
    state, arrays = model.get_state()
    arrays["consensus_distances"] = arrays["consensus_distances"][:-1]
    with pytest.raises(ModelFileError, match="consensus distances do not match the pool"):
        create("neighbour-vote").set_state(state, arrays)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"temperature": 0.0}, "temperature must lie in"),
        ({"softness": -1.0}, "softness must lie in"),
        ({"language_weight": 0.0, "grid_weight": 0.0}, "cannot both be 0"),
    ],
)
def test_bad_options_are_refused(options, message):
    with pytest.raises(ConfigError, match=message):
        NeighbourVoteConfig(**options)
