"""The exception hierarchy of the Robobarista core, written down in one place.

Every error says what is wrong and where, so that a person can fix the input:

    RobobaristaError
    ├── TrajectoryError        a waypoint or trajectory breaks an invariant
    ├── DatasetFormatError     a file of a Robobarista-format dataset is malformed
    └── ConfigError            a configuration value is out of its range
"""

from __future__ import annotations

from pathlib import Path


class RobobaristaError(Exception):
    """Base class of every error raised on purpose by the Robobarista core."""


class TrajectoryError(RobobaristaError, ValueError):
    """A waypoint or a trajectory is invalid (NaN, bad quaternion, unknown gripper state...)."""


class ConfigError(RobobaristaError, ValueError):
    """A configuration value is outside of the range it must lie in."""


class DatasetFormatError(RobobaristaError, ValueError):
    """A file of a Robobarista-format dataset is malformed.

    The message names the file and, where it is known, the 1-based line.
    """

    def __init__(self, path: Path | str, message: str, *, line: int | None = None) -> None:
        self.path = Path(path)
        self.line = line
        self.reason = message
        where = f"{self.path}:{line}" if line is not None else str(self.path)
        super().__init__(f"{where}: {message}")
