"""Segmenting a scanned scene for labelling: its support plane (gravity) and supervoxels.

plane = estimate_support_plane(cloud.points)       # the floor or table, normal up
world = plane.to_world(cloud.points)                # z up, the plane at z = 0
patches = supervoxels(world, cloud.colours)         # thousands of connected patches
"""

from robobarista_core.segmentation.plane import (
    SENSOR_FRAME_UP,
    PlaneConfig,
    SupportPlane,
    estimate_support_plane,
    rotation_to_z,
)
from robobarista_core.segmentation.vccs import SupervoxelConfig, Supervoxels, supervoxels

__all__ = [
    "SENSOR_FRAME_UP",
    "PlaneConfig",
    "SupervoxelConfig",
    "Supervoxels",
    "SupportPlane",
    "estimate_support_plane",
    "rotation_to_z",
    "supervoxels",
]
