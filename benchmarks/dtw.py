"""All-pairs DTW-MT of the crowd trajectories of a dataset, against a plain-Python baseline.

    python benchmarks/dtw.py [--dataset DIR] [--sample-pairs 30]

Loads the default synthetic dataset (generated in-process), or the Robobarista-format
folder ``--dataset``; computes the all-pairs DTW-MT matrix of its crowd trajectories on
every core (compile time excluded but reported); then times the pure-Python reference
(``tests/core/reference_dtw.py``) and the compiled kernel on the same sample of pairs,
checks that they agree to 1e-9 and prints the per-pair speed-up. The last line of the
output is one JSON object with the numbers.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from anywhere: import tests.core.*
    sys.path.insert(0, str(ROOT))

from robobarista_core.config import DTWConfig  # noqa: E402
from robobarista_core.dtw import PackedTrajectories, _dtw_pairs, dtw_mt_matrix, pack  # noqa: E402
from robobarista_core.synth import SynthConfig, generate  # noqa: E402
from robobarista_core.trajectory import Trajectory  # noqa: E402
from tests.core.reference_dtw import dtw_mt_reference_detail  # noqa: E402

TOLERANCE = 1e-9


def load_crowd(dataset: Path | None) -> tuple[str, list[Trajectory]]:
    """(description, crowd trajectories) of ``dataset``, else of the default synthetic set."""
    if dataset is not None:
        from robobarista_core.dataset import read_dataset

        demos = read_dataset(dataset).demonstrations("crowd")
        return f"dataset {dataset}", [d.trajectory for d in demos]
    demos = generate(SynthConfig()).demonstrations("crowd")
    return f"the default synthetic dataset ({SynthConfig()})", [d.trajectory for d in demos]


def cell_count(packed: PackedTrajectories) -> int:
    """DP cells of the upper triangle of the all-pairs matrix: Σ_{i<j} m_i·m_j."""
    lengths = packed.lengths.astype(np.float64)
    return round((lengths.sum() ** 2 - (lengths**2).sum()) / 2)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dataset", type=Path, default=None, help="a Robobarista dataset folder")
    parser.add_argument("--sample-pairs", type=int, default=30, help="pairs timed in Python")
    args = parser.parse_args(argv)
    config = DTWConfig()

    source, trajectories = load_crowd(args.dataset)
    print(f"source: {source}")
    t0 = time.perf_counter()
    packed = pack(trajectories, config)
    pack_seconds = time.perf_counter() - t0
    k = len(packed)
    pairs = k * (k - 1) // 2
    cells = cell_count(packed)
    mean_length = float(packed.lengths.mean())
    print(f"{k} crowd trajectories, {pairs} pairs, mean smoothed length {mean_length:.1f}")

    t0 = time.perf_counter()
    dtw_mt_matrix(pack(trajectories[:3], config), config)  # compiles, or loads the cache
    compile_seconds = time.perf_counter() - t0

    threads = numba.get_num_threads()
    t0 = time.perf_counter()
    matrix = dtw_mt_matrix(packed, config, progress="all-pairs DTW-MT")
    matrix_seconds = time.perf_counter() - t0
    cells_per_second = cells / matrix_seconds
    print(
        f"full matrix: {matrix_seconds:.2f} s on {threads} threads "
        f"({cells_per_second / 1e6:.0f} M cells/s, "
        f"{threads * 1e9 / cells_per_second:.2f} ns per cell per thread); "
        f"first call (compile/cache load) {compile_seconds:.2f} s; packing {pack_seconds:.2f} s"
    )

    rng = np.random.default_rng(0)
    sample = np.array(
        [rng.choice(k, size=2, replace=False) for _ in range(args.sample_pairs)], dtype=np.int64
    )
    sample.sort(axis=1)  # as the matrix computes them: row < column
    smoothed = [
        Trajectory(
            packed.gripper[packed.offsets[i] : packed.offsets[i + 1]],
            packed.translations[packed.offsets[i] : packed.offsets[i + 1]],
            packed.quaternions[packed.offsets[i] : packed.offsets[i + 1]],
        )
        for i in range(k)
    ]
    t0 = time.perf_counter()
    reference = [dtw_mt_reference_detail(smoothed[a], smoothed[b], config) for a, b in sample]
    reference_per_pair = (time.perf_counter() - t0) / len(sample)

    repeats = max(1, int(2.0 / max(reference_per_pair * 1e-3, 1e-7) / len(sample)))
    repeated = np.tile(sample, (repeats, 1))
    numba.set_num_threads(1)
    try:
        t0 = time.perf_counter()
        kernel = _dtw_pairs(packed, packed, repeated, config)
        kernel_per_pair = (time.perf_counter() - t0) / len(repeated)
    finally:
        numba.set_num_threads(threads)
    t0 = time.perf_counter()
    _dtw_pairs(packed, packed, repeated, config)
    kernel_per_pair_all = (time.perf_counter() - t0) / len(repeated)

    values = kernel[: len(sample)]
    mismatched = 0
    for (a, b), (value, _closest), got, in_matrix in zip(
        sample.tolist(),
        reference,
        values.tolist(),
        matrix[sample[:, 0], sample[:, 1]].tolist(),
        strict=True,
    ):
        assert got == in_matrix, (a, b, got, in_matrix)
        if abs(got - value) > TOLERANCE * max(1.0, abs(value)):
            mismatched += 1
            print(f"  pair ({a}, {b}): kernel {got!r} reference {value!r}")
    speedup = reference_per_pair / kernel_per_pair
    print(
        f"reference {reference_per_pair * 1e3:.1f} ms per pair; kernel "
        f"{kernel_per_pair * 1e6:.1f} µs per pair on 1 thread ({repeats}× the {len(sample)} "
        f"pairs), {kernel_per_pair_all * 1e6:.1f} µs on {threads}: speed-up {speedup:.0f}× "
        f"(1 thread), {reference_per_pair / kernel_per_pair_all:.0f}× ({threads} threads); "
        f"{len(sample) - mismatched}/{len(sample)} agree to {TOLERANCE:g}"
    )
    print(
        json.dumps(
            {
                "source": source,
                "trajectories": k,
                "pairs": pairs,
                "threads": threads,
                "full_matrix_seconds": round(matrix_seconds, 4),
                "compile_seconds": round(compile_seconds, 4),
                "cells": cells,
                "cells_per_second": round(cells_per_second),
                "ns_per_cell_per_thread": round(threads * 1e9 / cells_per_second, 3),
                "mean_smoothed_length": round(mean_length, 3),
                "reference_seconds_per_pair": reference_per_pair,
                "kernel_seconds_per_pair": kernel_per_pair,
                "kernel_seconds_per_pair_all_threads": kernel_per_pair_all,
                # Per pair as the library runs it (every core), and on one thread.
                "speedup_vs_reference": round(reference_per_pair / kernel_per_pair_all, 1),
                "speedup_vs_reference_one_thread": round(speedup, 1),
                "sample_pairs": len(sample),
                "sample_agree": len(sample) - mismatched,
                "config": config.as_dict(),
            }
        )
    )
    return 0 if mismatched == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
