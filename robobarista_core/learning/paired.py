"""Two models on the same test tasks: their difference, and whether it is beyond noise.

The promotion guard compares a candidate with the serving model on the same folds, the
same test tasks and the same ground truth. A difference of a few points of accuracy
between two such runs is mostly which of several near-equal trajectories wins a task's
argmax: the fold-to-fold spread of one model is ±5-8 points on a few hundred tasks. So
the guard asks a stated question of the per-task pairs instead of comparing means:

*Paired bootstrap over test tasks* (Efron & Tibshirani, ch. 16): the tasks are
resampled with replacement ``resamples`` times (a fixed seed, so a decision can be
repeated); each resample gives the candidate-minus-serving difference of accuracy
(points) and of mean DTW-MT. The candidate is *worse beyond noise* when the one-sided
``level`` bound of the difference lies past the margin: the accuracy difference's upper
bound below ``-accuracy_margin`` points, or the DTW-MT difference's lower bound above
``dtw_margin``. Two models of equal quality therefore pass about ``level`` of the time
(equal means a difference of zero, well inside both bounds); a clearly worse one fails
as soon as there are enough tasks to show it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from robobarista_core.errors import RobobaristaError


@dataclass(frozen=True)
class PairedDifference:
    """One measure of both models on the same tasks: their values, the candidate's
    minus the serving model's, and the one-sided bounds of that difference at the
    comparison's level (``low``: the lower bound, ``high``: the upper one)."""

    candidate: float
    serving: float
    difference: float
    low: float
    high: float


@dataclass(frozen=True)
class PairedComparison:
    tasks: int
    level: float
    resamples: int
    accuracy: PairedDifference  # percentage points
    dtw: PairedDifference  # per-instruction DTW-MT
    accuracy_margin: float
    dtw_margin: float

    @property
    def worse_accuracy(self) -> bool:
        return self.accuracy.high < -self.accuracy_margin

    @property
    def worse_dtw(self) -> bool:
        return self.dtw.low > self.dtw_margin

    @property
    def worse(self) -> bool:
        """Whether the candidate is worse than the serving model beyond noise."""
        return self.worse_accuracy or self.worse_dtw

    def explain(self) -> str:
        """The decision in words and numbers."""
        pct = round(100 * self.level)
        acc, dtw = self.accuracy, self.dtw
        accuracy = (
            f"accuracy {acc.candidate:.1f} % against the serving model's {acc.serving:.1f} % "
            f"({acc.difference:+.1f} points; {pct} % bound {acc.high:+.1f}, "
            f"margin -{self.accuracy_margin:g})"
        )
        distance = (
            f"per-instruction DTW-MT {dtw.candidate:.2f} against {dtw.serving:.2f} "
            f"({dtw.difference:+.2f}; {pct} % bound {dtw.low:+.2f}, margin +{self.dtw_margin:g})"
        )
        where = f"on the same {self.tasks} test tasks, paired bootstrap of {self.resamples}"
        problems = [
            text
            for worse, text in ((self.worse_accuracy, accuracy), (self.worse_dtw, distance))
            if worse
        ]
        if problems:
            return f"not promoted: worse beyond noise {where}: " + "; ".join(problems)
        return f"not worse beyond noise {where}: {accuracy}; {distance}"

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "worse": self.worse}


def paired_comparison(
    candidate: ArrayLike,
    serving: ArrayLike,
    *,
    threshold: float,
    accuracy_margin: float = 1.0,
    dtw_margin: float = 0.5,
    level: float = 0.95,
    resamples: int = 2000,
    seed: int = 0,
) -> PairedComparison:
    """Compare per-task DTW-MT of two models on the same tasks, in the same order (see
    the module); ``threshold``: a task is accurate below it."""
    c = np.asarray(candidate, dtype=np.float64)
    s = np.asarray(serving, dtype=np.float64)
    if c.shape != s.shape or c.ndim != 1 or c.size == 0:
        raise RobobaristaError(
            f"a paired comparison needs the same tasks for both models, got {c.size} and {s.size}"
        )
    if not (0.5 < level < 1.0) or resamples < 100:
        raise RobobaristaError(f"level in (0.5, 1) and resamples >= 100, got {level}, {resamples}")
    hits = (c < threshold).astype(np.float64) - (s < threshold).astype(np.float64)
    gaps = c - s
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, c.size, size=(resamples, c.size))
    boot_hits = 100.0 * hits[picks].mean(axis=1)
    boot_gaps = gaps[picks].mean(axis=1)

    def measure(diffs: np.ndarray, boot: np.ndarray, a: float, b: float) -> PairedDifference:
        return PairedDifference(
            candidate=a,
            serving=b,
            difference=float(diffs.mean()),
            low=float(np.quantile(boot, 1.0 - level)),
            high=float(np.quantile(boot, level)),
        )

    return PairedComparison(
        tasks=int(c.size),
        level=level,
        resamples=resamples,
        accuracy=measure(
            100.0 * hits,
            boot_hits,
            100.0 * float(np.mean(c < threshold)),
            100.0 * float(np.mean(s < threshold)),
        ),
        dtw=measure(gaps, boot_gaps, float(c.mean()), float(s.mean())),
        accuracy_margin=accuracy_margin,
        dtw_margin=dtw_margin,
    )
