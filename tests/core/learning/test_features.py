import numpy as np
import pytest

from robobarista_core.dataset import OccupancyGrid, PointCloud
from robobarista_core.errors import ConfigError
from robobarista_core.learning.features import (
    FeatureConfig,
    Vocabulary,
    occupancy_grid,
    part_grid,
    point_cloud_features,
    tokenize,
    trajectory_features,
)
from robobarista_core.trajectory import Trajectory, Waypoint


def test_tokenize_lowercases_and_drops_stop_words_but_keeps_directions():
    assert tokenize("Please PULL the lever down, to the left!") == ["pull", "lever", "down", "left"]


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("Turn the knob to the 2nd mark", ["turn", "knob", "2nd", "mark"]),
        ("Set the 3-way valve", ["set", "3", "way", "valve"]),
        ("Flip the 220V switch", ["flip", "220v", "switch"]),
        ("Open the café door", ["open", "café", "door"]),
        ("Knopf DRÜCKEN", ["knopf", "drücken"]),
        ("Cafe\u0301 au lait", ["café", "au", "lait"]),  # decomposed é: one word
        ("Die STRASSE, die Straße", ["die", "strasse", "die", "strasse"]),
        ("push_button", ["push", "button"]),  # the underscore is no letter
    ],
)
def test_tokenize_keeps_digits_and_every_letter_case_folded(text, words):
    assert tokenize(text) == words


def test_vocabulary_encodes_counts_and_ignores_unknown_words():
    vocab = Vocabulary.fit(["Push the button", "Push the lever down"])
    assert vocab.words == ("button", "down", "lever", "push")
    np.testing.assert_array_equal(vocab.encode("push push the knob"), [0, 0, 0, 2])
    assert vocab.unknown_words("push the knob") == ["knob"]
    np.testing.assert_array_equal(vocab.encode("zyzzyva"), [0, 0, 0, 0])


def test_vocabulary_min_count_drops_rare_words():
    vocab = Vocabulary.fit(["push lever", "push button"], min_count=2)
    assert vocab.words == ("push",)


def test_occupancy_grid_cells_and_bounds():
    points = np.array([[0.0, 0.0, 0.0], [0.004, 0.0, 0.0], [-0.049, 0.049, 0.0], [0.2, 0, 0]])
    grid = occupancy_grid(points, 10, 0.01).reshape(10, 10, 10)
    assert grid.sum() == 2  # the outside point is dropped, two points share a cell
    assert grid[5, 5, 5] == 1
    assert grid[0, 9, 5] == 1


def test_point_cloud_features_has_fine_and_coarse_grids():
    config = FeatureConfig()
    cloud = PointCloud.make([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    features = point_cloud_features(cloud, config)
    assert features.shape == (config.point_cloud_dim,)
    fine, coarse = features[:1000], features[1000:]
    assert fine.sum() == 1  # 10 cm is outside the 10 cm cube
    assert coarse.sum() == 2  # but inside the 25 cm one


def _graded_grid() -> OccupancyGrid:
    values = np.zeros((10, 10, 10))
    values[5, 5, 5], values[4, 5, 5], values[9, 0, 3] = 2.0, 0.5, 1.0
    return OccupancyGrid.make(values, 0.025)


def test_point_cloud_features_of_a_cloud_with_a_grid_are_the_grid_resampled():
    config = FeatureConfig()
    grid = _graded_grid()
    points = [[0.001, 0.001, 0.001], [-0.001, 0.001, 0.001], [0.11, -0.12, -0.04]]
    with_grid = point_cloud_features(PointCloud.make(points, grid=grid), config)
    expected = np.concatenate([grid.resample(10, 0.01), grid.resample(10, 0.025)])
    np.testing.assert_array_equal(with_grid, expected)
    coarse = with_grid[1000:].reshape(10, 10, 10)
    assert (coarse[5, 5, 5], coarse[4, 5, 5], coarse[9, 0, 3]) == (1.0, 0.25, 0.5)
    # the same points without the grid: their binary occupancy, not the grid's values
    without = point_cloud_features(PointCloud.make(points), config)
    assert without[1000:].reshape(10, 10, 10)[4, 5, 5] == 1.0
    assert not np.array_equal(with_grid, without)


def test_part_grid_reads_the_grid_else_bins_the_points():
    points = np.array([[0.001, 0.001, 0.001]])
    np.testing.assert_array_equal(
        part_grid(PointCloud.make(points), 10, 0.025), occupancy_grid(points, 10, 0.025)
    )
    np.testing.assert_array_equal(
        part_grid(PointCloud.make(points, grid=_graded_grid()), 10, 0.025),
        _graded_grid().values.ravel() / 2.0,
    )


def test_trajectory_features_layout():
    traj = Trajectory.from_waypoints(
        [Waypoint.make("open", [0, 0, 0.1]), Waypoint.make("close", [0, 0, 0])]
    )
    config = FeatureConfig(trajectory_length=6)
    features = trajectory_features(traj, config).reshape(6, 10)
    np.testing.assert_array_equal(features[0, :3], [1, 0, 0])
    np.testing.assert_array_equal(features[-1, :3], [0, 1, 0])
    np.testing.assert_allclose(features[0, 3:6], [0, 0, 0.1])
    np.testing.assert_allclose(features[:, 9], 1.0)  # w >= 0


def test_trajectory_features_handle_more_gripper_changes_than_waypoints():
    states = ["open", "close"] * 6
    traj = Trajectory.from_waypoints(
        [Waypoint.make(s, [0.01 * k, 0, 0]) for k, s in enumerate(states)]
    )
    features = trajectory_features(traj, FeatureConfig(trajectory_length=5))
    assert features.shape == (50,)
    assert np.all(np.isfinite(features))


def test_feature_config_rejects_bad_sizes():
    with pytest.raises(ConfigError, match="trajectory_length"):
        FeatureConfig(trajectory_length=1)
