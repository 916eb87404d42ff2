"""robobarista_core — the pure learning library of Robobarista.

Trajectory maths, the DTW-MT metric, the Robobarista dataset and its folder
format, and the synthetic data generator. No web, no database.
"""

from robobarista_core.config import DTWConfig, InterpolationConfig
from robobarista_core.dtw import consensus_trajectory, dtw_mt, dtw_mt_cross, dtw_mt_matrix
from robobarista_core.errors import (
    CloudProblem,
    ConfigError,
    DatasetFormatError,
    PointCloudFormatError,
    RobobaristaError,
    SegmentationError,
    TrajectoryError,
)
from robobarista_core.interpolation import normalize_length, smooth
from robobarista_core.part_frame import PartFrame, part_frame_from_points
from robobarista_core.trajectory import GripperState, Trajectory, Waypoint
from robobarista_core.trajectory_format import (
    format_trajectory,
    parse_trajectory,
    read_trajectory,
    write_trajectory,
)

__version__ = "0.1.0"

__all__ = [
    "CloudProblem",
    "ConfigError",
    "DTWConfig",
    "DatasetFormatError",
    "GripperState",
    "InterpolationConfig",
    "PartFrame",
    "PointCloudFormatError",
    "RobobaristaError",
    "SegmentationError",
    "Trajectory",
    "TrajectoryError",
    "Waypoint",
    "__version__",
    "consensus_trajectory",
    "dtw_mt",
    "dtw_mt_cross",
    "dtw_mt_matrix",
    "format_trajectory",
    "normalize_length",
    "parse_trajectory",
    "part_frame_from_points",
    "read_trajectory",
    "smooth",
    "write_trajectory",
]
