"""The Robobarista trajectory text format.

One entry a line: a gripper state in double quotes (``"open"``, ``"close"``,
``"hold"``) or a pose ``[x, y, z, qx, qy, qz, qw]``. A file starts with a state.
Blank lines are ignored. Reading then writing a file in this format gives the
same text; writing then reading a trajectory gives an equal trajectory.
"""

from __future__ import annotations

import math
from pathlib import Path

from robobarista_core.errors import DatasetFormatError, TrajectoryError
from robobarista_core.trajectory import (
    QUATERNION_NORM_TOLERANCE,
    Entry,
    GripperState,
    Trajectory,
)


def format_number(value: float) -> str:
    """Six decimals, as the dataset's own files, unless that would lose precision."""
    fixed = f"{value:.6f}"
    return fixed if float(fixed) == value else repr(float(value))


def format_trajectory(trajectory: Trajectory) -> str:
    lines = []
    for entry in trajectory.entries():
        if isinstance(entry, GripperState):
            lines.append(f'"{entry.token}"')
        else:
            lines.append("[" + ", ".join(format_number(v) for v in entry) + "]")
    return "\n".join(lines) + "\n"


def parse_trajectory(text: str, *, source: str | Path = "<trajectory>") -> Trajectory:
    """Parse the text of a trajectory file; errors name ``source`` and the line."""
    entries: list[Entry] = []
    lines: list[int] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("["):
            if not line.endswith("]"):
                raise DatasetFormatError(source, f"unterminated pose {line!r}", line=number)
            try:
                values = tuple(float(v) for v in line[1:-1].split(","))
            except ValueError:
                raise DatasetFormatError(
                    source, f"a pose holds 7 comma-separated numbers, got {line!r}", line=number
                ) from None
            if len(values) != 7:
                raise DatasetFormatError(
                    source,
                    f"a pose holds 7 numbers [x, y, z, qx, qy, qz, qw], got {len(values)}",
                    line=number,
                )
            if not all(math.isfinite(v) for v in values):
                raise DatasetFormatError(
                    source, f"pose has a non-finite number: {line}", line=number
                )
            norm = math.sqrt(sum(v * v for v in values[3:]))
            if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
                raise DatasetFormatError(
                    source,
                    f"quaternion (qx, qy, qz, qw) has norm {norm:.4f}; a rotation needs a unit "
                    "quaternion",
                    line=number,
                )
            x, y, z, qx, qy, qz, qw = values
            entries.append((x, y, z, qx, qy, qz, qw))
        else:
            word = line.strip('"').strip("'")
            try:
                entries.append(GripperState.parse(word))
            except TrajectoryError as error:
                raise DatasetFormatError(source, str(error), line=number) from None
        lines.append(number)
    if not entries:
        raise DatasetFormatError(source, "empty trajectory: expected a gripper state and poses")
    if not isinstance(entries[0], GripperState):
        raise DatasetFormatError(
            source, 'a trajectory starts with a gripper state line such as "open"', line=lines[0]
        )
    try:
        return Trajectory.from_entries(entries)
    except TrajectoryError as error:
        raise DatasetFormatError(source, str(error)) from None


def read_trajectory(path: str | Path) -> Trajectory:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DatasetFormatError(path, "not a UTF-8 text file") from None
    return parse_trajectory(text, source=path)


def write_trajectory(path: str | Path, trajectory: Trajectory) -> None:
    Path(path).write_text(format_trajectory(trajectory), encoding="utf-8")
