"""Where the models of an evaluation fail, task by task (``robobarista analyse``).

For every test task of an evaluation written by ``robobarista evaluate`` (its
``results.json`` and ``tasks.json``), this recomputes from the evaluated dataset and
the fold split (the fold's training objects only, as the evaluation did):

- the **nearest instruction**: the largest cosine of the task's bag of words (the
  vocabulary fitted on the training tasks' instructions, as the models fit it) to a
  training task's, and whether a training task has the identical bag;
- the **oracle**: the least DTW-MT from any training task's crowd consensus to the
  task's ground truth, what the best transfer of a training consensus reaches;
- the DTW-MT of the **nearest-language task's consensus** to the ground truth (is the
  language near-duplicate right?);
- the **crowd spread**: the median DTW-MT of the task's demonstrations to its
  consensus, their number, and whether the consensus is an exact copy of a
  demonstration of another task;
- per model, whether it is accurate (DTW-MT below the threshold).

:func:`analyse` is pure; :func:`analysis_markdown` makes the report of buckets, the
oracle, pairwise wins and the tasks no model gets right; :func:`analyse_folder` reads
an evaluation folder and its dataset and writes ``analysis.md`` and ``analysis.png``.
"""

from __future__ import annotations

import itertools
import math
import shutil
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from robobarista_core.config import DTWConfig, InterpolationConfig
from robobarista_core.dataset.model import Dataset, Task
from robobarista_core.dtw import consensus_index, dtw_mt_cross, dtw_mt_matrix, pack
from robobarista_core.errors import ConfigError, DatasetFormatError, RobobaristaError
from robobarista_core.learning.evaluation import assign_folds
from robobarista_core.learning.features import FeatureConfig, Vocabulary, l2_rows
from robobarista_core.learning.task_results import TaskRecord
from robobarista_core.trajectory import Trajectory

FloatArray = NDArray[np.float64]

#: Upper edges of the nearest-instruction cosine buckets (the last bucket is open).
COSINE_EDGES = (0.6, 0.8, 0.95)
#: A training task's bag of words counts as identical to the test task's at this cosine.
IDENTICAL_COSINE = 0.999
#: Upper edges of the crowd-spread buckets, as fractions of the accuracy threshold.
SPREAD_FRACTIONS = (0.5, 1.0, 2.0)
#: Largest coordinate difference at which two trajectories are the same demonstration.
COPY_TOLERANCE = 1e-6
#: How many of the nearest training tasks by language the shortlist oracle looks at.
SHORTLIST = 5
#: Training tasks within this of the largest cosine tie with the nearest one.
TIE_COSINE = 1e-9
#: The spread bucket of a task with a single demonstration (no spread to measure).
SINGLE = "1 demonstration"
ANALYSIS_MD = "analysis.md"
ANALYSIS_PNG = "analysis.png"


@dataclass(frozen=True)
class TaskAnalysis:
    """One test task: see the module docstring. ``spread`` is NaN with one demonstration;
    ``nearest_ties``: the training tasks as near by language as the nearest (itself
    included; the first of them is the nearest); ``shortlist_dtw``: the least DTW-MT
    of the consensuses of the :data:`SHORTLIST` nearest by language;
    ``copied_from_training``: a training task holds an exact copy of the consensus (the
    ground truth is then in the training pool as it is); ``dtw`` and ``accurate`` are
    per model."""

    task: str
    fold: int
    nearest_cosine: float
    nearest_task: str
    nearest_ties: int
    identical_bag: bool
    oracle_dtw: float
    oracle_task: str
    nearest_language_dtw: float
    shortlist_dtw: float
    spread: float
    demonstrations: int
    consensus_copied: bool
    copied_from_training: bool
    dtw: Mapping[str, float]
    accurate: Mapping[str, bool]


@dataclass(frozen=True)
class FailureAnalysis:
    """Every test task's :class:`TaskAnalysis`, the models (in the evaluation's order) and
    the accuracy threshold."""

    models: tuple[str, ...]
    threshold: float
    tasks: tuple[TaskAnalysis, ...]

    def accuracy(self, model: str, tasks: Sequence[TaskAnalysis] | None = None) -> float:
        """Share (%) of ``tasks`` (default: all) that ``model`` gets right (NaN if none)."""
        chosen = self.tasks if tasks is None else tasks
        return _share([t.accurate[model] for t in chosen])


def _share(flags: Sequence[bool]) -> float:
    return 100.0 * float(np.mean(flags)) if len(flags) else math.nan


def cosine_bucket(cosine: float) -> str:
    """The label of the nearest-instruction bucket of ``cosine``."""
    return _bucket(cosine, COSINE_EDGES, "{:g}")


def spread_bucket(spread: float, threshold: float) -> str:
    """The label of the crowd-spread bucket of ``spread`` (DTW-MT)."""
    if math.isnan(spread):
        return SINGLE
    return _bucket(spread, tuple(f * threshold for f in SPREAD_FRACTIONS), "{:g}")


def _bucket(value: float, edges: Sequence[float], fmt: str) -> str:
    labels = _bucket_labels(edges, fmt)
    return labels[int(np.searchsorted(edges, value, side="right"))]


def _bucket_labels(edges: Sequence[float], fmt: str) -> list[str]:
    cut = [fmt.format(e) for e in edges]
    return [f"< {cut[0]}"] + [f"{a}–{b}" for a, b in itertools.pairwise(cut)] + [f"≥ {cut[-1]}"]


def cosine_buckets() -> list[str]:
    return _bucket_labels(COSINE_EDGES, "{:g}")


def spread_buckets(threshold: float) -> list[str]:
    return [*_bucket_labels([f * threshold for f in SPREAD_FRACTIONS], "{:g}"), SINGLE]


def _flat(trajectory: Trajectory) -> FloatArray:
    return np.concatenate(
        [
            trajectory.gripper.astype(np.float64),
            trajectory.translations.ravel(),
            trajectory.rotations.ravel(),
        ]
    )


@dataclass(frozen=True)
class _Crowd:
    """Every task's consensus (index into its crowd set), spread, and the other tasks
    that hold an exact copy of its consensus among their demonstrations."""

    consensus: dict[str, int]
    spread: dict[str, float]
    copies: dict[str, frozenset[str]]


def _crowd(tasks: Sequence[Task], config: DTWConfig, progress: bool) -> _Crowd:
    """The :class:`_Crowd` of ``tasks`` (those with crowd demonstrations)."""
    consensus: dict[str, int] = {}
    spread: dict[str, float] = {}
    for task in tqdm(tasks, desc="consensus", unit="task", file=sys.stderr, disable=not progress):
        if not task.crowd:
            continue
        key = str(task.key)
        within = dtw_mt_matrix([d.trajectory for d in task.crowd], config)
        k = consensus_index(within)
        consensus[key] = k
        others = np.delete(within[k], k)
        spread[key] = float(np.median(others)) if len(others) else math.nan
    # Exact copies: each task's consensus against every demonstration of the other tasks
    # of the same length.
    by_length: dict[int, list[tuple[str, FloatArray]]] = {}
    for task in tasks:
        for demo in task.crowd:
            by_length.setdefault(len(demo.trajectory.gripper), []).append(
                (str(task.key), _flat(demo.trajectory))
            )
    stacked = {
        n: (np.array([k for k, _ in rows]), np.stack([v for _, v in rows]))
        for n, rows in by_length.items()
    }
    copies: dict[str, frozenset[str]] = {}
    for task in tasks:
        key = str(task.key)
        if key not in consensus:
            continue
        mine = task.crowd[consensus[key]].trajectory
        owners, values = stacked[len(mine.gripper)]
        same = np.max(np.abs(values - _flat(mine)), axis=1) <= COPY_TOLERANCE
        copies[key] = frozenset(str(o) for o in owners[same & (owners != key)])
    return _Crowd(consensus, spread, copies)


def _ground_truth(task: Task, kind: str, crowd: _Crowd) -> Trajectory:
    if kind == "expert":
        if not task.expert:
            raise RobobaristaError(f"{task.key}: tested against an expert demonstration it lacks")
        return task.expert[0].trajectory
    key = str(task.key)
    if key not in crowd.consensus:
        raise RobobaristaError(f"{key}: tested against a crowd consensus but has no crowd set")
    return task.crowd[crowd.consensus[key]].trajectory


def analyse(
    dataset: Dataset,
    records: Sequence[TaskRecord],
    *,
    dtw_config: DTWConfig,
    n_folds: int,
    min_word_count: int = 1,
    progress: bool = False,
) -> FailureAnalysis:
    """The :class:`FailureAnalysis` of ``records`` (``tasks.json``) of an evaluation of
    ``dataset`` in ``n_folds`` folds by object, scored with ``dtw_config``; each fold's
    vocabulary keeps the training words seen ``min_word_count`` times or more.

    The folds are those the evaluation used (:func:`assign_folds`); each record's fold
    must hold its task's object. Training tasks of a fold are the tasks with crowd
    demonstrations of the other folds' objects, as the models train on; each record's
    ``ground_truth`` says which ground truth it was scored against.
    """
    models = tuple(dict.fromkeys(r.model for r in records))
    if not models:
        raise RobobaristaError("the evaluation has no per-task results")
    folds = assign_folds(dataset, n_folds)
    tasks = {str(t.key): t for t in dataset.tasks()}
    by_task: dict[str, dict[str, TaskRecord]] = {}
    for record in records:
        task = tasks.get(record.task)
        if task is None:
            raise RobobaristaError(f"task {record.task} of the evaluation is not in the dataset")
        if folds[task.key.object_id] != record.fold:
            raise RobobaristaError(
                f"task {record.task} was tested in fold {record.fold} but the dataset puts "
                f"{task.key.object_id} in fold {folds[task.key.object_id]}"
            )
        by_task.setdefault(record.task, {})[record.model] = record
    missing = [(k, m) for k, rs in by_task.items() for m in models if m not in rs]
    if missing:
        raise RobobaristaError(f"model {missing[0][1]} has no result for task {missing[0][0]}")
    crowd = _crowd(list(tasks.values()), dtw_config, progress)
    threshold = dtw_config.accuracy_threshold
    out: list[TaskAnalysis] = []
    tested_folds = sorted({r.fold for r in records})
    for fold in tqdm(
        tested_folds, desc="folds", unit="fold", file=sys.stderr, disable=not progress
    ):
        train = [t for t in tasks.values() if folds[t.key.object_id] != fold and t.crowd]
        test = [k for k, rs in by_task.items() if next(iter(rs.values())).fold == fold]
        if not train:
            raise RobobaristaError(f"fold {fold} has no training task with crowd demonstrations")
        vocabulary = Vocabulary.fit((t.instruction for t in train), min_word_count)
        bags = l2_rows(np.stack([vocabulary.encode(t.instruction) for t in train]))
        queries = l2_rows(np.stack([vocabulary.encode(tasks[k].instruction) for k in test]))
        cosines = queries @ bags.T  # (test, train)
        truths = [_ground_truth(tasks[k], by_task[k][models[0]].ground_truth, crowd) for k in test]
        consensuses = [t.crowd[crowd.consensus[str(t.key)]].trajectory for t in train]
        distances = dtw_mt_cross(
            pack(truths, dtw_config), pack(consensuses, dtw_config), dtw_config
        )
        for row, key in enumerate(test):
            nearest = int(np.argmax(cosines[row]))
            shortlist = np.argsort(-cosines[row], kind="stable")[:SHORTLIST]
            best = int(np.argmin(distances[row]))
            results = by_task[key]
            out.append(
                TaskAnalysis(
                    task=key,
                    fold=fold,
                    nearest_cosine=float(cosines[row, nearest]),
                    nearest_task=str(train[nearest].key),
                    nearest_ties=int(np.sum(cosines[row] >= cosines[row, nearest] - TIE_COSINE)),
                    identical_bag=bool(cosines[row, nearest] >= IDENTICAL_COSINE),
                    oracle_dtw=float(distances[row, best]),
                    oracle_task=str(train[best].key),
                    nearest_language_dtw=float(distances[row, nearest]),
                    shortlist_dtw=float(distances[row, shortlist].min()),
                    spread=crowd.spread.get(key, math.nan),
                    demonstrations=len(tasks[key].crowd),
                    consensus_copied=bool(crowd.copies.get(key)),
                    copied_from_training=any(
                        folds[tasks[owner].key.object_id] != fold
                        for owner in crowd.copies.get(key, ())
                    ),
                    dtw={m: results[m].dtw for m in models},
                    accurate={m: results[m].dtw < threshold for m in models},
                )
            )
    return FailureAnalysis(models, threshold, tuple(out))


# -- the report -----------------------------------------------------------------------


def _pct(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:.1f}"


def bucket_table(
    analysis: FailureAnalysis, label_of: Callable[[TaskAnalysis], str], labels: Sequence[str]
) -> list[dict[str, Any]]:
    """Per bucket: its label, size, each model's accuracy (%), the accuracy of copying
    the nearest-language task's consensus and the share the oracle reaches (%)."""
    rows = []
    for label in labels:
        members = [t for t in analysis.tasks if label_of(t) == label]
        rows.append(
            {
                "bucket": label,
                "tasks": len(members),
                "models": {m: analysis.accuracy(m, members) for m in analysis.models},
                "nearest_language": _share(
                    [t.nearest_language_dtw < analysis.threshold for t in members]
                ),
                "shortlist": _share([t.shortlist_dtw < analysis.threshold for t in members]),
                "oracle": _share([t.oracle_dtw < analysis.threshold for t in members]),
            }
        )
    return rows


def _bucket_markdown(title: str, rows: list[dict[str, Any]], models: Sequence[str]) -> list[str]:
    lines = [
        f"| {title} | tasks | "
        + " | ".join(f"`{m}`" for m in models)
        + f" | copy nearest-language consensus | best of {SHORTLIST} nearest-language | oracle |",
        "| --- | ---: |" + " ---: |" * (len(models) + 3),
    ]
    for row in rows:
        shares = [row["models"][m] for m in models]
        shares += [row["nearest_language"], row["shortlist"], row["oracle"]]
        lines.append(
            f"| {row['bucket']} | {row['tasks']} | " + " | ".join(map(_pct, shares)) + " |"
        )
    return lines


def pairwise_wins(analysis: FailureAnalysis) -> dict[tuple[str, str], int]:
    """(a, b) → the number of tasks ``a`` gets right and ``b`` wrong, for a ≠ b."""
    return {
        (a, b): sum(t.accurate[a] and not t.accurate[b] for t in analysis.tasks)
        for a, b in itertools.permutations(analysis.models, 2)
    }


def _in_bucket(
    label_of: Callable[[TaskAnalysis], str], label: str
) -> Callable[[TaskAnalysis], bool]:
    return lambda t: label_of(t) == label


def _shares_line(analysis: FailureAnalysis, tasks: Sequence[TaskAnalysis]) -> list[str]:
    """What ``tasks`` have in common, beside all tasks: bucket shares and flags."""
    everyone = analysis.tasks
    threshold = analysis.threshold

    def row(name: str, flag: Callable[[TaskAnalysis], bool]) -> str:
        return (
            f"| {name} | {_pct(_share([flag(t) for t in tasks]))} | "
            f"{_pct(_share([flag(t) for t in everyone]))} |"
        )

    lines = ["| share (%) of tasks that … | no model right | all tasks |", "| --- | ---: | ---: |"]

    def cosine_of(t: TaskAnalysis) -> str:
        return cosine_bucket(t.nearest_cosine)

    def spread_of(t: TaskAnalysis) -> str:
        return spread_bucket(t.spread, threshold)

    for label in cosine_buckets():
        lines.append(row(f"nearest-instruction cosine {label}", _in_bucket(cosine_of, label)))
    for label in spread_buckets(threshold):
        lines.append(row(f"crowd spread {label}", _in_bucket(spread_of, label)))
    lines += [row(name, flag) for name, flag in task_flags(threshold)]
    return lines


def task_flags(threshold: float) -> list[tuple[str, Callable[[TaskAnalysis], bool]]]:
    """The yes/no properties of a task that the report sets models' accuracy against."""
    return [
        ("have a training task of identical words", lambda t: t.identical_bag),
        ("have several nearest training tasks by language (a tie)", lambda t: t.nearest_ties > 1),
        (f"the oracle reaches (< {threshold:g})", lambda t: t.oracle_dtw < threshold),
        (
            f"the best of the {SHORTLIST} nearest by language reaches",
            lambda t: t.shortlist_dtw < threshold,
        ),
        (
            "copying the nearest-language consensus gets right",
            lambda t: t.nearest_language_dtw < threshold,
        ),
        ("have a consensus copied from another task", lambda t: t.consensus_copied),
        ("… from a training task", lambda t: t.copied_from_training),
    ]


def _flag_accuracy_lines(analysis: FailureAnalysis) -> list[str]:
    """Each model's accuracy where each of :func:`task_flags` holds and where it does not."""
    models = analysis.models
    lines = [
        "| tasks that … | tasks (yes / no) | "
        + " | ".join(f"`{m}` yes / no" for m in models)
        + " |",
        "| --- | ---: |" + " ---: |" * len(models),
    ]
    for name, flag in task_flags(analysis.threshold):
        yes = [t for t in analysis.tasks if flag(t)]
        no = [t for t in analysis.tasks if not flag(t)]
        cells = [
            f"{_pct(analysis.accuracy(m, yes))} / {_pct(analysis.accuracy(m, no))}" for m in models
        ]
        lines.append(f"| {name} | {len(yes)} / {len(no)} | " + " | ".join(cells) + " |")
    return lines


def analysis_markdown(analysis: FailureAnalysis, *, ensemble_members: Sequence[str] = ()) -> str:
    """The report: accuracy by bucket of nearest-instruction cosine and of crowd spread,
    the oracle, pairwise wins (and the ensemble's over its members), the tasks no model
    gets right. ``ensemble_members``: the members of a model named ``ensemble``."""
    models, tasks, threshold = analysis.models, analysis.tasks, analysis.threshold
    n = len(tasks)
    reached = [t for t in tasks if t.oracle_dtw < threshold]

    def rate(flag: Callable[[TaskAnalysis], bool]) -> str:
        return _pct(_share([flag(t) for t in tasks]))

    def language_right(t: TaskAnalysis) -> bool:
        return t.nearest_language_dtw < threshold

    lines = [
        "# Where the models fail, task by task",
        "",
        f"{n} test tasks, {len(models)} models; accurate: DTW-MT < {threshold:g} to the ground "
        "truth. Accuracy here is pooled over every test task (results.json's is the mean over "
        "folds). Nearest instruction: the largest cosine of the bag of words (vocabulary of the "
        "fold's training instructions) to a training task's. Oracle: the least DTW-MT of any "
        "training task's consensus to the ground truth.",
        "",
        "| | share (%) |",
        "| --- | ---: |",
        *(f"| `{m}` accurate | {_pct(analysis.accuracy(m))} |" for m in models),
        f"| copy the nearest-language task's consensus, accurate | {rate(language_right)} |",
        f"| best consensus of the {SHORTLIST} nearest by language, accurate | "
        f"{rate(lambda t: t.shortlist_dtw < threshold)} |",
        f"| oracle below the threshold | {rate(lambda t: t.oracle_dtw < threshold)} |",
        f"| a training task has identical words (cos ≥ {IDENTICAL_COSINE:g}) | "
        f"{rate(lambda t: t.identical_bag)} |",
        f"| several training tasks tie as the nearest by language | "
        f"{rate(lambda t: t.nearest_ties > 1)} |",
        f"| consensus is an exact copy of another task's demonstration | "
        f"{rate(lambda t: t.consensus_copied)} |",
        f"| … of a training task's demonstration | {rate(lambda t: t.copied_from_training)} |",
        f"| median oracle DTW-MT | {float(np.median([t.oracle_dtw for t in tasks])):.2f} |",
        f"| median crowd spread (DTW-MT to the own consensus) | "
        f"{float(np.nanmedian([t.spread for t in tasks] or [math.nan])):.2f} |",
        "",
        "## Accuracy (%) by nearest-instruction cosine",
        "",
        *_bucket_markdown(
            "cosine",
            bucket_table(analysis, lambda t: cosine_bucket(t.nearest_cosine), cosine_buckets()),
            models,
        ),
        "",
        "## Accuracy (%) by crowd spread",
        "",
        "The median DTW-MT of the task's own demonstrations to its consensus.",
        "",
        *_bucket_markdown(
            "spread",
            bucket_table(
                analysis, lambda t: spread_bucket(t.spread, threshold), spread_buckets(threshold)
            ),
            models,
        ),
        "",
        "## The oracle",
        "",
        f"The best training consensus is below {threshold:g} for {len(reached)} of {n} tasks "
        f"({_pct(_share([t.oracle_dtw < threshold for t in tasks]))} %).",
        "",
        "## Accuracy (%) where a property holds and where it does not",
        "",
        *_flag_accuracy_lines(analysis),
        "",
        "## Pairwise wins",
        "",
        "Tasks the row model gets right and the column model wrong.",
        "",
        "| right \\ wrong | " + " | ".join(f"`{m}`" for m in models) + " |",
        "| --- |" + " ---: |" * len(models),
    ]
    wins = pairwise_wins(analysis)
    for a in models:
        lines.append(
            f"| `{a}` | " + " | ".join("–" if a == b else str(wins[a, b]) for b in models) + " |"
        )
    best = max(models, key=lambda m: (analysis.accuracy(m), -models.index(m)))
    if len(models) > 1:
        lines += ["", f"Against the most accurate model, `{best}` (won / lost):", ""]
        lines += [f"- `{m}`: {wins[m, best]} / {wins[best, m]}" for m in models if m != best]
    members = [m for m in ensemble_members if m in models]
    if "ensemble" in models and members:
        over_all = [
            t.task
            for t in tasks
            if t.accurate["ensemble"] and not any(t.accurate[m] for m in members)
        ]
        lines += ["", "The ensemble against its members (won / lost):", ""]
        lines += [f"- `{m}`: {wins['ensemble', m]} / {wins[m, 'ensemble']}" for m in members]
        lines.append(f"- every member wrong, the ensemble right: {len(over_all)} tasks")
    lost = [t for t in tasks if not any(t.accurate.values())]
    lines += [
        "",
        "## Tasks no model gets right",
        "",
        f"{len(lost)} of {n} tasks ({_pct(100.0 * len(lost) / n if n else math.nan)} %).",
        "",
        *_shares_line(analysis, lost),
        "",
    ]
    return "\n".join(lines)


def plot_analysis(analysis: FailureAnalysis, path: Path) -> None:
    """Accuracy against the nearest-instruction cosine bucket, a line per model, with the
    copy of the nearest-language consensus, the shortlist and the oracle dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = cosine_buckets()
    rows = bucket_table(analysis, lambda t: cosine_bucket(t.nearest_cosine), labels)
    xs = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    for m in analysis.models:
        ax.plot(xs, [r["models"][m] for r in rows], marker="o", label=m)
    references = (
        ("nearest_language", "k--", "x", "copy nearest-language consensus"),
        ("shortlist", "k-.", "+", f"best of {SHORTLIST} nearest-language consensuses"),
        ("oracle", "k:", "s", "oracle (best training consensus)"),
    )
    for key, style, marker, label in references:
        ax.plot(xs, [r[key] for r in rows], style, marker=marker, alpha=0.6, label=label)
    ax.set_xticks(xs, [f"{r['bucket']}\n({r['tasks']} tasks)" for r in rows])
    ax.set_xlabel("nearest-instruction cosine (bag of words, to the training tasks)")
    ax.set_ylabel(f"accuracy (%, DTW-MT < {analysis.threshold:g})")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Accuracy by how near the nearest training instruction is")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# -- files ------------------------------------------------------------------------------


def _dtw_config(params: Mapping[str, Any], source: Path) -> DTWConfig:
    """The DTW-MT settings an evaluation scored with (``params.dtw`` of results.json)."""
    settings = params.get("dtw")
    if settings is None:
        return DTWConfig(accuracy_threshold=float(params.get("accuracy_threshold", 10.0)))
    try:
        values = dict(settings)
        values["interpolation"] = InterpolationConfig(**values.get("interpolation", {}))
        return DTWConfig(**values)
    except (TypeError, ValueError, ConfigError) as error:
        raise DatasetFormatError(
            source, f"params.dtw is not a DTW-MT configuration: {error}"
        ) from None


def _min_word_count(params: Mapping[str, Any]) -> int:
    """The vocabulary's least word count of the first evaluated model that says it."""
    for config in params.get("models", {}).values():
        for options in (config.get("grid") or [config]) if isinstance(config, dict) else ():
            features = options.get("features") if isinstance(options, dict) else None
            if isinstance(features, dict) and "min_word_count" in features:
                return int(features["min_word_count"])
    return FeatureConfig().min_word_count


def _ensemble_members(params: Mapping[str, Any]) -> list[str]:
    """The members of the evaluation's ``ensemble`` (its configuration, or its grid's first)."""
    config = params.get("models", {}).get("ensemble")
    if isinstance(config, dict) and isinstance(config.get("grid"), list) and config["grid"]:
        config = config["grid"][0]
    members = config.get("members") if isinstance(config, dict) else None
    return [str(m) for m in members or ()]


def analyse_folder(
    evaluation_dir: str | Path, dataset_dir: str | Path, *, progress: bool = False
) -> tuple[str, list[Path]]:
    """Analyse the evaluation in ``evaluation_dir`` of the dataset in ``dataset_dir``:
    writes ``analysis.md`` and ``analysis.png`` there (whole or not at all) and returns
    the markdown and the paths written."""
    from robobarista_core.dataset import read_dataset
    from robobarista_core.learning.report import read_evaluation
    from robobarista_core.learning.task_results import read_task_results

    folder = Path(evaluation_dir)
    result = read_evaluation(folder)
    records = [r for r in read_task_results(folder) if r.model in result.models]
    params = result.params
    config = _dtw_config(params, folder / "results.json")
    n_folds = len(params.get("folds", {})) or 5
    dataset = read_dataset(dataset_dir)
    try:
        analysis = analyse(
            dataset,
            records,
            dtw_config=config,
            n_folds=n_folds,
            min_word_count=_min_word_count(params),
            progress=progress,
        )
    except RobobaristaError as error:
        raise RobobaristaError(
            f"{folder} does not match the dataset {dataset_dir}: {error}"
        ) from None
    text = analysis_markdown(analysis, ensemble_members=_ensemble_members(params))
    staging = folder / ".analysis.partial"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    try:
        (staging / ANALYSIS_MD).write_text(text, encoding="utf-8")
        plot_analysis(analysis, staging / ANALYSIS_PNG)
        written = []
        for name in (ANALYSIS_MD, ANALYSIS_PNG):
            (staging / name).replace(folder / name)
            written.append(folder / name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return text, written
