"""Reference results to hold the library's figures against.

``REAL_CROWD_ACCURACY``: every model of this library as it stood before the second
learning pass (issue 13), evaluated unchanged with ``robobarista evaluate`` on held-out
real crowd data of the original study that this repository does not hold (122
objects, 244 parts, 1225 crowd demonstrations, folds by object, no expert
demonstrations and no part labels, so the ground truth is the crowd consensus).
Accuracy: % of test instructions with DTW-MT < 10, mean over 5 folds. A synthetic
set that models are chosen on should rank them as these figures do
(:func:`ranking_agreement`).

``PAPER_ACCURACY``: the seed paper's table (Robobarista dataset, 5-fold CV).
"""

from __future__ import annotations

from collections.abc import Mapping

from scipy.stats import spearmanr

REAL_CROWD_ACCURACY: dict[str, float] = {
    "chance": 9.8,
    "ssvm": 59.1,
    "lssvm-kinematic": 59.9,
    "similarity-random": 45.6,
    "similarity-weights": 53.3,
    "ours-no-multimodal": 55.3,
    "ours-no-noise": 30.4,
    "ours": 56.5,
    "dme": 58.2,
}
#: The plain nearest-neighbour transfer on the same real data (language + 2.5 cm grid).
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
    those models (in reference order); ρ is nan with fewer than three."""
    names = [name for name in reference if name in accuracy]
    if len(names) < 3:
        return float("nan"), names
    rho = spearmanr([accuracy[n] for n in names], [reference[n] for n in names]).statistic
    return float(rho), names
