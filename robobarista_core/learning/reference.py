"""Reference results to hold the library's figures against.

``REAL_CROWD_ACCURACY``: every model of this library at e4490fe (after the second
learning pass), evaluated unchanged with ``robobarista evaluate --ground-truth
consensus`` on held-out real crowd data of the original study, in a conversion and a
split into folds that this repository does not hold (122 objects, 244 parts, 1225
crowd demonstrations, 5 folds by object, no expert demonstrations and no part labels,
so the ground truth is the crowd consensus), as issue 25 reports them. Accuracy: % of
test instructions with DTW-MT < 10, mean over 5 folds. The public form of the same data
(``robobarista dataset-from-arrays``) is now the benchmark that chooses models
(``docs/evaluation-real/``); these figures remain what the synthetic set's ranking is
held to (:func:`ranking_agreement`), and :func:`ranking_bootstrap` says how far the
test tasks' sampling alone moves that agreement.

``PAPER_ACCURACY``: the seed paper's table (Robobarista dataset, 5-fold CV).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.stats import rankdata, spearmanr

REAL_CROWD_ACCURACY: dict[str, float] = {
    "chance": 9.0,
    "ssvm": 58.6,
    "lssvm-kinematic": 58.6,
    "similarity-random": 50.1,
    "similarity-weights": 53.3,
    "ours-no-multimodal": 56.1,
    "ours-no-noise": 55.3,
    "ours": 56.9,
    "dme": 56.6,
}
#: The plain nearest-neighbour transfer on the same real data, computed directly on the
#: public arrays (cosine of the bag of words plus cosine of the 2.5 cm grid).
REAL_CROWD_NEAREST_NEIGHBOUR = 60.0

PAPER_ACCURACY: dict[str, float] = {
    "chance": 11.2,
    "part-classifier": 23.3,
    "ssvm": 26.9,
    "lssvm-kinematic": 40.8,
    "similarity-random": 49.4,
    "similarity-weights": 53.7,
    "ours-no-multimodal": 51.9,
    "ours-no-noise": 49.7,
    "ours-experts": 53.1,
    "ours": 60.0,
}


def ranking_agreement(
    accuracy: Mapping[str, float], reference: Mapping[str, float] = REAL_CROWD_ACCURACY
) -> tuple[float, list[str]]:
    """Spearman's ρ between ``accuracy`` and ``reference`` over the models in both, and
    those models (in reference order); ρ is nan with fewer than three, or when every
    model has the same accuracy."""
    names = [name for name in reference if name in accuracy]
    if len(names) < 3 or len({accuracy[n] for n in names}) == 1:
        return float("nan"), names
    rho = spearmanr([accuracy[n] for n in names], [reference[n] for n in names]).statistic
    return float(rho), names


#: The ranking agreement the issue asks of a synthetic set (issue 13).
RANKING_TARGET = 0.8


def draws_agreement(
    draws: Sequence[Mapping[str, float]], models: Sequence[str] = tuple(REAL_CROWD_ACCURACY)
) -> NDArray[np.float64]:
    """(D, D) Spearman's ρ between the accuracies of every two draws (datasets from one
    generator, the same models on each), over those of ``models`` evaluated on both; 1 on
    the diagonal, nan where fewer than three are shared or one draw ties them all.

    Two draws of one generator agree with each other only so well: were the real crowd
    data one more draw, a draw could be expected to agree with it about as well, and no
    better. This is the ceiling of :func:`ranking_agreement` on a set of that size."""
    out = np.eye(len(draws))
    for i, first in enumerate(draws):
        for j in range(i + 1, len(draws)):
            second = {n: draws[j][n] for n in models if n in draws[j]}
            out[i, j] = out[j, i] = ranking_agreement(first, second)[0]
    return out


def agreement_with_the_others(
    draws: Sequence[Mapping[str, float]], models: Sequence[str] = tuple(REAL_CROWD_ACCURACY)
) -> list[float]:
    """Spearman's ρ of each draw with the mean accuracy of the other draws, over those of
    ``models`` evaluated on every draw; nan with one draw or fewer than three such models.

    A synthetic set is judged by the mean of its draws against one real dataset. Were
    the real data one more draw of the generator, it would meet that mean as a draw meets
    the mean of the others: the agreement that a generator ranking the models exactly as
    the real world does could be expected to reach, given the models' noise from draw to
    draw."""
    shared = [n for n in models if all(n in draw for draw in draws)]
    out: list[float] = []
    for i, draw in enumerate(draws):
        others = [d for j, d in enumerate(draws) if j != i]
        if not others or len(shared) < 3:
            out.append(float("nan"))
            continue
        mean = {n: float(np.mean([d[n] for d in others])) for n in shared}
        out.append(ranking_agreement({n: draw[n] for n in shared}, mean)[0])
    return out


@dataclass(frozen=True)
class RankingBootstrap:
    """Spearman's ρ against the real crowd data and its spread over resampled test tasks.

    ``low``/``high``: the central ``level`` interval of ρ over ``resamples`` bootstrap
    resamples; ``reaching_target``: their share with ρ ≥ ``target``; ``accuracy``: each
    model's accuracy interval (%, same resamples), for error bars."""

    rho: float
    low: float
    high: float
    level: float
    resamples: int
    target: float
    reaching_target: float
    accuracy: dict[str, tuple[float, float]]

    def to_json(self) -> dict[str, object]:
        return {k: (dict(v) if isinstance(v, dict) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_json(cls, data: Mapping[str, object]) -> RankingBootstrap:
        accuracy = data["accuracy"]
        assert isinstance(accuracy, Mapping)
        return cls(
            **{k: v for k, v in data.items() if k != "accuracy"},  # type: ignore[arg-type]
            accuracy={str(k): (float(v[0]), float(v[1])) for k, v in accuracy.items()},
        )


def ranking_bootstrap(
    results: Mapping[str, Sequence[tuple[int, str, float]]],
    threshold: float,
    reference: Mapping[str, float] = REAL_CROWD_ACCURACY,
    resamples: int = 2000,
    level: float = 0.9,
    seed: int = 0,
) -> RankingBootstrap | None:
    """ρ of the models' accuracies against ``reference``, with a paired bootstrap over test
    tasks: each resample draws every fold's test tasks with replacement (the same draw for
    every model), and accuracy is the mean over folds of the share below ``threshold``, as
    in the evaluation. ``results``: per model, (fold, task, DTW-MT) of each test task; only
    the tasks every model was tested on count. None with fewer than three models in
    ``reference``, or no task they all share."""
    names = [name for name in reference if name in results]
    if len(names) < 3:
        return None
    keyed = {name: {(fold, task): dtw for fold, task, dtw in results[name]} for name in names}
    tasks = sorted(set.intersection(*(set(k) for k in keyed.values())))
    if not tasks:
        return None
    hits = np.array([[keyed[n][t] < threshold for t in tasks] for n in names], dtype=float)
    folds = np.array([fold for fold, _ in tasks])
    rng = np.random.default_rng(seed)
    per_fold = []
    for fold in np.unique(folds):
        columns = np.flatnonzero(folds == fold)
        draws = columns[rng.integers(len(columns), size=(resamples, len(columns)))]
        per_fold.append(hits[:, draws].mean(axis=2))  # (models, resamples)
    accuracy = 100.0 * np.mean(per_fold, axis=0)  # (models, resamples)
    real = rankdata([reference[n] for n in names])
    ranks = rankdata(accuracy, axis=0)
    ranks -= ranks.mean(axis=0)
    centred = real - real.mean()
    with np.errstate(invalid="ignore", divide="ignore"):
        rhos = (centred @ ranks) / (np.linalg.norm(centred) * np.linalg.norm(ranks, axis=0))
    rhos = rhos[np.isfinite(rhos)]
    tail = 100.0 * (1.0 - level) / 2.0
    observed = {
        name: 100.0 * float(np.mean([hits[k, folds == f].mean() for f in np.unique(folds)]))
        for k, name in enumerate(names)
    }
    rho, _ = ranking_agreement(observed, reference)
    return RankingBootstrap(
        rho=rho,
        low=float(np.percentile(rhos, tail)),
        high=float(np.percentile(rhos, 100.0 - tail)),
        level=level,
        resamples=resamples,
        target=RANKING_TARGET,
        reaching_target=float(np.mean(rhos >= RANKING_TARGET - 1e-12)),
        accuracy={
            n: (
                float(np.percentile(accuracy[k], tail)),
                float(np.percentile(accuracy[k], 100.0 - tail)),
            )
            for k, n in enumerate(names)
        },
    )
