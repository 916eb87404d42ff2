"""Features of the three modalities, as in the seed paper.

- point cloud → two 10×10×10 occupancy grids centred on the part-frame origin,
  with cells of 1 cm and of 2.5 cm (10 cm and 25 cm cubes): binary occupancy of the
  points, or, for a part that carries its own grid (the public crowd arrays), that
  grid resampled (:func:`part_grid`);
- language → bag of words, stop words removed, vocabulary from training only;
  unknown words are ignored (an instruction of only unknown words is all zeros).
  A word is a run of Unicode letters and digits, case-folded after NFKC
  normalisation: "2nd", "3-way" (→ "3", "way"), "220V" (→ "220v"), "café",
  "Knopf drücken";
- trajectory → normalised to a fixed number of waypoints, each
  (gripper one-hot (3), translation (3) m, quaternion (4) with w >= 0).
"""

from __future__ import annotations

import re
import unicodedata
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robobarista_core.config import InterpolationConfig
from robobarista_core.dataset.model import PointCloud
from robobarista_core.errors import ConfigError, TrajectoryError
from robobarista_core.interpolation import minimum_normalized_length, normalize_length, smooth
from robobarista_core.trajectory import Trajectory

FloatArray = NDArray[np.float64]

#: English function words that carry no manipulation meaning. Direction words
#: (up, down, left, right, back, out, off, on) are deliberately *kept*.
STOP_WORDS = frozenset(
    """
    a an the this that these those it its of to for from with by at in into onto as and
    or then so is are be been being was were will would can could should shall may might
    must do does did please you your yours we our i me my he she they them their there
    here which who whom what when where while until once also just very too quite really
    now again some any each every all both either neither such only own same than more
    most other another until let lets make sure gently slowly carefully firmly kindly
    """.split()  # noqa: SIM905
)

#: A run of Unicode letters and digits: ``\w`` without the underscore.
_WORD = re.compile(r"[^\W_]+")


def tokenize(text: str) -> list[str]:
    """Words (Unicode letters and digits) of ``text``, case-folded, stop words removed.

    NFKC normalisation first, so that a decomposed "é" (e + combining accent) is one
    letter and a ligature ("ﬁ") its letters; case folding maps "ß" to "ss".
    """
    folded = unicodedata.normalize("NFKC", text).casefold()
    return [w for w in _WORD.findall(folded) if w not in STOP_WORDS]


@dataclass(frozen=True)
class FeatureConfig:
    """The sizes of every feature; reported with results."""

    grid_cells: int = 10
    fine_cell_m: float = 0.01
    coarse_cell_m: float = 0.025
    trajectory_length: int = 15
    min_word_count: int = 1
    interpolation: InterpolationConfig = field(default_factory=InterpolationConfig)

    def __post_init__(self) -> None:
        if self.grid_cells < 1:
            raise ConfigError(f"grid_cells must be >= 1, got {self.grid_cells}")
        if not (self.fine_cell_m > 0 and self.coarse_cell_m > 0):
            raise ConfigError("grid cell sizes must be positive")
        if self.trajectory_length < 2:
            raise ConfigError(f"trajectory_length must be >= 2, got {self.trajectory_length}")
        if self.min_word_count < 1:
            raise ConfigError(f"min_word_count must be >= 1, got {self.min_word_count}")

    @property
    def point_cloud_dim(self) -> int:
        return 2 * self.grid_cells**3

    @property
    def trajectory_dim(self) -> int:
        return 10 * self.trajectory_length


def occupancy_grid(xyz: FloatArray, cells: int, cell_m: float) -> FloatArray:
    """Binary occupancy (cells³,) of points (N, 3) in a cube of side cells·cell_m at the origin."""
    index = np.floor(xyz / cell_m + cells / 2.0).astype(np.int64)
    inside = np.all((index >= 0) & (index < cells), axis=1)
    grid = np.zeros((cells, cells, cells))
    i = index[inside]
    grid[i[:, 0], i[:, 1], i[:, 2]] = 1.0
    return grid.ravel()


def part_grid(points: PointCloud, cells: int, cell_m: float) -> FloatArray:
    """The (cells³,) grid of a part-frame cloud at ``cell_m`` metres a cell: its own
    :class:`~robobarista_core.dataset.model.OccupancyGrid` resampled (values scaled to
    at most 1) when it has one, else the binary :func:`occupancy_grid` of its points.
    The one place a model or a statistic gets a part's grid from."""
    if points.grid is not None:
        return points.grid.resample(cells, cell_m)
    return occupancy_grid(points.xyz, cells, cell_m)


def point_cloud_features(points: PointCloud, config: FeatureConfig) -> FloatArray:
    """The fine and coarse grids (:func:`part_grid`), concatenated: (2·cells³,)."""
    return np.concatenate(
        [
            part_grid(points, config.grid_cells, config.fine_cell_m),
            part_grid(points, config.grid_cells, config.coarse_cell_m),
        ]
    )


@dataclass(frozen=True)
class Vocabulary:
    """Words seen in training instructions (at least ``min_count`` times), in sorted order."""

    words: tuple[str, ...]

    @classmethod
    def fit(cls, instructions: Iterable[str], min_count: int = 1) -> Vocabulary:
        counts = Counter(w for text in instructions for w in tokenize(text))
        return cls(tuple(sorted(w for w, c in counts.items() if c >= min_count)))

    def __len__(self) -> int:
        return len(self.words)

    def encode(self, instruction: str) -> FloatArray:
        """Word counts (len(vocabulary),); unknown words are ignored."""
        index = {w: k for k, w in enumerate(self.words)}
        out = np.zeros(len(self.words))
        for word in tokenize(instruction):
            k = index.get(word)
            if k is not None:
                out[k] += 1.0
        return out

    def unknown_words(self, instruction: str) -> list[str]:
        known = set(self.words)
        return [w for w in tokenize(instruction) if w not in known]


def _resampled_arrays(
    trajectory: Trajectory, config: FeatureConfig
) -> tuple[NDArray[np.int8], FloatArray, FloatArray]:
    """Gripper (L,), translations (L, 3), rotations (L, 4) of a length-L resampling.

    :func:`normalize_length` where it can keep every gripper change; a very erratic
    trajectory (more gripper changes than L/2) is instead sampled at L evenly
    spaced waypoints of its smooth form.
    """
    length = config.trajectory_length
    if minimum_normalized_length(trajectory, config.interpolation) <= length:
        norm = normalize_length(trajectory, length, config.interpolation)
        return norm.gripper, norm.translations, norm.rotations
    dense = smooth(trajectory, config.interpolation)
    pick = np.linspace(0, len(dense) - 1, length).round().astype(np.int64)
    return dense.gripper[pick], dense.translations[pick], dense.rotations[pick]


def trajectory_features(trajectory: Trajectory, config: FeatureConfig) -> FloatArray:
    """(10·length,): per waypoint gripper one-hot (3), translation (3), quaternion (4)."""
    gripper, translations, rotations = _resampled_arrays(trajectory, config)
    one_hot = np.eye(3)[gripper.astype(np.int64)]
    q = rotations * np.where(rotations[:, 3:] < 0, -1.0, 1.0)
    return np.concatenate([one_hot, translations, q], axis=1).ravel()


def training_problem(trajectory: Trajectory, config: FeatureConfig | None = None) -> str | None:
    """Why ``trajectory`` cannot be learnt from, or None when it can.

    The one definition of a trajectory that trains, used where demonstrations come in
    (the server refuses a submission with this reason) and where training data are
    read (a stored one that fails is left out with it): its smooth form (what DTW-MT
    reads) and its length-normalised features (what the models read) can be made.
    """
    config = config or FeatureConfig()
    try:
        smooth(trajectory, config.interpolation)
        features = trajectory_features(trajectory, config)
    except TrajectoryError as error:
        return str(error)
    if not np.all(np.isfinite(features)):
        return "its features are not finite"
    return None


def trajectory_feature_matrix(
    trajectories: Sequence[Trajectory], config: FeatureConfig
) -> FloatArray:
    """Stacked :func:`trajectory_features`: (K, 10·length)."""
    if not trajectories:
        return np.zeros((0, config.trajectory_dim))
    return np.stack([trajectory_features(t, config) for t in trajectories])


def l2_rows(matrix: FloatArray) -> FloatArray:
    """Rows scaled to unit length (zero rows stay zero)."""
    norms = np.linalg.norm(matrix, axis=-1, keepdims=True)
    return np.asarray(matrix / np.where(norms > 0, norms, 1.0))
