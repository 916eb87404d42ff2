import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robobarista_core import rotations
from robobarista_core.errors import RobobaristaError
from robobarista_core.part_frame import PartFrame, part_frame_from_points
from tests.core.strategies import trajectories


def _bar(length: float, yaw: float, centre: np.ndarray, n: int = 400) -> np.ndarray:
    """Points of a horizontal bar of ``length`` along heading ``yaw``, centred at ``centre``."""
    rng = np.random.default_rng(0)
    s = rng.uniform(-length / 2, length / 2, n)
    side = rng.normal(0, 0.004, (n, 2))
    direction = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    normal = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    return centre + s[:, None] * direction + side[:, :1] * normal + side[:, 1:] * [0, 0, 1]


def test_part_frame_origin_is_centroid_and_z_is_up():
    points = _bar(0.2, 0.3, np.array([0.5, 1.0, 0.8]))
    frame = part_frame_from_points(points)
    np.testing.assert_allclose(frame.origin_array, points.mean(axis=0))
    np.testing.assert_allclose(frame.matrix[:, 2], [0, 0, 1])


def test_part_frame_x_follows_horizontal_principal_axis_towards_viewpoint():
    """Seen end-on (axis within 45° of the line of sight), x points at the sensor."""
    centre = np.array([0.5, 1.0, 0.8])
    sight = np.arctan2(-centre[1], -centre[0])  # heading from the part to the sensor
    for offset in (0.0, 0.3, -0.6, np.pi + 0.2):
        yaw = sight + offset
        frame = part_frame_from_points(_bar(0.2, yaw, centre))
        x = frame.matrix[:, 0]
        axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        assert abs(abs(x @ axis) - 1.0) < 1e-3
        assert x @ (np.zeros(3) - centre) >= 0  # signed towards the sensor at the origin
        assert np.isclose(np.linalg.det(frame.matrix), 1.0)


def test_part_frame_of_a_part_seen_broadside_keeps_its_sign_under_small_yaws():
    """A part facing the sensor (axis across the line of sight) has the sensor on its −y
    side whatever the few degrees of yaw: its frame never flips by a half turn."""
    centre = np.array([0.3, 1.1, 0.7])
    sight = np.arctan2(-centre[1], -centre[0])
    towards = np.array([np.cos(sight), np.sin(sight), 0.0])
    for offset in np.radians([-40.0, -20.0, -3.0, 0.0, 3.0, 20.0, 40.0]):
        frame = part_frame_from_points(_bar(0.08, sight + np.pi / 2 + offset, centre))
        assert frame.matrix[:, 1] @ towards < -0.7, np.degrees(offset)
        flipped = part_frame_from_points(_bar(0.08, sight - np.pi / 2 + offset, centre))
        np.testing.assert_allclose(flipped.matrix, frame.matrix, atol=1e-3)  # same axis


def test_part_frame_is_invariant_to_point_order_and_vertical_spread():
    points = _bar(0.2, 1.1, np.array([0.2, 0.9, 0.5]))
    frame = part_frame_from_points(points)
    shuffled = part_frame_from_points(points[::-1])
    np.testing.assert_allclose(frame.matrix, shuffled.matrix, atol=1e-12)
    tall = points.copy()
    tall[:, 2] *= 5
    np.testing.assert_allclose(part_frame_from_points(tall).matrix[:, 0], frame.matrix[:, 0])


def test_part_frame_single_point_faces_viewpoint():
    frame = part_frame_from_points([[1.0, 0.0, 0.5]])
    np.testing.assert_allclose(frame.matrix[:, 0], [-1, 0, 0], atol=1e-12)


def test_part_frame_rejects_bad_points():
    with pytest.raises(RobobaristaError, match="shape"):
        part_frame_from_points(np.zeros((0, 3)))
    with pytest.raises(RobobaristaError, match="NaN"):
        part_frame_from_points([[0.0, np.nan, 0.0]])


def test_part_frame_make_rejects_non_rotation():
    with pytest.raises(RobobaristaError, match="orthonormal"):
        PartFrame.make(np.zeros(3), np.diag([1.0, 1.0, -1.0]))


frames = st.builds(
    lambda yaw, x, y, z: PartFrame.make(
        [x, y, z], rotations.to_matrix(rotations.from_axis_angle([0, 0, 1], yaw))
    ),
    st.floats(-np.pi, np.pi),
    st.floats(-2, 2),
    st.floats(-2, 2),
    st.floats(-2, 2),
)


@settings(max_examples=50)
@given(frames, st.lists(st.tuples(*[st.floats(-1, 1)] * 3), min_size=1, max_size=20))
def test_points_world_part_roundtrip(frame, points):
    world = np.asarray(points)
    np.testing.assert_allclose(
        frame.points_to_world(frame.points_to_part(world)), world, atol=1e-12
    )


@settings(max_examples=50)
@given(frames, trajectories(max_size=5))
def test_trajectory_world_part_roundtrip(frame, traj):
    back = frame.trajectory_to_part(frame.trajectory_to_world(traj))
    assert back.allclose(traj, atol=1e-9)


def test_trajectory_in_part_frame_moves_with_the_part():
    # A part seen end-on, well away from the 45° between end-on and broadside where the
    # sign of x changes (a move across it would turn the frame by a half turn).
    points = _bar(0.2, 1.2, np.array([0.3, 0.8, 0.6]))
    frame = part_frame_from_points(points)
    # Move the part (and its trajectory) rigidly: the part-frame trajectory is unchanged.
    yaw = rotations.from_axis_angle([0, 0, 1], 0.7)
    moved_points = rotations.rotate(yaw, points) + [0.1, -0.2, 0.05]
    moved_frame = part_frame_from_points(moved_points)
    np.testing.assert_allclose(
        moved_frame.points_to_part(moved_points), frame.points_to_part(points), atol=1e-9
    )
