"""Simulated success of a cross-validation's transfers, and how well DTW-MT predicts it.

:func:`simulate_results` executes every model's predicted trajectory of every test task
in MuJoCo and adds ``success_rate`` (mean ± std over folds, %) to each model's summary;
:func:`write_simulation_report` draws success against DTW-MT to the ground truth over
all test tasks, with the rates of success below and above the accuracy threshold (10):
how well the paper's "DTW-MT < 10 is likely to succeed" predicts real operation.
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from robobarista_core.dataset.model import Dataset, TaskKey
from robobarista_core.learning.evaluation import EvaluationResult
from robobarista_core.learning.task_results import TaskRecord, task_records
from robobarista_core.sim.config import SimConfig
from robobarista_core.sim.execution import Simulators
from robobarista_core.sim.model import SimulationError

#: Width of the DTW-MT bins of the success curve.
_BIN = 2.5


def parse_task_key(text: str) -> TaskKey:
    """``objNNN/manual_NNN#K`` (``str(TaskKey)``) back to a :class:`TaskKey`."""
    try:
        object_id, rest = text.split("/", 1)
        manual_id, step = rest.rsplit("#", 1)
        return TaskKey(object_id, manual_id, int(step))
    except ValueError:
        raise SimulationError(f"not a task key (objNNN/manual_NNN#K): {text!r}") from None


def by_threshold(records: list[TaskRecord], threshold: float) -> dict[str, dict[str, float]]:
    """Success rate (%) and count of the simulated records below and at/above ``threshold``."""
    out: dict[str, dict[str, float]] = {}
    for side, keep in (("below", True), ("above", False)):
        outcomes = [
            bool(r.simulation["success"])
            for r in records
            if r.simulation is not None and (r.dtw < threshold) == keep
        ]
        rate = 100.0 * float(np.mean(outcomes)) if outcomes else 0.0
        chosen = outcomes
        out[side] = {"tasks": float(len(chosen)), "success_rate": rate}
    return out


def simulate_results(
    result: EvaluationResult,
    dataset: Dataset,
    *,
    config: SimConfig | None = None,
    progress: bool = False,
) -> list[TaskRecord]:
    """Simulate every model's prediction of every test task of ``result``.

    Adds each model's ``success_rate`` (and each fold's) and ``params["simulation"]``
    (the config, the tasks simulated and skipped, success below and above the accuracy
    threshold); returns the per-task records with their ``simulation`` filled in. Tasks
    of objects without kinematics are skipped (their ``simulation`` stays None).
    """
    config = config or SimConfig()
    records = task_records(result)
    simulators = Simulators(dataset.objects, config)
    skipped: dict[str, str] = {}
    bar = tqdm(
        total=len(records), desc="simulation", unit="task", file=sys.stderr, disable=not progress
    )
    for record in records:
        bar.update()
        if record.trajectory is None:
            continue
        key = parse_task_key(record.task)
        try:
            outcome = simulators.execute(key, record.trajectory)
        except SimulationError as error:
            skipped.setdefault(key.object_id, str(error))
            continue
        record.simulation = outcome.to_json()
    bar.close()
    for name, summary in result.models.items():
        mine = [r for r in records if r.model == name and r.simulation is not None]
        if not mine:
            continue
        per_fold: dict[int, list[bool]] = {}
        for r in mine:
            assert r.simulation is not None
            per_fold.setdefault(r.fold, []).append(bool(r.simulation["success"]))
        rates = {fold: 100.0 * float(np.mean(v)) for fold, v in per_fold.items()}
        summary.success_rate = {
            "mean": float(np.mean(list(rates.values()))),
            "std": float(np.std(list(rates.values()))),
        }
        for entry in summary.folds:
            if int(entry["fold"]) in rates:
                entry["success_rate"] = rates[int(entry["fold"])]
    threshold = float(result.params.get("accuracy_threshold", 10.0))
    simulated = [r for r in records if r.simulation is not None]
    result.params["simulation"] = {
        **config.as_dict(),
        "tasks_simulated": len(simulated),
        "objects_skipped": skipped,
        "by_dtw_threshold": by_threshold(simulated, threshold),
    }
    return records


def write_simulation_report(
    records: list[TaskRecord], out_dir: str | Path, threshold: float = 10.0
) -> Path:
    """``success_vs_dtw.png``: success against DTW-MT over every simulated test task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    simulated = [r for r in records if r.simulation is not None]
    out = Path(out_dir) / "success_vs_dtw.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7.5, 4.8), dpi=120)
    if simulated:
        dtw = np.array([r.dtw for r in simulated])
        success = np.array([bool(r.simulation["success"]) for r in simulated])  # type: ignore[index]
        top = max(30.0, float(np.ceil(np.percentile(dtw, 98) / _BIN) * _BIN))
        edges = np.arange(0.0, top + _BIN, _BIN)
        centres, rates, counts = [], [], []
        for lo, hi in itertools.pairwise(edges):
            inside = (dtw >= lo) & (dtw < hi) if hi < edges[-1] else dtw >= lo
            if inside.any():
                centres.append((lo + hi) / 2)
                rates.append(100.0 * float(success[inside].mean()))
                counts.append(int(inside.sum()))
        ax.plot(centres, rates, "o-", color="tab:blue", linewidth=2, label="success rate per bin")
        for x, y, n in zip(centres, rates, counts, strict=True):
            ax.annotate(str(n), (x, y), textcoords="offset points", xytext=(0, 6), fontsize=7,
                        ha="center", color="tab:blue")  # fmt: skip
        rng = np.random.default_rng(0)
        jitter = rng.uniform(-2.5, 2.5, len(dtw))
        ax.scatter(np.minimum(dtw, top), np.where(success, 103, -3) + jitter, s=6, alpha=0.35,
                   c=np.where(success, "tab:green", "tab:red"), linewidths=0)  # fmt: skip
        split = by_threshold(simulated, threshold)
        ax.axvline(threshold, color="grey", linestyle=":", linewidth=1)
        ax.text(
            0.98,
            0.62,
            f"DTW-MT < {threshold:g}: {split['below']['success_rate']:.0f} % succeed "
            f"({int(split['below']['tasks'])} tasks)\n"
            f"DTW-MT ≥ {threshold:g}: {split['above']['success_rate']:.0f} % succeed "
            f"({int(split['above']['tasks'])} tasks)",
            transform=ax.transAxes,
            ha="right",
            fontsize=9,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "lightgrey"},
        )
        ax.set_xlim(0, top)
    models = sorted({r.model for r in simulated})
    ax.set_ylim(-8, 108)
    ax.set_xlabel("DTW-MT of the transfer to the ground truth")
    ax.set_ylabel("simulated success (%)")
    ax.set_title(
        f"Simulated success against DTW-MT ({len(simulated)} test transfers, {len(models)} models)",
        fontsize=10,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def simulation_summary(records: list[TaskRecord]) -> dict[str, Any]:
    """Counts of outcomes per model: successes and each failure reason."""
    out: dict[str, dict[str, int]] = {}
    for r in records:
        if r.simulation is None:
            continue
        counts = out.setdefault(r.model, {})
        key = "success" if r.simulation["success"] else str(r.simulation["reason"])
        counts[key] = counts.get(key, 0) + 1
    return dict(out)
