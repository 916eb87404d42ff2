"""Training time and predict latency of ``ours`` and ``dme`` on the default synthetic set.

Fold 1 is held out; both models are fitted on the other folds, once with one torch
thread (as in cross-validation, where folds run side by side) and once with torch's
default number of threads; the one-thread fit also in CPU seconds, the figure a shared
machine changes least. Then ``predict`` of one (point cloud, instruction) against
every training trajectory (the pool) is timed over test queries, after a warm-up.
The table goes to stdout; the LAST line is one JSON object, which also gives the epochs
early stopping ran and chose for ``ours`` (its training time is about proportional to
them, and they depend on the data: 4 on fold 1, 18 on the whole default set).

    python benchmarks/inference.py [--calls 300] [--objects 116]
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from robobarista_core.learning import create
from robobarista_core.learning.base import PoolModel
from robobarista_core.learning.models.common.neural import TorchPoolModel
from robobarista_core.synth import SynthConfig, generate


def _fit_seconds(name: str, train: Any, threads: int) -> tuple[PoolModel, float, float]:
    """The fitted model, its wall-clock and its CPU seconds (this process's, all threads:
    on one thread the time a quiet machine would take, whatever else shares it)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        model = create(name)
        start, cpu = time.perf_counter(), time.process_time()
        model.fit(train)
        seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    finally:
        torch.set_num_threads(previous)
    assert isinstance(model, PoolModel)
    return model, seconds, cpu_seconds


def _latencies_ms(model: PoolModel, queries: list[Any], calls: int) -> NDArray[np.float64]:
    for points, text in queries[:10]:  # warm-up
        model.predict(points, text)
    out = np.empty(calls)
    for k in range(calls):
        points, text = queries[k % len(queries)]
        start = time.perf_counter()
        model.predict(points, text)
        out[k] = 1000.0 * (time.perf_counter() - start)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=300, help="timed predict calls (>= 200)")
    parser.add_argument("--objects", type=int, default=116, help="objects of the synthetic set")
    args = parser.parse_args()
    default_threads = torch.get_num_threads()
    dataset = generate(SynthConfig(objects=args.objects))
    train, test = dataset.split(1)
    queries = [(t.part.points, t.instruction) for t in test.tasks()]
    rows: dict[str, dict[str, float]] = {}
    for name in ("ours", "dme"):
        first, one, one_cpu = _fit_seconds(name, train, 1)
        model, many, _ = _fit_seconds(name, train, default_threads)
        ms = _latencies_ms(model, queries, max(args.calls, 200))
        rows[name] = {
            "train_1": one,
            "train_1_cpu": one_cpu,
            "train_default": many,
            "median": float(np.median(ms)),
            "p99": float(np.percentile(ms, 99)),
            "pool": float(len(model.pool_)),
        }
        if name == "ours":
            assert isinstance(first, TorchPoolModel)
            curves = first.history_["validation"]
            rows[name]["epochs"] = float(first.history_["epochs"][0])
            rows[name]["validation_epochs"] = float(len(curves[0]) - 1 if curves else 0)
    print(
        f"{'model':6s} {'train s (1 thr)':>16s} {'CPU s (1 thr)':>14s} "
        f"{f'train s ({default_threads} thr)':>16s} "
        f"{'predict ms p50':>15s} {'predict ms p99':>15s} {'pool':>6s}"
    )
    for name, row in rows.items():
        print(
            f"{name:6s} {row['train_1']:16.1f} {row['train_1_cpu']:14.1f} "
            f"{row['train_default']:16.1f} "
            f"{row['median']:15.2f} {row['p99']:15.2f} {int(row['pool']):6d}"
        )
    ours, dme = rows["ours"], rows["dme"]
    print(
        json.dumps(
            {
                "predict_ms_median": round(ours["median"], 3),
                "predict_ms_p99": round(ours["p99"], 3),
                "train_seconds_per_fold": round(ours["train_1"], 2),
                "train_cpu_seconds_per_fold": round(ours["train_1_cpu"], 2),
                "epochs": int(ours["epochs"]),
                "validation_epochs": int(ours["validation_epochs"]),
                "dme_train_cpu_seconds_per_fold": round(dme["train_1_cpu"], 2),
                "train_seconds_per_fold_default_threads": round(ours["train_default"], 2),
                "dme_train_seconds_per_fold": round(dme["train_1"], 2),
                "dme_train_seconds_per_fold_default_threads": round(dme["train_default"], 2),
                "dme_predict_ms_median": round(dme["median"], 3),
                "dme_predict_ms_p99": round(dme["p99"], 3),
                "pool_size": int(ours["pool"]),
                "torch_threads_default": default_threads,
                "calls": max(args.calls, 200),
            }
        )
    )


if __name__ == "__main__":
    main()
