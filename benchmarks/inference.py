"""Training time and predict latency of ``ours``, ``dme`` and ``neighbour-vote``.

On the default synthetic set, or on any Robobarista-format dataset given with
``--dataset`` (e.g. the real crowd data converted by ``robobarista
dataset-from-arrays``, which a researcher brings: it is never downloaded). For each fold of
``--folds``, the models are fitted on the other folds with one torch thread (as in
cross-validation, where folds run side by side), timed in wall-clock and CPU seconds
(the figure a shared machine changes least). On fold 2 (else the first fold given), the
baseline: ``ours`` fitted with subnormal floats kept (as before
:func:`denormals_flushed`), in the same process, whose CPU time over the flushed fit's
is the speed-up. On the first fold, also: ``ours`` fitted with torch's default number of
threads, and ``predict`` of one (point cloud, instruction) against every training
trajectory (the pool) on one torch thread, as the server predicts, timed over test
queries after a warm-up. Every fit prepares its own training data (as a retrain of that
model alone does). The table goes to stdout; the LAST line is one JSON object,
which also gives the epochs early stopping chose for ``ours`` on each fold (its training
time is about proportional to them).

    python benchmarks/inference.py [--folds 1,2,3,4,5] [--calls 300] [--objects 116]
                                   [--dataset DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from robobarista_core.dataset import Dataset, read_dataset
from robobarista_core.learning import create
from robobarista_core.learning.base import PoolModel
from robobarista_core.learning.models.common import neural
from robobarista_core.learning.models.common.neural import TorchPoolModel
from robobarista_core.synth import SynthConfig, generate


def _fit(name: str, train: Any, threads: int) -> tuple[PoolModel, float, float]:
    """The fitted model, its wall-clock and its CPU seconds (this process's, all threads:
    on one thread the time a quiet machine would take, whatever else shares it)."""
    with neural.torch_threads(threads):
        model = create(name)
        start, cpu = time.perf_counter(), time.process_time()
        model.fit(train)
        seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    assert isinstance(model, PoolModel)
    return model, seconds, cpu_seconds


def _fit_keeping_subnormals(name: str, train: Any) -> float:
    """CPU seconds of the one-thread fit as it ran before subnormals were flushed."""
    flushed = neural.denormals_flushed
    neural.denormals_flushed = contextlib.nullcontext  # type: ignore[assignment]
    try:
        return _fit(name, train, 1)[2]
    finally:
        neural.denormals_flushed = flushed


def _latencies_ms(model: PoolModel, queries: list[Any], calls: int) -> NDArray[np.float64]:
    """Predict latencies on one torch thread, as the server predicts (server/cli.py)."""
    with neural.torch_threads(1):
        for points, text in queries[:10]:  # warm-up
            model.predict(points, text)
        out = np.empty(calls)
        for k in range(calls):
            points, text = queries[k % len(queries)]
            start = time.perf_counter()
            model.predict(points, text)
            out[k] = 1000.0 * (time.perf_counter() - start)
    return out


def _folds(text: str) -> list[int]:
    folds = [int(f) for f in text.split(",") if f.strip()]
    if not folds or any(not 1 <= f <= 5 for f in folds):
        raise argparse.ArgumentTypeError(f"folds are 1 to 5, comma-separated; got {text!r}")
    return folds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folds", type=_folds, default=[1, 2, 3, 4, 5], help="held-out folds")
    parser.add_argument("--calls", type=int, default=300, help="timed predict calls (>= 200)")
    parser.add_argument("--objects", type=int, default=116, help="objects of the synthetic set")
    parser.add_argument(
        "--dataset", type=Path, default=None, help="a dataset folder instead of the synthetic set"
    )
    args = parser.parse_args()
    default_threads = torch.get_num_threads()
    dataset = (
        generate(SynthConfig(objects=args.objects))
        if args.dataset is None
        else read_dataset(args.dataset)
    )
    calls = max(args.calls, 200)
    fits: dict[str, list[dict[str, float]]] = {"ours": [], "dme": [], "neighbour-vote": []}
    latency: dict[str, dict[str, float]] = {}
    # The baseline on the fold that trains longest (17 epochs), where it matters most.
    baseline_fold = 2 if 2 in args.folds else args.folds[0]
    baseline = (baseline_fold, float("nan"))
    for index, fold in enumerate(args.folds):
        train, test = dataset.split(fold)
        if fold == baseline_fold:
            baseline = (fold, _fit_keeping_subnormals("ours", train))
        for name, rows in fits.items():
            # A dataset object of its own, so that the fit prepares its training data
            # (the DTW-MT of every pool trajectory to every consensus) as a retrain of
            # that model alone does, not from the cache the fold's other models filled.
            model, seconds, cpu = _fit(name, Dataset(train.objects, train.folds), 1)
            row = {"fold": fold, "seconds": seconds, "cpu_seconds": cpu}
            if isinstance(model, TorchPoolModel) and name == "ours":
                row["epochs"] = model.history_["epochs"][0]
            rows.append(row)
            print(f"fold {fold} {name:4s}: {seconds:6.1f} s, {cpu:6.1f} CPU s", flush=True)
            if index > 0:
                continue
            queries = [(t.part.points, t.instruction) for t in test.tasks()]
            ms = _latencies_ms(model, queries, calls)
            latency[name] = {
                "median": float(np.median(ms)),
                "p99": float(np.percentile(ms, 99)),
                "pool": len(model.pool_),
                "train_default_threads": _fit(name, train, default_threads)[1],
            }
    print(
        f"\n{'fold':>4s} {'ours s':>8s} {'ours CPU s':>11s} {'epochs':>7s} {'dme CPU s':>10s}"
        f" {'vote CPU s':>11s}"
    )
    for ours, dme, vote in zip(fits["ours"], fits["dme"], fits["neighbour-vote"], strict=True):
        print(
            f"{ours['fold']:4d} {ours['seconds']:8.1f} {ours['cpu_seconds']:11.1f} "
            f"{ours['epochs']:7d} {dme['cpu_seconds']:10.1f} {vote['cpu_seconds']:11.1f}"
        )
    print(f"\n{'model':14s} {'predict ms p50':>15s} {'predict ms p99':>15s} {'pool':>6s}")
    for name, row in latency.items():
        print(f"{name:14s} {row['median']:15.2f} {row['p99']:15.2f} {int(row['pool']):6d}")
    kept = baseline[1]
    flushed = next(r["cpu_seconds"] for r in fits["ours"] if r["fold"] == baseline[0])
    print(
        f"\nfold {baseline[0]}, ours, one thread: {kept:.1f} CPU s with subnormals kept, "
        f"{flushed:.1f} flushed: {kept / flushed:.2f}x"
    )
    print(
        json.dumps(
            {
                "predict_ms_median": round(latency["ours"]["median"], 3),
                "predict_ms_p99": round(latency["ours"]["p99"], 3),
                "train_seconds_max_fold": round(max(r["seconds"] for r in fits["ours"]), 2),
                "train_cpu_seconds_max_fold": round(max(r["cpu_seconds"] for r in fits["ours"]), 2),
                "folds": [
                    {
                        "fold": ours["fold"],
                        "train_seconds": round(ours["seconds"], 2),
                        "train_cpu_seconds": round(ours["cpu_seconds"], 2),
                        "epochs": ours["epochs"],
                        "dme_train_cpu_seconds": round(dme["cpu_seconds"], 2),
                        "vote_train_cpu_seconds": round(vote["cpu_seconds"], 2),
                    }
                    for ours, dme, vote in zip(
                        fits["ours"], fits["dme"], fits["neighbour-vote"], strict=True
                    )
                ],
                "baseline_fold": baseline[0],
                "subnormals_kept_cpu_seconds": round(kept, 2),
                "speedup_flushing_subnormals": round(kept / flushed, 3),
                "train_seconds_default_threads": round(latency["ours"]["train_default_threads"], 2),
                "dme_train_seconds_default_threads": round(
                    latency["dme"]["train_default_threads"], 2
                ),
                "dme_predict_ms_median": round(latency["dme"]["median"], 3),
                "dme_predict_ms_p99": round(latency["dme"]["p99"], 3),
                "vote_predict_ms_median": round(latency["neighbour-vote"]["median"], 3),
                "vote_predict_ms_p99": round(latency["neighbour-vote"]["p99"], 3),
                "pool_size": int(latency["ours"]["pool"]),
                "torch_threads_default": default_threads,
                "calls": calls,
            }
        )
    )


if __name__ == "__main__":
    main()
