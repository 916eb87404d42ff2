"""Every test task's result of a cross-validation, per model, as ``tasks.json``.

``results.json`` holds the summaries; ``tasks.json`` beside it holds, for each model,
each test task's key, fold, DTW-MT to the ground truth, the predicted trajectory (in
the Robobarista text format, part frame) and, once simulated, the simulation's
outcome. The viewer (``robobarista view --results``) and the simulator read it back::

    {"models": {"ours": [{"task": "obj001/manual_001#0", "manual": "obj001/manual_001",
                          "fold": 1, "dtw": 7.2, "ground_truth": "expert",
                          "trajectory": "\\"open\\"\\n[...]\\n", "simulation": {...}}, ...]}}
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from robobarista_core.errors import DatasetFormatError
from robobarista_core.learning.evaluation import EvaluationResult
from robobarista_core.trajectory import Trajectory
from robobarista_core.trajectory_format import format_trajectory, parse_trajectory

TASKS_FILE = "tasks.json"


@dataclass
class TaskRecord:
    """One model's result on one test task, as ``tasks.json`` stores it."""

    model: str
    task: str
    manual: str
    fold: int
    dtw: float
    ground_truth: str
    trajectory: Trajectory | None
    simulation: dict[str, Any] | None = field(default=None)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "task": self.task,
            "manual": self.manual,
            "fold": self.fold,
            "dtw": self.dtw,
            "ground_truth": self.ground_truth,
            "trajectory": None if self.trajectory is None else format_trajectory(self.trajectory),
        }
        if self.simulation is not None:
            out["simulation"] = self.simulation
        return out


def task_records(result: EvaluationResult) -> list[TaskRecord]:
    """The per-task results of ``result`` (models in order, tasks in fold order)."""
    return [
        TaskRecord(name, t.task, t.manual, t.fold, t.dtw, t.ground_truth, t.prediction)
        for name, tasks in result.tasks.items()
        for t in tasks
    ]


def write_task_results(records: list[TaskRecord], out_dir: str | Path) -> Path:
    """Write ``tasks.json`` into ``out_dir``; returns its path."""
    by_model: dict[str, list[dict[str, Any]]] = {}
    for record in records:
        by_model.setdefault(record.model, []).append(record.to_json())
    path = Path(out_dir) / TASKS_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"models": by_model}) + "\n", encoding="utf-8")
    return path


def read_task_results(directory: str | Path) -> list[TaskRecord]:
    """The records of ``directory/tasks.json`` (written by ``robobarista evaluate``)."""
    path = Path(directory) / TASKS_FILE
    if not path.is_file():
        raise DatasetFormatError(
            path, "no per-task results here: run `robobarista evaluate --out` into this folder"
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        records = []
        for model, entries in data["models"].items():
            for k, e in enumerate(entries):
                text = e.get("trajectory")
                trajectory = (
                    None
                    if text is None
                    else parse_trajectory(text, source=f"{path} models.{model}[{k}]")
                )
                records.append(
                    TaskRecord(
                        str(model),
                        str(e["task"]),
                        str(e["manual"]),
                        int(e["fold"]),
                        float(e["dtw"]),
                        str(e["ground_truth"]),
                        trajectory,
                        e.get("simulation"),
                    )
                )
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as error:
        raise DatasetFormatError(
            path, f"not a tasks.json of `robobarista evaluate`: {error}"
        ) from None
    return records
