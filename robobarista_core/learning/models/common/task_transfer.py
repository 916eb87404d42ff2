"""For models that transfer a whole training task: they rank training *tasks* for a
query and return each task's demonstrations, best first (part classifier, similarity,
nearest neighbour)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robobarista_core.learning.training_data import TrainingData

FloatArray = NDArray[np.float64]


def task_rank_scores(
    task_order: NDArray[np.int64], members_by_task: list[list[int]], pool_size: int
) -> FloatArray:
    """Pool scores from an order of tasks (best first) and each task's members, best
    first: every member of a better task outranks every member of a worse one."""
    scores = np.full(pool_size, -np.inf)
    width = max((len(m) for m in members_by_task), default=1) + 1
    for rank, task in enumerate(task_order.tolist()):
        for position, index in enumerate(members_by_task[task]):
            scores[index] = -float(rank * width + position)
    return scores


def members_best_first(data: TrainingData) -> list[list[int]]:
    """Each task's pool indices: its consensus first, then by DTW-MT to the consensus."""
    out = []
    for t, members in enumerate(data.pool_of_task):
        c = int(data.consensus[t])
        rest = sorted((m for m in members if m != c), key=lambda m: data.consensus_to_pool[t, m])
        out.append([c, *rest])
    return out
