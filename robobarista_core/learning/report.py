"""Results of a cross-validation as the paper shows them: a table and plots.

:func:`markdown_table` is pure; :func:`write_report` writes ``results.json``,
``results.md`` and the PNG plots into a folder; :func:`read_evaluation` reads a
folder's results back.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from robobarista_core.errors import DatasetFormatError
from robobarista_core.learning.evaluation import CURVE_THRESHOLDS, EvaluationResult
from robobarista_core.learning.reference import (
    REAL_CROWD_ACCURACY,
    ranking_agreement,
    ranking_bootstrap,
)
from robobarista_core.learning.registry import model_class

GROUND_TRUTH_WORDS = {
    "expert": "the expert demonstration of each test instruction",
    "consensus": "the crowd consensus τ* of each test instruction (no expert demonstrations)",
    "mixed": "the expert demonstration where one exists, else the crowd consensus τ*",
}


def _cell(stats: dict[str, float]) -> str:
    return f"{stats['mean']:.1f} (±{stats['std']:.1f})"


def _title(name: str) -> str:
    try:
        return f"{model_class(name).title} (`{name}`)"
    except Exception:  # an unregistered name in an old results file
        return f"`{name}`"


def _handles_noise(name: str) -> bool:
    """False for the ablation that trusts every crowd trajectory (its thresholds are unused)."""
    try:
        return bool(getattr(model_class(name), "noise_handling", True))
    except Exception:  # an unregistered name in an old results file
        return True


def markdown_table(result: EvaluationResult | dict[str, Any]) -> str:
    """The paper's results table: per-manual and per-instruction DTW-MT, accuracy (%)."""
    data = result.to_json() if isinstance(result, EvaluationResult) else result
    threshold = data["params"].get("accuracy_threshold", 10.0)
    simulated = any(s.get("success_rate") for s in data["models"].values())
    lines = [
        "| Model | per manual DTW-MT | per instruction DTW-MT | Accuracy (%) |"
        + (" Simulated success (%) |" if simulated else ""),
        "| --- | ---: | ---: | ---: |" + (" ---: |" if simulated else ""),
    ]
    for name, summary in data["models"].items():
        success = summary.get("success_rate")
        lines.append(
            f"| {_title(name)} | {_cell(summary['per_manual_dtw'])} | "
            f"{_cell(summary['per_instruction_dtw'])} | {_cell(summary['accuracy'])} |"
            + ((f" {_cell(success)} |" if success else " – |") if simulated else "")
        )
    folds = data["params"].get("folds", {})
    notes = [
        "",
        f"Mean (± std) over {len(folds)} folds by object. Ground truth: "
        f"{GROUND_TRUTH_WORDS.get(data['ground_truth'], data['ground_truth'])}. "
        f"Accuracy: DTW-MT < {threshold:g}.",
    ]
    thresholds = [
        f"`{name}` positives < {cfg['noise']['positive_below']:g}, "
        f"negatives > {cfg['noise']['negative_above']:g}"
        for name, cfg in data["params"].get("models", {}).items()
        if isinstance(cfg, dict) and isinstance(cfg.get("noise"), dict) and _handles_noise(name)
    ]
    if thresholds:
        notes.append(
            "Noise handling (DTW-MT to the training task's crowd consensus): "
            + "; ".join(thresholds)
            + "."
        )
    rho, names = ranking_agreement(_accuracies(data))
    if len(names) >= 3:
        spread = data.get("ranking_agreement")
        notes.append(
            f"Ranking agreement with the real crowd data (Spearman over {len(names)} models "
            f"evaluated there): ρ = {rho:.2f}"
            + (
                f"; over {spread['resamples']} resamples of the test tasks (paired, by fold) "
                f"its central {100 * spread['level']:g} % lie in {spread['low']:.2f}–"
                f"{spread['high']:.2f}, and {100 * spread['reaching_target']:.0f} % reach "
                f"ρ ≥ {spread['target']:g}."
                if spread
                else "."
            )
        )
    sim = data["params"].get("simulation")
    if simulated and isinstance(sim, dict):
        notes.append(
            "Simulated success: in MuJoCo, the part's joint ends at least "
            f"{100 * sim['success_fraction']:g} % of the way the instruction asks, without the "
            "gripper driven into the appliance (`robobarista_core.sim`)."
        )
    for name, reason in data.get("skipped", {}).items():
        notes.append(f"Skipped `{name}`: {reason}")
    return "\n".join(lines + notes) + "\n"


def _accuracies(data: dict[str, Any]) -> dict[str, float]:
    return {name: float(m["accuracy"]["mean"]) for name, m in data["models"].items()}


def read_evaluation(directory: str | Path) -> EvaluationResult:
    """The evaluation that ``robobarista evaluate --out directory`` wrote (results.json),
    its ranking bootstrap recomputed from the per-task results (tasks.json beside it), so
    that a report can be redrawn without training again."""
    from robobarista_core.learning.task_results import read_task_results

    path = Path(directory) / "results.json"
    if not path.is_file():
        raise DatasetFormatError(
            path, "no results here: run `robobarista evaluate --out` into this folder"
        )
    try:
        result = EvaluationResult.from_json(json.loads(path.read_text(encoding="utf-8")))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
        raise DatasetFormatError(
            path, f"not a results.json of `robobarista evaluate`: {error!r}"
        ) from None
    by_model: dict[str, list[tuple[int, str, float]]] = {}
    for record in read_task_results(directory):
        by_model.setdefault(record.model, []).append((record.fold, record.task, record.dtw))
    threshold = float(result.params.get("accuracy_threshold", 10.0))
    result.ranking = ranking_bootstrap(
        {name: rows for name, rows in by_model.items() if name in result.models}, threshold
    )
    return result


def write_report(result: EvaluationResult, out_dir: str | Path) -> list[Path]:
    """Write results.json, results.md, accuracy_curves.png, fold_accuracy.png and, where
    three or more of the models were evaluated on real crowd data, ranking_agreement.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "results.json", out / "results.md"]
    written[0].write_text(json.dumps(result.to_json(), indent=1) + "\n", encoding="utf-8")
    written[1].write_text(markdown_table(result), encoding="utf-8")
    if not result.models:
        return written

    palette = [plt.get_cmap("tab20")(k) for k in range(20)]
    colour = {name: palette[(2 * k) % 20 + (2 * k) // 20] for k, name in enumerate(result.models)}
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    for name, summary in result.models.items():
        ax.plot(
            CURVE_THRESHOLDS,
            summary.accuracy_curve,
            label=name,
            color=colour[name],
            linewidth=2.6 if name == "ours" else 1.4,
        )
    threshold = result.params.get("accuracy_threshold", 10.0)
    ax.axvline(threshold, color="grey", linestyle=":", linewidth=1)
    ax.set_xlabel("DTW-MT threshold")
    ax.set_ylabel("accuracy (% of test instructions below threshold)")
    ax.set_title("Accuracy against DTW-MT threshold")
    ax.set_xlim(0, max(CURVE_THRESHOLDS))
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    written.append(out / "accuracy_curves.png")
    fig.savefig(written[-1])
    plt.close(fig)

    names = list(result.models)
    fold_ids = [f["fold"] for f in result.models[names[0]].folds]
    width = 0.8 / max(len(names), 1)
    fig, ax = plt.subplots(figsize=(max(7, 1.2 * len(fold_ids) + 2), 4.5), dpi=120)
    for k, name in enumerate(names):
        values = {f["fold"]: f["accuracy"] for f in result.models[name].folds}
        xs = [i + (k - (len(names) - 1) / 2) * width for i in range(len(fold_ids))]
        ax.bar(
            xs, [values.get(f, 0.0) for f in fold_ids], width=width, label=name, color=colour[name]
        )
    ax.set_xticks(range(len(fold_ids)), [f"fold {f}" for f in fold_ids])
    ax.set_ylabel(f"accuracy (%, DTW-MT < {threshold:g})")
    ax.set_title("Accuracy per fold")
    ax.set_ylim(0, 100)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, ncols=2)
    fig.tight_layout()
    written.append(out / "fold_accuracy.png")
    fig.savefig(written[-1])
    plt.close(fig)

    accuracy = _accuracies(result.to_json())
    rho, shared = ranking_agreement(accuracy)
    if len(shared) >= 3:
        fig, ax = plt.subplots(figsize=(6.5, 5.5), dpi=120)
        spread = result.ranking
        placed: list[tuple[float, float]] = []
        for name in sorted(shared, key=lambda n: accuracy[n]):
            x, y = REAL_CROWD_ACCURACY[name], accuracy[name]
            if spread is not None and name in spread.accuracy:
                low, high = spread.accuracy[name]
                ax.errorbar(
                    [x], [y], yerr=[[y - low], [high - y]], color=colour[name], capsize=3, lw=1
                )
            ax.scatter([x], [y], color=colour[name], s=40, zorder=3)
            label_y = _free_label_height(x, y, placed)
            placed.append((x, label_y))
            ax.annotate(
                name,
                (x, y),
                xytext=(x + 4.0, label_y),
                textcoords="data",
                fontsize=8,
                va="center",
                arrowprops={"arrowstyle": "-", "color": "grey", "lw": 0.5},
            )
        ax.plot([0, 100], [0, 100], color="grey", linestyle=":", linewidth=1)
        ax.set_xlim(0, 100)
        ax.set_ylim(0, 100)
        ax.set_xlabel("accuracy on real crowd data (%, issue 13)")
        ax.set_ylabel("accuracy on this dataset (%)")
        title = f"Ranking agreement: Spearman ρ = {rho:.2f} over {len(shared)} models"
        if spread is not None:
            title += (
                f"\n{100 * spread.level:g} % of task resamples: ρ in "
                f"{spread.low:.2f}–{spread.high:.2f} (bars: accuracy)"
            )
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        written.append(out / "ranking_agreement.png")
        fig.savefig(written[-1])
        plt.close(fig)
    return written


def _free_label_height(x: float, y: float, placed: list[tuple[float, float]]) -> float:
    """The height for a label at ``(x, y)`` clear of the labels ``placed`` near ``x``
    (labels of close models would otherwise print over each other)."""
    height = y
    for other_x, other_y in sorted(placed, key=lambda p: p[1]):
        if abs(other_x - x) < 25.0 and abs(other_y - height) < 3.2:
            height = other_y + 3.2
    return height
