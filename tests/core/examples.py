"""The test suite's own tiny dataset in the Robobarista folder format (tests/fixtures), and
data that should teach a model nothing (random trajectories)."""

import dataclasses
from pathlib import Path

import numpy as np

from robobarista_core.dataset.model import Dataset
from robobarista_core.trajectory import Trajectory, Waypoint

EXAMPLE_DATASET = Path(__file__).parents[1] / "fixtures" / "format-example"
EXAMPLE_TRAJECTORY = EXAMPLE_DATASET / "obj002" / "user_input" / "3f1c09a2b7d64e15_1"
OTHER_TRAJECTORY = EXAMPLE_DATASET / "obj002" / "user_input" / "c5d2e8f0a1b34967_2"


def random_trajectory(rng: np.random.Generator) -> Trajectory:
    """A trajectory that operates nothing: approach, close, move, open at random poses
    within ±0.3 m of the part (random unit quaternions)."""
    states = ["open", "open", "close", "close", "open"]
    rotations = rng.normal(size=(len(states), 4))
    rotations /= np.linalg.norm(rotations, axis=1, keepdims=True)
    translations = rng.uniform(-0.3, 0.3, size=(len(states), 3))
    return Trajectory.from_waypoints(
        Waypoint.make(s, t, q) for s, t, q in zip(states, translations, rotations, strict=True)
    )


def with_random_trajectories(dataset: Dataset, seed: int = 0) -> Dataset:
    """A copy of ``dataset`` whose crowd demonstrations are random trajectories (same ids,
    tasks and workers; experts, parts and folds unchanged)."""
    rng = np.random.default_rng(seed)
    objects = {
        oid: dataclasses.replace(
            obj,
            crowd=[dataclasses.replace(d, trajectory=random_trajectory(rng)) for d in obj.crowd],
        )
        for oid, obj in dataset.objects.items()
    }
    return Dataset(objects=objects, folds=dict(dataset.folds))
