"""The sizes and switches of the synthetic dataset, validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from robobarista_core.errors import ConfigError

#: The real Robobarista dataset: 116 objects, 249 parts, 250 instructions in 155
#: manuals, 1225 crowd demonstrations from 71 workers, 5 folds by object.
REAL_OBJECTS = 116
REAL_PARTS = 249
REAL_INSTRUCTIONS = 250
REAL_MANUALS = 155
REAL_CROWD = 1225
REAL_WORKERS = 71
#: Supervoxel sizes of the labelled parts: twice VCCS's 6 mm voxel, up to PCL's
#: tutorial default seed resolution (10 cm).
MIN_LABELLED_SUPERVOXEL_M = 0.012
MAX_LABELLED_SUPERVOXEL_M = 0.1
#: The default: 4 cm supervoxels (the ranking of the models measured on real data came
#: nearer the real one on each of four draws; README, "Results").
LABELLED_SUPERVOXEL_M = 0.04


@dataclass(frozen=True)
class SynthConfig:
    """Sizes of a synthetic dataset. A size of 0 scales with ``objects`` as in the real data."""

    seed: int = field(default=0, metadata={"help": "seed of the random generator"})
    objects: int = field(default=REAL_OBJECTS, metadata={"help": "number of objects"})
    parts: int = field(
        default=0, metadata={"help": "total parts, 1-4 per object (0: 249 per 116 objects)"}
    )
    instructions: int = field(
        default=0, metadata={"help": "total (part, instruction) tasks (0: 250 per 249 parts)"}
    )
    manuals: int = field(
        default=0, metadata={"help": "total manuals, >= 1 per object (0: 155 per 116 objects)"}
    )
    crowd: int = field(
        default=0, metadata={"help": "total crowd demonstrations (0: 4.9 per instruction)"}
    )
    workers: int = field(default=REAL_WORKERS, metadata={"help": "number of crowd workers"})
    folds: int = field(default=5, metadata={"help": "number of cross-validation folds"})
    point_density: float = field(
        default=1.0, metadata={"help": "scale of the number of points per part"}
    )
    labelled_supervoxel_m: float = field(
        default=LABELLED_SUPERVOXEL_M,
        metadata={
            "help": "label each part as an admin would: the scan's supervoxels of this size "
            "(m, >= 0.012) that are mostly the part's; 0: each part is exactly its own points"
        },
    )
    with_labels: bool = field(default=True, metadata={"help": "store part labels"})
    with_colours: bool = field(default=True, metadata={"help": "store point colours"})
    with_experts: bool = field(default=True, metadata={"help": "store expert demonstrations"})
    with_scenes: bool = field(
        default=True, metadata={"help": "store each object's whole scanned scene"}
    )

    def __post_init__(self) -> None:
        for name in ("seed", "objects", "parts", "instructions", "manuals", "crowd", "workers"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool):
                raise ConfigError(f"{name} must be a whole number, got {value!r}")
        for name in ("with_labels", "with_colours", "with_experts", "with_scenes"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if self.seed < 0:
            raise ConfigError(f"seed must be >= 0, got {self.seed}")
        if self.objects < 1:
            raise ConfigError(f"objects must be >= 1, got {self.objects}")
        if not isinstance(self.folds, int) or isinstance(self.folds, bool) or self.folds < 1:
            raise ConfigError(f"folds must be a whole number >= 1, got {self.folds!r}")
        if self.folds > self.objects:
            raise ConfigError(
                f"folds ({self.folds}) cannot exceed objects ({self.objects}): "
                "every fold needs an object"
            )
        if not (
            isinstance(self.point_density, (int, float))
            and math.isfinite(self.point_density)
            and 0.05 <= self.point_density <= 10
        ):
            raise ConfigError(f"point_density must lie in [0.05, 10], got {self.point_density!r}")
        seed = self.labelled_supervoxel_m
        if not (
            isinstance(seed, (int, float))
            and not isinstance(seed, bool)
            and math.isfinite(seed)
            and (seed == 0 or MIN_LABELLED_SUPERVOXEL_M <= seed <= MAX_LABELLED_SUPERVOXEL_M)
        ):
            raise ConfigError(
                f"labelled_supervoxel_m must be 0 (exact parts) or lie in "
                f"[{MIN_LABELLED_SUPERVOXEL_M}, {MAX_LABELLED_SUPERVOXEL_M}] metres, got {seed!r}"
            )
        for name in ("parts", "instructions", "manuals", "crowd"):
            if getattr(self, name) < 0:
                raise ConfigError(
                    f"{name} must be >= 0 (0 means automatic), got {getattr(self, name)}"
                )
        parts = self.n_parts
        if not self.objects <= parts <= 4 * self.objects:
            raise ConfigError(
                f"parts ({parts}) must lie between objects ({self.objects}) and "
                f"4 × objects ({4 * self.objects}): every object has 1 to 4 parts"
            )
        manuals = self.n_manuals
        if manuals < self.objects:
            raise ConfigError(
                f"manuals ({manuals}) must be >= objects ({self.objects}): every object has one"
            )
        instructions = self.n_instructions
        if not manuals <= instructions <= 2 * parts:
            raise ConfigError(
                f"instructions ({instructions}) must lie between manuals ({manuals}) and "
                f"2 × parts ({2 * parts}): a manual has >= 1 step, a part <= 2 steps"
            )
        if instructions < self.objects:
            raise ConfigError(f"instructions ({instructions}) must be >= objects ({self.objects})")
        if self.workers < 1:
            raise ConfigError(f"workers must be >= 1, got {self.workers}")
        per_task = math.ceil(self.n_crowd / instructions)
        if per_task > self.workers:
            raise ConfigError(
                f"{self.n_crowd} crowd demonstrations over {instructions} instructions need at "
                f"least {per_task} workers (a worker does a task once), got {self.workers}"
            )

    # -- derived sizes -------------------------------------------------------------------
    @property
    def n_parts(self) -> int:
        if self.parts:
            return self.parts
        return max(self.objects, round(self.objects * REAL_PARTS / REAL_OBJECTS))

    @property
    def n_manuals(self) -> int:
        if self.manuals:
            return self.manuals
        return max(self.objects, round(self.objects * REAL_MANUALS / REAL_OBJECTS))

    @property
    def n_instructions(self) -> int:
        if self.instructions:
            return self.instructions
        auto = round(self.n_parts * REAL_INSTRUCTIONS / REAL_PARTS)
        return min(2 * self.n_parts, max(auto, self.n_manuals, self.objects))

    @property
    def n_crowd(self) -> int:
        if self.crowd:
            return self.crowd
        return round(self.n_instructions * REAL_CROWD / REAL_INSTRUCTIONS)
