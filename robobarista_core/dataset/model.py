"""The in-memory Robobarista dataset: objects, parts, manuals, demonstrations, folds.

Part point clouds and trajectories are in the part frame. An object may also carry
its whole scan, the :class:`Scene`, in the world frame (z up), with the points of
each part marked. A *task* is one (part, instruction) pair — one step of one manual.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robobarista_core.errors import RobobaristaError
from robobarista_core.trajectory import Trajectory

DemonstrationSource = Literal["crowd", "expert"]

#: The part classes a labeller picks from (a label may also be any other free text):
#: the seed paper's similarly operated parts and the synthetic set's classes.
PART_CLASSES: tuple[str, ...] = (
    "lever",
    "knob",
    "handle",
    "button",
    "nozzle",
    "spout",
    "switch",
    "faucet handle",
    "dial",
    "pull handle",
    "pump",
    "tap",
    "lid",
    "crank",
)


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A part's cloud as a cube of cells centred on the part-frame origin, as the public
    crowd data holds it: ``values`` (n, n, n) float64, read-only, finite, non-negative
    (any scale: counts, densities); ``cell_m`` the side of a cell in metres.

    Cell ``[i, j, k]`` covers x ∈ [(i − n/2)·cell_m, (i − n/2 + 1)·cell_m), and the same
    along y (j) and z (k): a point p lies in cell floor(p / cell_m + n/2), as
    :func:`robobarista_core.learning.features.occupancy_grid` bins points.
    """

    values: NDArray[np.float64]
    cell_m: float

    @classmethod
    def make(cls, values: ArrayLike, cell_m: float) -> OccupancyGrid:
        grid = np.array(values, dtype=np.float64, copy=True)
        if grid.ndim != 3 or len(set(grid.shape)) != 1 or grid.shape[0] < 1:
            raise RobobaristaError(f"an occupancy grid is a cube (n, n, n), got shape {grid.shape}")
        if not np.all(np.isfinite(grid)):
            raise RobobaristaError("occupancy grid contains NaN or infinite values")
        if np.any(grid < 0):
            raise RobobaristaError("occupancy grid values must be non-negative")
        cell = float(cell_m)
        if not (np.isfinite(cell) and cell > 0):
            raise RobobaristaError(f"grid cell size must be a positive length, got {cell_m!r}")
        grid.setflags(write=False)
        return cls(grid, cell)

    @property
    def cells(self) -> int:
        """n, the cells along each axis."""
        return int(self.values.shape[0])

    def resample(self, cells: int, cell_m: float) -> NDArray[np.float64]:
        """(cells³,) C-order values of a cube of ``cells`` cells of ``cell_m`` metres
        centred on the origin: each cell takes the value of the cell of this grid that
        holds its centre (0 outside this grid), divided by this grid's largest value
        (so at most 1; all zeros stay zeros)."""
        centres = (np.arange(cells) - cells / 2.0 + 0.5) * cell_m
        index = np.floor(centres / self.cell_m + self.cells / 2.0).astype(np.int64)
        inside = (index >= 0) & (index < self.cells)
        picked = np.where(inside, index, 0)
        out = self.values[np.ix_(picked, picked, picked)]
        mask = inside[:, None, None] & inside[None, :, None] & inside[None, None, :]
        out = np.where(mask, out, 0.0)
        top = float(self.values.max())
        return np.asarray((out / top if top > 0 else out).ravel())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, OccupancyGrid):
            return NotImplemented
        return self.cell_m == other.cell_m and np.array_equal(self.values, other.values)

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class PointCloud:
    """``xyz`` (N, 3) float64 metres; ``rgb`` (N, 3) uint8 or None when colours are absent;
    ``grid`` the part as an :class:`OccupancyGrid` where the data holds one (the public
    crowd arrays), which features then read instead of binning the points."""

    xyz: NDArray[np.float64]
    rgb: NDArray[np.uint8] | None = None
    grid: OccupancyGrid | None = None

    @classmethod
    def make(
        cls, xyz: ArrayLike, rgb: ArrayLike | None = None, grid: OccupancyGrid | None = None
    ) -> PointCloud:
        points = np.array(xyz, dtype=np.float64, copy=True).reshape(-1, 3)
        colours = None if rgb is None else np.array(rgb, dtype=np.uint8, copy=True).reshape(-1, 3)
        if colours is not None and len(colours) != len(points):
            raise RobobaristaError(f"{len(points)} points but {len(colours)} colours")
        if not np.all(np.isfinite(points)):
            raise RobobaristaError("point cloud contains NaN or infinite coordinates")
        points.setflags(write=False)
        if colours is not None:
            colours.setflags(write=False)
        return cls(points, colours, grid)

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PointCloud):
            return NotImplemented
        if (self.rgb is None) != (other.rgb is None) or self.grid != other.grid:
            return False
        if not np.array_equal(self.xyz, other.xyz):
            return False
        return self.rgb is None or other.rgb is None or np.array_equal(self.rgb, other.rgb)

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Scene:
    """An object's whole scan: ``points`` in the world frame (z up, metres), and for each
    part the indices of its points, ``part_indices[part_id]`` (K,) int64, sorted, unique.

    The parts' index sets are disjoint; points of no part are the appliance's body and
    its support. A part's cloud is its scene points in its part frame, in this order.
    """

    points: PointCloud
    part_indices: dict[str, NDArray[np.int64]]

    @classmethod
    def make(cls, points: PointCloud, part_indices: Mapping[str, ArrayLike]) -> Scene:
        n = len(points)
        seen = np.zeros(n, dtype=bool)
        indices: dict[str, NDArray[np.int64]] = {}
        for part_id, raw in part_indices.items():
            idx = np.array(raw, dtype=np.int64, copy=True).reshape(-1)
            if idx.size == 0:
                raise RobobaristaError(f"scene: part {part_id} has no points")
            if idx.min() < 0 or idx.max() >= n:
                raise RobobaristaError(f"scene: part {part_id} indexes outside 0..{n - 1}")
            if np.any(np.diff(idx) <= 0):
                raise RobobaristaError(f"scene: indices of part {part_id} must increase")
            if np.any(seen[idx]):
                raise RobobaristaError(f"scene: part {part_id} shares points with another part")
            seen[idx] = True
            idx.setflags(write=False)
            indices[part_id] = idx
        return cls(points, indices)

    def owners(self, part_ids: list[str]) -> NDArray[np.int64]:
        """(N,) per point: 0 for no part, k for the k-th (1-based) of ``part_ids``."""
        owner = np.zeros(len(self.points), dtype=np.int64)
        for k, part_id in enumerate(part_ids, start=1):
            owner[self.part_indices[part_id]] = k
        return owner

    def part_points(self, part_id: str) -> NDArray[np.float64]:
        """(K, 3) world points of a part."""
        return self.points.xyz[self.part_indices[part_id]]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scene):
            return NotImplemented
        return (
            self.points == other.points
            and list(self.part_indices) == list(other.part_indices)
            and all(np.array_equal(v, other.part_indices[k]) for k, v in self.part_indices.items())
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(eq=True)
class Part:
    """An object part: ``id`` such as ``part_1``, its part-frame points, an optional label."""

    id: str
    points: PointCloud
    label: str | None = None


@dataclass(frozen=True)
class ManualStep:
    part_id: str
    instruction: str


@dataclass(eq=True)
class Manual:
    """A manual (``manual_001``): ordered steps, each a part and an instruction."""

    id: str
    steps: list[ManualStep]


@dataclass(frozen=True)
class TaskKey:
    """One (part, instruction): step ``step`` (0-based) of manual ``manual_id`` of an object."""

    object_id: str
    manual_id: str
    step: int

    def __str__(self) -> str:
        return f"{self.object_id}/{self.manual_id}#{self.step}"


@dataclass(eq=True)
class Demonstration:
    """A trajectory in the part frame that operates ``part_id`` of ``object_id``.

    ``manual_id`` and ``step`` name the instruction where the part has several; when
    they are None the demonstration pairs with the part's first instruction.
    ``extra`` keeps any other keys of the entry, so that files round-trip.
    """

    uuid: str
    object_id: str
    part_id: str
    trajectory: Trajectory
    source: DemonstrationSource = "crowd"
    worker_id: str | None = None
    manual_id: str | None = None
    step: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(eq=True)
class ObjectRecord:
    """One appliance: its parts, manuals and demonstrations, and its scan where known.

    ``info`` keeps the keys of ``info.yaml`` other than ``parts``, ``part_labels`` and
    ``scene`` (the scene is ``scene``; the keys of the appliance model, such as
    ``part_poses``, stay in ``info``: see :mod:`robobarista_core.dataset.appliance`).
    """

    id: str
    parts: dict[str, Part]
    manuals: list[Manual] = field(default_factory=list)
    crowd: list[Demonstration] = field(default_factory=list)
    expert: list[Demonstration] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)
    scene: Scene | None = None

    def manual(self, manual_id: str) -> Manual:
        for manual in self.manuals:
            if manual.id == manual_id:
                return manual
        raise KeyError(f"{self.id} has no manual {manual_id!r}")

    def tasks(self) -> Iterator[tuple[TaskKey, ManualStep]]:
        for manual in self.manuals:
            for k, step in enumerate(manual.steps):
                yield TaskKey(self.id, manual.id, k), step

    def task_of(self, demo: Demonstration) -> TaskKey:
        """The (part, instruction) a demonstration of this object belongs to."""
        if demo.manual_id is not None and demo.step is not None:
            key = TaskKey(self.id, demo.manual_id, demo.step)
            step = self.manual(demo.manual_id).steps[demo.step]
            if step.part_id != demo.part_id:
                raise RobobaristaError(
                    f"demonstration {demo.uuid} is for {demo.part_id} but step {demo.step} of "
                    f"{demo.manual_id} operates {step.part_id}"
                )
            return key
        for key, step in self.tasks():
            if step.part_id == demo.part_id:
                return key
        raise RobobaristaError(
            f"demonstration {demo.uuid}: no manual step of {self.id} uses {demo.part_id}"
        )


@dataclass(frozen=True)
class Task:
    """A (part, instruction) with its demonstrations, as the learning code sees it."""

    key: TaskKey
    part: Part
    instruction: str
    crowd: tuple[Demonstration, ...]
    expert: tuple[Demonstration, ...]


@dataclass(eq=True)
class Dataset:
    """Objects by id, and the fold (1..5) of each object where folds are known."""

    objects: dict[str, ObjectRecord]
    folds: dict[str, int] = field(default_factory=dict)

    # -- views ----------------------------------------------------------------------
    def tasks(self) -> list[Task]:
        """Every (part, instruction), in object then manual order, with its demonstrations."""
        out: list[Task] = []
        for obj in self.objects.values():
            crowd: dict[TaskKey, list[Demonstration]] = {}
            expert: dict[TaskKey, list[Demonstration]] = {}
            for bucket, demos in ((crowd, obj.crowd), (expert, obj.expert)):
                for demo in demos:
                    bucket.setdefault(obj.task_of(demo), []).append(demo)
            for key, step in obj.tasks():
                out.append(
                    Task(
                        key=key,
                        part=obj.parts[step.part_id],
                        instruction=step.instruction,
                        crowd=tuple(crowd.get(key, ())),
                        expert=tuple(expert.get(key, ())),
                    )
                )
        return out

    def demonstrations(self, source: DemonstrationSource = "crowd") -> list[Demonstration]:
        return [
            d
            for obj in self.objects.values()
            for d in (obj.crowd if source == "crowd" else obj.expert)
        ]

    @property
    def fold_ids(self) -> list[int]:
        return sorted(set(self.folds.values()))

    def objects_in_fold(self, fold: int) -> list[str]:
        return [oid for oid in self.objects if self.folds.get(oid) == fold]

    def subset(self, object_ids: list[str] | set[str]) -> Dataset:
        """A dataset of only these objects (shared, not copied)."""
        keep = set(object_ids)
        return Dataset(
            objects={oid: obj for oid, obj in self.objects.items() if oid in keep},
            folds={oid: f for oid, f in self.folds.items() if oid in keep},
        )

    def split(self, test_fold: int) -> tuple[Dataset, Dataset]:
        """(train, test): the objects outside and inside ``test_fold``."""
        test = set(self.objects_in_fold(test_fold))
        if not test:
            raise RobobaristaError(f"fold {test_fold} holds no object")
        return self.subset(set(self.objects) - test), self.subset(test)

    def summary(self) -> dict[str, Any]:
        """Counts, as ``robobarista dataset-info`` prints them."""
        objs = self.objects.values()
        crowd = [d for o in objs for d in o.crowd]
        folds: dict[str, int] = {}
        for fold in self.fold_ids:
            folds[str(fold)] = len(self.objects_in_fold(fold))
        return {
            "objects": len(self.objects),
            "parts": sum(len(o.parts) for o in objs),
            "instructions": sum(len(m.steps) for o in objs for m in o.manuals),
            "manuals": sum(len(o.manuals) for o in objs),
            "crowd_demonstrations": len(crowd),
            "expert_demonstrations": sum(len(o.expert) for o in objs),
            "workers": len({d.worker_id for d in crowd if d.worker_id is not None}),
            "labelled_parts": sum(1 for o in objs for p in o.parts.values() if p.label),
            "folds": folds,
        }
