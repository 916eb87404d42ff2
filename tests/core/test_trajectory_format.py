import pytest
from hypothesis import given

from robobarista_core.errors import DatasetFormatError
from robobarista_core.trajectory import GripperState
from robobarista_core.trajectory_format import (
    format_number,
    format_trajectory,
    parse_trajectory,
    read_trajectory,
    write_trajectory,
)
from tests.core.examples import EXAMPLE_DATASET as EXAMPLE
from tests.core.examples import EXAMPLE_TRAJECTORY
from tests.core.strategies import trajectories

EXAMPLE_TEXT = EXAMPLE_TRAJECTORY.read_text()


def test_parse_holds_pose_at_each_state_line():
    traj = parse_trajectory(EXAMPLE_TEXT)
    assert traj.gripper.tolist() == [0, 0, 1, 1, 1, 0]
    assert traj.gripper_sequence == [GripperState.OPEN, GripperState.CLOSED, GripperState.OPEN]
    assert traj.translations[1].tolist() == traj.translations[2].tolist()
    assert traj.translations[4].tolist() == traj.translations[5].tolist()


def test_text_roundtrip_is_exact_on_dataset_style_file():
    assert format_trajectory(parse_trajectory(EXAMPLE_TEXT)) == EXAMPLE_TEXT


def test_text_roundtrip_is_exact_on_example_dataset_files():
    files = sorted(EXAMPLE.glob("obj*/user_input/*_*"))
    assert files, f"example dataset missing at {EXAMPLE}"
    for path in files:
        text = path.read_text()
        assert format_trajectory(parse_trajectory(text)) == text, path


@given(trajectories())
def test_write_then_read_gives_equal_trajectory(traj):
    assert parse_trajectory(format_trajectory(traj)) == traj


def test_format_number_keeps_full_precision_when_six_decimals_lose_it():
    assert format_number(0.5) == "0.500000"
    assert float(format_number(0.1234567891)) == 0.1234567891


def test_write_and_read_trajectory_file(tmp_path):
    traj = parse_trajectory(EXAMPLE_TEXT)
    path = tmp_path / "t"
    write_trajectory(path, traj)
    assert read_trajectory(path) == traj


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ('"open"\n[0, 0, 0, 0, 0, 0]\n', 2, "7 numbers"),
        ('"open"\n[0, 0, 0, 0, 0, 0, 1\n', 2, "unterminated"),
        ('"open"\n[0, 0, x, 0, 0, 0, 1]\n', 2, "7 comma-separated numbers"),
        ('"open"\n\n[0, 0, nan, 0, 0, 0, 1]\n', 3, "non-finite"),
        ('"open"\n[0, 0, 0, 0, 0, 0, 2]\n', 2, "norm 2.0000"),
        ('"grab"\n[0, 0, 0, 0, 0, 0, 1]\n', 1, "unknown gripper state 'grab'"),
        ('[0, 0, 0, 0, 0, 0, 1]\n"open"\n', 1, "starts with a gripper state"),
    ],
)
def test_parse_errors_name_source_and_line(text, line, message):
    with pytest.raises(DatasetFormatError, match=message) as info:
        parse_trajectory(text, source="demo.traj")
    assert info.value.line == line
    assert str(info.value).startswith(f"demo.traj:{line}: ")


def test_parse_rejects_empty_file():
    with pytest.raises(DatasetFormatError, match="empty trajectory"):
        parse_trajectory("\n\n", source="x")


def test_parse_rejects_state_only_file():
    with pytest.raises(DatasetFormatError, match="at least one waypoint"):
        parse_trajectory('"open"\n', source="x")


def test_read_rejects_binary_file(tmp_path):
    path = tmp_path / "bin"
    path.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(DatasetFormatError, match="not a UTF-8 text file"):
        read_trajectory(path)
