"""The exception hierarchy of the Robobarista core, written down in one place.

Every error says what is wrong and where, so that a person can fix the input:

    RobobaristaError
    ├── TrajectoryError        a waypoint or trajectory breaks an invariant
    ├── DatasetFormatError     a file of a Robobarista-format dataset is malformed
    ├── PointCloudFormatError  a scene point-cloud file (PLY, PCD, XYZRGB text) is malformed
    │                          or over a size limit; ``problem`` says which kind (CloudProblem)
    ├── SegmentationError      a scene cannot be segmented (no plane, too few points)
    └── ConfigError            a configuration value is out of its range
"""

from __future__ import annotations

from enum import StrEnum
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


class SegmentationError(RobobaristaError, ValueError):
    """A scene cannot be segmented: too few or non-finite points, no support plane found."""


class CloudProblem(StrEnum):
    """What is wrong with a scene point-cloud file (one value per kind of fault).

    A caller can map these to answers: ``TOO_LARGE`` is "payload too large", every
    other value is a malformed file.
    """

    BROKEN_HEADER = "broken_header"  # a header line is missing, unknown or unreadable
    HEADER_MISMATCH = "header_mismatch"  # the header's counts or sizes disagree with the data
    TRUNCATED = "truncated"  # the data ends before the header says it does
    TOO_LARGE = "too_large"  # more points or bytes than the reader's limit
    BAD_COLUMNS = "bad_columns"  # missing x/y/z, wrong number of columns, unsupported types
    BAD_VALUE = "bad_value"  # a number that does not parse, a colour out of its range
    CORRUPT_COMPRESSION = "corrupt_compression"  # the LZF stream of binary_compressed PCD
    NO_VALID_POINT = "no_valid_point"  # every point is NaN or infinite, or there is none


class PointCloudFormatError(RobobaristaError, ValueError):
    """A scene point-cloud file is malformed or over a limit.

    ``problem`` is the kind of fault; ``reason`` the sentence that names it; ``line``
    (1-based, text data and headers), ``offset`` (byte, binary data) and ``element``
    (0-based index of the point or PLY element record) say where, when known; ``source``
    names the file when it was read from a path.
    """

    def __init__(
        self,
        problem: CloudProblem,
        message: str,
        *,
        line: int | None = None,
        offset: int | None = None,
        element: str | None = None,
        source: str | None = None,
    ) -> None:
        self.problem = problem
        self.reason = message
        self.line = line
        self.offset = offset
        self.element = element
        self.source = source
        where = [source] if source else []
        if line is not None:
            where.append(f"line {line}")
        if offset is not None:
            where.append(f"byte {offset}")
        if element is not None:
            where.append(element)
        super().__init__(": ".join([*where, message]))

    def with_source(self, source: str) -> PointCloudFormatError:
        """The same error, its message prefixed with the file it came from."""
        return PointCloudFormatError(
            self.problem,
            self.reason,
            line=self.line,
            offset=self.offset,
            element=self.element,
            source=source,
        )
