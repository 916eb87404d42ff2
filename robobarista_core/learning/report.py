"""Results of a cross-validation as the paper shows them: a table and plots.

:func:`markdown_table` is pure; :func:`write_report` writes ``results.json``,
``results.md`` and the PNG plots into a folder; :func:`read_evaluation` reads a
folder's results back. :func:`draws_table` and :func:`write_draws_report` set
evaluations of several draws of a synthetic generator side by side.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from robobarista_core.errors import DatasetFormatError
from robobarista_core.learning.evaluation import CURVE_THRESHOLDS, EvaluationResult
from robobarista_core.learning.reference import (
    REAL_CROWD_ACCURACY,
    REAL_CROWD_NEAREST_NEIGHBOUR,
    agreement_with_the_others,
    draws_agreement,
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
    that a report can be redrawn without training again. An evaluation written before
    per-task results existed has no tasks.json; it is read without a bootstrap."""
    from robobarista_core.learning.task_results import TASKS_FILE, read_task_results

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
    if not (Path(directory) / TASKS_FILE).is_file():
        return result  # an evaluation from before per-task results: no bootstrap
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


#: What the real crowd data's models reached, for display (ρ is over the nine rows only).
REAL_SHOWN = {**REAL_CROWD_ACCURACY, "nearest-neighbour": REAL_CROWD_NEAREST_NEIGHBOUR}


def _mean_accuracies(draws: Mapping[str, EvaluationResult]) -> dict[str, list[float]]:
    """Each model's mean accuracy per draw (models in order of first appearance; a model
    missing from a draw has nan there)."""
    names: list[str] = []
    for result in draws.values():
        names += [n for n in result.models if n not in names]
    return {
        name: [
            r.models[name].accuracy["mean"] if name in r.models else float("nan")
            for r in draws.values()
        ]
        for name in names
    }


def draws_table(draws: Mapping[str, EvaluationResult]) -> str:
    """Accuracy (%) of every model on each draw (a label per evaluation), the mean and
    spread over draws, and each draw's and the mean's ranking agreement with the real
    crowd data (with the bootstrap interval over test tasks where known); last, how well
    each draw agrees with the others (:func:`~robobarista_core.learning.reference.
    draws_agreement`, the median over the other draws) and the range over every pair:
    what agreement with the real data a draw could reach if that data were one more; and
    each draw's agreement with the mean of the others (:func:`~robobarista_core.learning.
    reference.agreement_with_the_others`), as the real data meets the draws' mean."""
    accuracy = _mean_accuracies(draws)
    labels = list(draws)
    lines = [
        "| model | real crowd data | " + " | ".join(labels) + " | mean ± std over draws |",
        "| --- | ---: |" + " ---: |" * (len(labels) + 1),
    ]
    for name, values in accuracy.items():
        real = REAL_SHOWN.get(name)
        cells = ["–" if np.isnan(v) else f"{v:.1f}" for v in values]
        known = [v for v in values if not np.isnan(v)]
        lines.append(
            f"| `{name}` | {'–' if real is None else f'{real:.1f}'} | "
            + " | ".join(cells)
            + f" | {np.mean(known):.1f} ± {np.std(known):.1f} |"
        )
    complete = {n: float(np.mean(v)) for n, v in accuracy.items() if not np.isnan(v).any()}
    per_draw = [{n: m.accuracy["mean"] for n, m in r.models.items()} for r in draws.values()]
    lines.append(
        "| ρ with the real crowd data | | "
        + " | ".join(_rho_cell(ranking_agreement(a)[0]) for a in per_draw)
        + f" | {ranking_agreement(complete)[0]:.2f} (of the means) |"
    )
    levels = {f"{100 * r.ranking.level:g} %" for r in draws.values() if r.ranking is not None}
    if levels:  # evaluations from before per-task results have no bootstrap
        intervals = [
            "–" if r.ranking is None else f"{r.ranking.low:.2f}–{r.ranking.high:.2f}"
            for r in draws.values()
        ]
        lines.append(
            f"| its {' / '.join(sorted(levels))} over test tasks | | "
            + " | ".join(intervals)
            + " | |"
        )
    between = draws_agreement(per_draw)
    pairs = _known(between[np.triu_indices(len(between), k=1)])
    np.fill_diagonal(between, np.nan)  # a draw's agreement with itself does not count
    medians = [_median(_known(row)) for row in between]
    lines.append(
        "| ρ with the other draws (median) | | "
        + " | ".join(_rho_cell(m) for m in medians)
        + f" | {_rho_range(pairs)} |"
    )
    held_out = agreement_with_the_others(per_draw)
    lines.append(
        "| ρ with the other draws' mean | | "
        + " | ".join(_rho_cell(r) for r in held_out)
        + f" | {_rho_range(_known(np.array(held_out)), 'draw')} |"
    )
    return "\n".join(lines) + "\n"


def _known(values: np.ndarray) -> np.ndarray:
    return values[~np.isnan(values)]


def _median(values: np.ndarray) -> float:
    return float(np.median(values)) if len(values) else np.nan


def _rho_cell(rho: float) -> str:
    return "–" if np.isnan(rho) else f"{rho:.2f}"


def _rho_range(values: np.ndarray, unit: str = "pair") -> str:
    """ "0.39–0.80 over 6 pairs" (blank without any)."""
    if not len(values):
        return ""
    low, high = _rho_cell(float(values.min())), _rho_cell(float(values.max()))
    span = low if low == high else f"{low}–{high}"
    return f"{span} over {len(values)} {unit}{'s' if len(values) > 1 else ''}"


def write_draws_report(draws: Mapping[str, EvaluationResult], out_dir: str | Path) -> list[Path]:
    """``draws.md`` (:func:`draws_table`) and ``draws_accuracy.png`` (each model's accuracy
    on each draw, the mean over draws, and the real crowd data's where known)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "draws.md"]
    written[0].write_text(draws_table(draws), encoding="utf-8")
    accuracy = _mean_accuracies(draws)
    names = list(accuracy)
    fig, ax = plt.subplots(figsize=(max(7.0, 0.7 * len(names) + 2), 4.8), dpi=120)
    markers = "osD^vP*X"
    for k, label in enumerate(draws):
        ax.scatter(
            range(len(names)),
            [accuracy[n][k] for n in names],
            marker=markers[k % len(markers)],
            s=28,
            label=label,
            zorder=3,
        )
    means = [float(np.nanmean(accuracy[n])) for n in names]
    ax.scatter(range(len(names)), means, marker="_", s=500, color="black", label="mean of draws")
    real = [(i, REAL_SHOWN[n]) for i, n in enumerate(names) if n in REAL_SHOWN]
    if real:
        ax.scatter(
            [i for i, _ in real],
            [v for _, v in real],
            marker="x",
            s=40,
            color="crimson",
            label="real crowd data",
        )
    ax.set_xticks(range(len(names)), names, rotation=35, ha="right", fontsize=8)
    ax.set_ylabel("accuracy (%, DTW-MT < 10)")
    ax.set_ylim(0, 100)
    ax.set_title("Accuracy on each draw of the generator")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    written.append(out / "draws_accuracy.png")
    fig.savefig(written[-1])
    plt.close(fig)
    return written
