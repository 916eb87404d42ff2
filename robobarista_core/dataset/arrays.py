"""The original study's public crowd data, four numpy arrays, as a :class:`Dataset`.

The arrays (one folder; P pairs, D demonstrations; as published P = 248, D = 1225 —
any counts are read, the widths are fixed)::

    l_data_248.npy      (P, 250)  float: bag-of-words counts of each (part cloud,
                                  instruction) pair's instruction; vocabulary index k
                                  (0 is never used; the words are not published)
    pc_data_248.npy     (P, 1000) float >= 0: the pair's part as a 10×10×10 grid of
                                  2.5 cm cells, C-order ravel of [i, j, k] = [x, y, z]
                                  (the convention of :class:`OccupancyGrid`)
    l_data_1225.npy     (D, 250)  float: the bag of words of each demonstration's pair
    traj_data_1225.npy  (D, 150)  float: each demonstration as 15 waypoints × (gripper
                                  one-hot open/closed/holding (3), translation (3) m,
                                  quaternion x, y, z, w (4)), in the part frame

The choices of the conversion:

- **Rows to pairs.** The rows of the D block follow the P pairs in order (both were
  sorted by part-cloud path, then instruction, then trajectory file): a greedy
  sequential match gives each pair the run of rows after the previous pair's whose
  bag of words is its own, and must consume every row. Consecutive pairs with the same
  bag of words (the same instruction for two parts, or two phrasings that differ only in
  stop words) share one run of rows, which is split in order where the trajectories say:
  the cut points (each pair at least one row) that minimise the groups' within-group
  mean DTW-MT, Σ_g Σ_{a,b ∈ g} DTW-MT(a, b) / Σ_g |g|² (ties: the earliest cuts); a
  :class:`SharedRun` reports each.
- **Tasks without demonstrations are kept**: a pair that no row matches (pair 97 of
  the published arrays) is a part with its instruction and no demonstrations, as a new
  task on the platform. Evaluation skips it (no ground truth); training data and the
  crowd statistics read tasks with demonstrations, ``demonstrations_per_task`` counts it.
- **Instructions** are pseudo-words: vocabulary index k is the word ``w{k:03d}``,
  repeated by its count, in index order ("w003 w017 w017"). :func:`tokenize` keeps them
  and no stop word has that form, so a bag of words over them is the published one.
- **Objects**: object ids are not stored, but the pairs are sorted by their part cloud's
  path (``objNNN/pointcloud_objNNN_part_K``), so runs of pairs belong to one object.
  Pseudo-objects of ``pairs_per_object`` consecutive pairs (``obj001``, ``obj002``, …
  in the arrays' order) each give every pair a part of its own (``part_1``, …) and a
  manual of one step (``manual_001``, …); ``info.yaml`` keeps the pairs' 0-based
  indices (``array_pairs``). A real object (two parts or so) is then rarely split
  across pseudo-objects of different folds.
- **Folds**: contiguous blocks of pseudo-objects, object j (0-based) of n in fold
  ⌊j·K/n⌋ + 1 of K: near-equal sizes, object-disjoint but at the blocks' edges. The
  objects were numbered as they were collected, and neighbouring numbers are often
  appliances of a kind, so such folds hold whole families out: a hard split. With
  ``shuffle_seed``, the pseudo-objects are instead dealt to the folds in a seeded
  random order (same sizes): families then span folds, as in a split of objects drawn
  at random, but a real object cut between two pseudo-objects may span two folds.
- **Parts**: the grid is carried exactly (:attr:`PointCloud.grid`, 2.5 cm cells),
  which the features read; the points are resampled from it deterministically for
  tools that read points: a cell of value v > 0 in a grid whose largest value is
  v_max holds a regular m×m×m sub-lattice of points at the centres of its sub-cells,
  m = ⌈4·(v / v_max)^(1/3)⌉ (from 1 point to 64; the count ∝ v, to the cube's
  rounding), at five decimals (10 µm, as the dataset's files). No colours. Every point
  lies in its cell, so the binary occupancy of the points at 2.5 cm is the grid's support.
- **Trajectories**: a gripper change between waypoints k and k+1 of the arrays is no
  held pose (the poses differ): each trajectory is built from file entries (a state
  before the pose where the state changes, :meth:`Trajectory.from_entries`), which hold
  pose k in the new state before moving on. Quaternions are normalised; a row whose
  quaternion norm is off 1 by more than :data:`QUATERNION_NORM_TOLERANCE`, or whose
  gripper is not one-hot, is refused with its row and waypoint. Demonstration ids are
  ``rowNNNN``, the 0-based row of the D block.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robobarista_core.config import DTWConfig
from robobarista_core.dataset.model import (
    Dataset,
    Demonstration,
    Manual,
    ManualStep,
    ObjectRecord,
    OccupancyGrid,
    Part,
    PointCloud,
)
from robobarista_core.dtw import dtw_mt_matrix
from robobarista_core.errors import RobobaristaError, TrajectoryError
from robobarista_core.trajectory import QUATERNION_NORM_TOLERANCE, GripperState, Trajectory

FloatArray = NDArray[np.float64]

PAIR_BAGS_FILE = "l_data_248.npy"
PAIR_GRIDS_FILE = "pc_data_248.npy"
DEMO_BAGS_FILE = "l_data_1225.npy"
TRAJECTORIES_FILE = "traj_data_1225.npy"
#: Words of the published vocabulary (bag-of-words width).
VOCABULARY_SIZE = 250
#: Cells along each axis of a grid, and a cell's side (m).
GRID_CELLS = 10
GRID_CELL_M = 0.025
#: Waypoints of a demonstration, and numbers per waypoint (3 gripper, 3 translation, 4 rotation).
WAYPOINTS = 15
WAYPOINT_WIDTH = 10
#: Sub-lattice points along each axis of a cell of the grid's largest value.
CELL_SUBLATTICE = 4
#: Largest number of ways to cut a shared run of rows that are tried.
MAX_RUN_SPLITS = 200_000


@dataclass(frozen=True)
class CrowdArrays:
    """The four arrays, checked: ``pair_bags`` (P, 250), ``pair_grids`` (P, 1000),
    ``demo_bags`` (D, 250), ``demo_rows`` (D, 150), all float64."""

    pair_bags: FloatArray
    pair_grids: FloatArray
    demo_bags: FloatArray
    demo_rows: FloatArray

    def __post_init__(self) -> None:
        _check_widths(
            {
                PAIR_BAGS_FILE: self.pair_bags,
                PAIR_GRIDS_FILE: self.pair_grids,
                DEMO_BAGS_FILE: self.demo_bags,
                TRAJECTORIES_FILE: self.demo_rows,
            }
        )


@dataclass(frozen=True)
class SharedRun:
    """Consecutive pairs with one bag of words and the rows they share: ``pairs`` their
    0-based indices, ``first_row`` the run's first row, ``sizes`` the rows each pair got
    (in order; their sum is the run's length)."""

    pairs: tuple[int, ...]
    first_row: int
    sizes: tuple[int, ...]


@dataclass(frozen=True)
class ArraysConversion:
    """A converted dataset and what the conversion decided: ``pair_of_row`` (D,) the
    0-based pair of each row, the shared runs split, the pairs without demonstrations
    and the task of each pair."""

    dataset: Dataset
    pair_of_row: NDArray[np.int64]
    shared_runs: tuple[SharedRun, ...]
    pairs_without_demonstrations: tuple[int, ...]
    pair_tasks: tuple[str, ...]

    def summary(self) -> dict[str, Any]:
        """Counts and choices, as ``robobarista dataset-from-arrays`` prints them."""
        tasks = self.dataset.tasks()
        per_fold: dict[str, dict[str, int]] = {}
        for fold in self.dataset.fold_ids:
            objects = set(self.dataset.objects_in_fold(fold))
            per_fold[str(fold)] = {
                "objects": len(objects),
                "tasks": sum(1 for t in tasks if t.key.object_id in objects),
            }
        return {
            "objects": len(self.dataset.objects),
            "tasks": len(tasks),
            "crowd_demonstrations": len(self.pair_of_row),
            "tasks_without_demonstrations": [
                {"pair": p, "task": self.pair_tasks[p]} for p in self.pairs_without_demonstrations
            ],
            "shared_runs": [
                {"pairs": list(run.pairs), "first_row": run.first_row, "split": list(run.sizes)}
                for run in self.shared_runs
            ],
            "folds": per_fold,
        }


# -- reading ------------------------------------------------------------------------------
_WIDTHS = {
    PAIR_BAGS_FILE: (VOCABULARY_SIZE, "a bag of words per pair"),
    PAIR_GRIDS_FILE: (GRID_CELLS**3, f"a {GRID_CELLS}×{GRID_CELLS}×{GRID_CELLS} grid per pair"),
    DEMO_BAGS_FILE: (VOCABULARY_SIZE, "a bag of words per demonstration"),
    TRAJECTORIES_FILE: (WAYPOINTS * WAYPOINT_WIDTH, f"{WAYPOINTS} waypoints × 10 per row"),
}
#: The file whose row count each file must share.
_ROWS_AS = {PAIR_GRIDS_FILE: PAIR_BAGS_FILE, TRAJECTORIES_FILE: DEMO_BAGS_FILE}


def _shape_text(shape: tuple[int, ...]) -> str:
    return "(" + ", ".join(map(str, shape)) + ("," if len(shape) == 1 else "") + ")"


def _check_widths(arrays: dict[str, NDArray[Any]], folder: Path | None = None) -> None:
    """Each array 2-D, its width the published one, its rows those of its companion
    (errors name the file, in ``folder`` where given)."""
    for name, array in arrays.items():
        width, meaning = _WIDTHS[name]
        companion = _ROWS_AS.get(name)
        if companion is not None and arrays[companion].ndim == 2:
            rows, why = arrays[companion].shape[0], f", one row per row of {companion}"
        else:
            rows, why = (array.shape[0] if array.ndim else 0), ""
        if array.ndim != 2 or array.shape != (rows, width):
            where = name if folder is None else folder / name
            raise RobobaristaError(
                f"{where}: expected shape ({rows}, {width}) float ({meaning}{why}), found "
                f"{_shape_text(array.shape)} {array.dtype}"
            )


def _load(folder: Path, name: str) -> FloatArray:
    path = folder / name
    if not path.is_file():
        raise RobobaristaError(
            f"{path}: no such file; the public crowd data is the four files {PAIR_BAGS_FILE}, "
            f"{PAIR_GRIDS_FILE}, {DEMO_BAGS_FILE} and {TRAJECTORIES_FILE} of one folder"
        )
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:
        raise RobobaristaError(f"{path}: not a numpy .npy array ({error})") from None
    if not isinstance(array, np.ndarray):  # an .npz archive
        array.close()
        raise RobobaristaError(f"{path}: expected one .npy array, found an .npz archive")
    if array.dtype.kind not in "fiu":
        width = _WIDTHS[name][0]
        raise RobobaristaError(
            f"{path}: expected float values (shape (N, {width})), found "
            f"{_shape_text(array.shape)} {array.dtype}"
        )
    if array.ndim == 2:
        bad = np.flatnonzero(~np.all(np.isfinite(array), axis=1))
        if bad.size:
            raise RobobaristaError(f"{path}: row {int(bad[0])} holds NaN or infinite values")
    return np.asarray(array, dtype=np.float64)


def read_arrays(folder: str | Path) -> CrowdArrays:
    """The four arrays of ``folder``, their shapes and values checked (errors name the file)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise RobobaristaError(f"{folder}: no such folder of arrays")
    loaded = {name: _load(folder, name) for name in _WIDTHS}
    _check_widths(loaded, folder)
    for name in (PAIR_BAGS_FILE, DEMO_BAGS_FILE):
        bags = loaded[name]
        bad = np.argwhere((bags < 0) | (bags % 1 != 0))
        if bad.size:
            row, word = (int(v) for v in bad[0])
            raise RobobaristaError(
                f"{folder / name}: row {row}, word {word}: a count is a whole number >= 0, "
                f"found {bags[row, word]!r}"
            )
    grids = loaded[PAIR_GRIDS_FILE]
    for row in range(grids.shape[0]):
        if np.any(grids[row] < 0) or not np.any(grids[row] > 0):
            raise RobobaristaError(
                f"{folder / PAIR_GRIDS_FILE}: row {row}: a grid holds values >= 0, at least "
                "one of them > 0 (a part has points)"
            )
    return CrowdArrays(
        pair_bags=loaded[PAIR_BAGS_FILE],
        pair_grids=grids,
        demo_bags=loaded[DEMO_BAGS_FILE],
        demo_rows=loaded[TRAJECTORIES_FILE],
    )


# -- the parts of a conversion --------------------------------------------------------------
def pseudo_instruction(bag: FloatArray) -> str:
    """The instruction of a bag of words (V,): ``w{k:03d}`` repeated by count k, in order."""
    return " ".join(f"w{k:03d}" for k in np.flatnonzero(bag) for _ in range(int(bag[k])))


def grid_points(grid: OccupancyGrid) -> FloatArray:
    """(N, 3) part-frame points resampled from a grid: the module docstring says how."""
    values = grid.values
    top = float(values.max())
    n = grid.cells
    out: list[FloatArray] = []
    for cell in np.argwhere(values > 0):
        v = float(values[tuple(cell)])
        m = max(1, int(np.ceil(CELL_SUBLATTICE * (v / top) ** (1.0 / 3.0) - 1e-9)))
        offsets = (np.arange(m) + 0.5) / m
        lattice = np.stack(np.meshgrid(offsets, offsets, offsets, indexing="ij"), -1)
        out.append(((cell - n / 2.0) + lattice.reshape(-1, 3)) * grid.cell_m)
    if not out:
        return np.zeros((0, 3))
    return np.asarray(np.round(np.concatenate(out), 5), dtype=np.float64)


def row_trajectory(row: FloatArray, index: int) -> Trajectory:
    """The trajectory of row ``index`` (150,) of the trajectory array."""
    waypoints = row.reshape(WAYPOINTS, WAYPOINT_WIDTH)
    where = f"{TRAJECTORIES_FILE} row {index}"
    entries: list[Any] = []
    state: GripperState | None = None
    for k, waypoint in enumerate(waypoints):
        one_hot = waypoint[:3]
        if not (np.all((one_hot == 0) | (one_hot == 1)) and one_hot.sum() == 1):
            raise RobobaristaError(
                f"{where}, waypoint {k}: gripper {one_hot.tolist()} is not one-hot "
                "(open, closed, holding)"
            )
        q = waypoint[6:10]
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            raise RobobaristaError(
                f"{where}, waypoint {k}: quaternion {q.tolist()} has norm {norm:.4f}, not 1 "
                f"(tolerance ±{QUATERNION_NORM_TOLERANCE})"
            )
        now = GripperState(int(np.argmax(one_hot)))
        if now != state:
            entries.append(now)
            state = now
        entries.append((*waypoint[3:6].tolist(), *(q / norm).tolist()))
    try:
        return Trajectory.from_entries(entries)
    except TrajectoryError as error:
        raise RobobaristaError(f"{where}: {error}") from None


def _greedy_pairs(arrays: CrowdArrays) -> NDArray[np.int64]:
    """(D,) the pair of each row by the greedy sequential match of bags of words."""
    owner = np.full(len(arrays.demo_bags), -1, dtype=np.int64)
    row = 0
    for pair, bag in enumerate(arrays.pair_bags):
        while row < len(owner) and np.array_equal(arrays.demo_bags[row], bag):
            owner[row] = pair
            row += 1
    if row < len(owner):
        after = f"after pair {owner[row - 1]}" if row else "from pair 0 on"
        raise RobobaristaError(
            f"{DEMO_BAGS_FILE} row {row}: its bag of words is that of no pair {after} in "
            f"{PAIR_BAGS_FILE} ({len(owner) - row} rows left unmatched); the rows must follow "
            "the pairs in order"
        )
    return owner


def _best_split(trajectories: list[Trajectory], groups: int, config: DTWConfig) -> list[int]:
    """Group sizes (each >= 1, in order) of the least within-group mean DTW-MT."""
    n = len(trajectories)
    if math.comb(n - 1, groups - 1) > MAX_RUN_SPLITS:
        raise RobobaristaError(
            f"{groups} pairs share {n} rows: too many ways to split them (> {MAX_RUN_SPLITS})"
        )
    distances = dtw_mt_matrix(trajectories, config)
    best: tuple[float, tuple[int, ...]] | None = None
    for cuts in itertools.combinations(range(1, n), groups - 1):
        edges = (0, *cuts, n)
        total = sum(float(distances[a:b, a:b].sum()) for a, b in itertools.pairwise(edges))
        cost = total / sum((b - a) ** 2 for a, b in itertools.pairwise(edges))
        if best is None or cost < best[0]:
            best = (cost, edges)
    assert best is not None
    return [b - a for a, b in itertools.pairwise(best[1])]


def assign_rows(
    arrays: CrowdArrays, trajectories: list[Trajectory], config: DTWConfig | None = None
) -> tuple[NDArray[np.int64], tuple[SharedRun, ...]]:
    """(D,) the 0-based pair of each row, and the shared runs that were split."""
    config = config or DTWConfig()
    owner = _greedy_pairs(arrays)
    runs: list[SharedRun] = []
    bags = arrays.pair_bags
    start = 0
    while start < len(bags):
        end = start + 1
        while end < len(bags) and np.array_equal(bags[end], bags[start]):
            end += 1
        rows = np.flatnonzero(owner == start)
        if end - start > 1 and rows.size:
            pairs = tuple(range(start, end))
            if rows.size < len(pairs):
                raise RobobaristaError(
                    f"{PAIR_BAGS_FILE}: pairs {pairs[0]}..{pairs[-1]} have the same bag of "
                    f"words and share {rows.size} rows of {DEMO_BAGS_FILE}, too few to give "
                    "each pair one: which pair a row is for cannot be told"
                )
            sizes = _best_split([trajectories[r] for r in rows], len(pairs), config)
            owner[rows] = np.repeat(np.array(pairs, dtype=np.int64), sizes)
            runs.append(SharedRun(pairs, int(rows[0]), tuple(sizes)))
        start = end
    return owner, tuple(runs)


def dataset_from_arrays(
    arrays: CrowdArrays,
    *,
    pairs_per_object: int = 2,
    folds: int = 5,
    shuffle_seed: int | None = None,
    config: DTWConfig | None = None,
) -> ArraysConversion:
    """The dataset of the arrays, with the choices of the module docstring."""
    n_pairs = len(arrays.pair_bags)
    if pairs_per_object < 1:
        raise RobobaristaError(f"pairs per object must be >= 1, got {pairs_per_object}")
    n_objects = -(-n_pairs // pairs_per_object)
    if not 2 <= folds <= n_objects:
        raise RobobaristaError(
            f"folds must be 2..{n_objects} (the {n_objects} objects of {n_pairs} pairs, "
            f"{pairs_per_object} a object), got {folds}"
        )
    trajectories = [row_trajectory(row, i) for i, row in enumerate(arrays.demo_rows)]
    owner, runs = assign_rows(arrays, trajectories, config)
    # The position of each object in the order dealt to the folds.
    dealt = (
        np.arange(n_objects)
        if shuffle_seed is None
        else np.argsort(np.random.default_rng(shuffle_seed).permutation(n_objects))
    )
    uuid_width = max(4, len(str(len(owner))))
    object_width = max(3, len(str(n_objects)))
    objects: dict[str, ObjectRecord] = {}
    fold_of: dict[str, int] = {}
    pair_tasks: list[str] = []
    for j in range(n_objects):
        oid = f"obj{j + 1:0{object_width}d}"
        pairs = range(j * pairs_per_object, min((j + 1) * pairs_per_object, n_pairs))
        obj = ObjectRecord(id=oid, parts={}, info={"array_pairs": list(pairs)})
        for k, pair in enumerate(pairs, start=1):
            part_id, manual_id = f"part_{k}", f"manual_{k:03d}"
            grid = OccupancyGrid.make(
                arrays.pair_grids[pair].reshape((GRID_CELLS,) * 3), GRID_CELL_M
            )
            obj.parts[part_id] = Part(part_id, PointCloud.make(grid_points(grid), grid=grid))
            instruction = pseudo_instruction(arrays.pair_bags[pair])
            obj.manuals.append(Manual(manual_id, [ManualStep(part_id, instruction)]))
            pair_tasks.append(f"{oid}/{manual_id}#0")
            obj.crowd.extend(
                Demonstration(f"row{r:0{uuid_width}d}", oid, part_id, trajectories[r])
                for r in np.flatnonzero(owner == pair).tolist()
            )
        objects[oid] = obj
        fold_of[oid] = int(dealt[j]) * folds // n_objects + 1
    counts = np.bincount(owner, minlength=n_pairs)
    return ArraysConversion(
        dataset=Dataset(objects=objects, folds=fold_of),
        pair_of_row=owner,
        shared_runs=runs,
        pairs_without_demonstrations=tuple(int(p) for p in np.flatnonzero(counts == 0)),
        pair_tasks=tuple(pair_tasks),
    )
