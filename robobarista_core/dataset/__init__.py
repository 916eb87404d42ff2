"""The Robobarista dataset: the in-memory model and the folder format."""

from robobarista_core.dataset.format import read_dataset, write_dataset
from robobarista_core.dataset.model import (
    Dataset,
    Demonstration,
    Manual,
    ManualStep,
    ObjectRecord,
    OccupancyGrid,
    Part,
    PointCloud,
    Scene,
    Task,
    TaskKey,
)

__all__ = [
    "Dataset",
    "Demonstration",
    "Manual",
    "ManualStep",
    "ObjectRecord",
    "OccupancyGrid",
    "Part",
    "PointCloud",
    "Scene",
    "Task",
    "TaskKey",
    "read_dataset",
    "write_dataset",
]
