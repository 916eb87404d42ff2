import numpy as np
import pytest
from hypothesis import given

from robobarista_core.errors import TrajectoryError
from robobarista_core.trajectory import GripperState, Trajectory, Waypoint, concatenate
from tests.core.strategies import trajectories


def _line(n: int, state: int = 0) -> Trajectory:
    t = np.column_stack([np.linspace(0, 0.1, n), np.zeros(n), np.zeros(n)])
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return Trajectory(np.full(n, state), t, q)


def test_gripper_state_parse_accepts_file_words_and_synonyms():
    assert GripperState.parse("open") is GripperState.OPEN
    assert GripperState.parse("close") is GripperState.CLOSED
    assert GripperState.parse("Closed") is GripperState.CLOSED
    assert GripperState.parse("hold") is GripperState.HOLDING
    assert GripperState.CLOSED.token == "close"


def test_gripper_state_parse_rejects_unknown_word_naming_it():
    with pytest.raises(TrajectoryError, match=r"'grab'.*expected one of"):
        GripperState.parse("grab")


def test_trajectory_rejects_empty():
    with pytest.raises(TrajectoryError, match="at least one waypoint"):
        Trajectory(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))
    with pytest.raises(TrajectoryError, match="at least one waypoint"):
        Trajectory.from_waypoints([])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_trajectory_rejects_non_finite_translation_naming_waypoint(bad):
    t = np.zeros((3, 3))
    t[2, 1] = bad
    with pytest.raises(TrajectoryError, match="waypoint 2: translation"):
        Trajectory(np.zeros(3), t, np.tile([0, 0, 0, 1.0], (3, 1)))


def test_trajectory_rejects_non_finite_rotation_naming_waypoint():
    q = np.tile([0, 0, 0, 1.0], (2, 1))
    q[1, 0] = np.nan
    with pytest.raises(TrajectoryError, match="waypoint 1: rotation"):
        Trajectory(np.zeros(2), np.zeros((2, 3)), q)


def test_trajectory_rejects_unknown_gripper_state_naming_waypoint():
    with pytest.raises(TrajectoryError, match="waypoint 1: unknown gripper state 7"):
        Trajectory([0, 7], np.zeros((2, 3)), np.tile([0, 0, 0, 1.0], (2, 1)))


def test_trajectory_rejects_quaternion_far_from_unit_norm():
    q = np.tile([0, 0, 0, 1.0], (2, 1))
    q[1] = [0, 0, 0, 1.5]
    with pytest.raises(TrajectoryError, match=r"waypoint 1: quaternion .* norm 1\.5000"):
        Trajectory(np.zeros(2), np.zeros((2, 3)), q)


def test_trajectory_normalises_quaternion_within_tolerance():
    q = np.array([[0.0, 0.0, 0.0, 1.004]])
    traj = Trajectory([0], np.zeros((1, 3)), q)
    np.testing.assert_allclose(traj.rotations[0], [0, 0, 0, 1.0], atol=0, rtol=0)


def test_trajectory_keeps_quaternion_unit_to_file_precision():
    q = np.array([[0.0, 0.0, 0.099833, 0.995004]])  # norm 1 - 6e-7, as in dataset files
    traj = Trajectory([0], np.zeros((1, 3)), q)
    assert traj.rotations[0].tolist() == q[0].tolist()


def test_trajectory_rejects_wrong_shapes():
    with pytest.raises(TrajectoryError, match=r"translations must have shape \(2, 3\)"):
        Trajectory([0, 0], np.zeros((2, 2)), np.tile([0, 0, 0, 1.0], (2, 1)))


def test_trajectory_rejects_gripper_change_while_moving():
    t = np.array([[0, 0, 0], [0.1, 0, 0]], dtype=float)
    with pytest.raises(
        TrajectoryError, match="waypoint 1: the gripper changes from open to closed"
    ):
        Trajectory([0, 1], t, np.tile([0, 0, 0, 1.0], (2, 1)))


def test_trajectory_is_immutable():
    traj = _line(3)
    with pytest.raises(ValueError):
        traj.translations[0, 0] = 1.0
    with pytest.raises(AttributeError):
        traj.gripper = np.zeros(3, dtype=np.int8)


def test_from_waypoints_inserts_held_pose_at_gripper_change():
    a = Waypoint.make("open", [0, 0, 0])
    b = Waypoint.make("close", [0.1, 0, 0])
    traj = Trajectory.from_waypoints([a, b])
    assert traj.gripper.tolist() == [0, 1, 1]
    assert traj.translations[:, 0].tolist() == [0.0, 0.0, 0.1]
    assert traj.gripper_changes == [1]
    assert traj.gripper_sequence == [GripperState.OPEN, GripperState.CLOSED]


@given(trajectories())
def test_entries_roundtrip_is_exact(traj):
    assert Trajectory.from_entries(traj.entries()) == traj


def test_from_entries_requires_leading_state():
    with pytest.raises(TrajectoryError, match="entry 0: a trajectory must start with a gripper"):
        Trajectory.from_entries([(0, 0, 0, 0, 0, 0, 1)])


def test_concatenate_holds_pose_between_states():
    joined = concatenate([_line(3, 0), _line(2, 1)])
    assert joined.gripper_sequence == [GripperState.OPEN, GripperState.CLOSED]
    assert len(joined) == 6


def test_allclose_treats_q_and_minus_q_as_equal():
    a = _line(2)
    b = a.with_poses(a.translations, -a.rotations)
    assert a != b
    assert a.allclose(b)


def test_trajectory_pickles_for_worker_processes():
    import pickle

    traj = _line(4)
    back = pickle.loads(pickle.dumps(traj))
    assert back == traj
    assert not back.translations.flags.writeable
