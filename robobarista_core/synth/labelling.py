"""Parts as an admin labels them: whole supervoxels of the scan, not exact surfaces.

A real part's cloud is what its labeller picked. The platform over-segments a scene into
supervoxels (VCCS, as the admin dashboard does) and the admin clicks the ones that make
up the part. Supervoxel borders follow colour and surface normals, not the part's edges
exactly, so a labelled part misses some of its own points and keeps patches of the body
around it; the part frame, computed from the labelled cloud, moves with them. The
generator labels its parts this way when ``SynthConfig.labelled_supervoxel_m`` is set
(0 keeps each part exactly its own points).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robobarista_core.segmentation.vccs import SupervoxelConfig, supervoxels
from robobarista_core.synth.geometry import F

#: The share of a supervoxel's points that must be the part's for the admin to take it.
MAJORITY = 0.5


def labelled_parts(
    points: F,
    colours: NDArray[np.uint8] | None,
    owner: NDArray[np.integer],
    parts: int,
    seed_size: float,
    viewpoint: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> list[NDArray[np.int64]]:
    """The points an admin labels as each part ``k`` of ``0 .. parts − 1``.

    ``points`` (N, 3) the scan, ``colours`` (N, 3) its colours (or None), ``owner`` (N,)
    the true owner of each point (a part's index, negative for the body and the support).
    The scan is over-segmented into supervoxels of ``seed_size`` metres; a supervoxel goes
    to the part that holds at least half of its points. A part too small to hold half of
    any supervoxel gets the one that holds most of its points (only its own points of it
    when another part holds that supervoxel), as an admin would still click it.

    Returns one sorted index array per part; the arrays are disjoint and none is empty
    when each part owns a point.
    """
    segments = supervoxels(
        points, colours, config=SupervoxelConfig(seed_size=seed_size), viewpoint=viewpoint
    )
    labels = segments.labels
    rows = np.where(owner >= 0, owner, parts).astype(np.int64)  # body and support: one row
    counts = np.zeros((len(segments), parts + 1), dtype=np.int64)
    np.add.at(counts, (labels, rows), 1)
    plurality = np.argmax(counts, axis=1)
    taken = (plurality < parts) & (counts.max(axis=1) >= MAJORITY * counts.sum(axis=1))
    holder = np.where(taken, plurality, -1)  # the part each supervoxel is labelled as
    exact: dict[int, int] = {}  # part -> the other part's supervoxel it keeps its points of
    for k in range(parts):
        if not np.any(holder == k) and counts[:, k].any():
            best = int(np.argmax(counts[:, k]))
            if holder[best] < 0:
                holder[best] = k
            else:
                exact[k] = best
    point_holder = holder[labels]
    for k, best in exact.items():
        point_holder[(labels == best) & (owner == k)] = k
    return [np.flatnonzero(point_holder == k).astype(np.int64) for k in range(parts)]
