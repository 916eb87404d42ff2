"""Paper-faithful evaluation: 5-fold cross-validation by object.

For every test (part, instruction), the model's trajectory is compared with the
ground truth by DTW-MT: the expert demonstration where one exists, else the
crowd consensus τ* of the test task's own demonstrations (which the model never
sees). Metrics per fold: mean per-instruction DTW-MT, mean per-manual DTW-MT
(each manual's mean over its instructions), and accuracy, the percentage of
instructions with DTW-MT below the threshold (10); each is then reported as
mean ± std over folds.
"""

from __future__ import annotations

import dataclasses
import json
import math
import multiprocessing
import os
import pickle
import queue
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from tqdm import tqdm

from robobarista_core.config import DTWConfig, GroundTruthChoice
from robobarista_core.dataset.model import Dataset, Task
from robobarista_core.dtw import consensus_index, dtw_mt_matrix, dtw_mt_paired, pack
from robobarista_core.errors import ConfigError, RobobaristaError
from robobarista_core.learning.base import ModelConfig, PoolModel
from robobarista_core.learning.models.ensemble.modeling import EnsembleModel, member_key
from robobarista_core.learning.progress import report
from robobarista_core.learning.reference import RankingBootstrap, ranking_bootstrap
from robobarista_core.learning.registry import MODELS, create, model_class
from robobarista_core.learning.training_data import InsufficientDataError
from robobarista_core.learning.validation import group_folds
from robobarista_core.trajectory import Trajectory

GroundTruthKind = Literal["expert", "consensus"]
#: Thresholds at which accuracy curves are drawn.
CURVE_THRESHOLDS = tuple(float(x) for x in np.arange(0.0, 30.5, 0.5))


@dataclass(frozen=True)
class TaskResult:
    """One test task: its key (``str(TaskKey)``), manual, DTW-MT to the ground truth, and
    the model's predicted trajectory (part frame) and test fold, to simulate or show it."""

    task: str
    manual: str
    dtw: float
    ground_truth: GroundTruthKind
    fold: int = 0
    prediction: Trajectory | None = field(default=None, repr=False, compare=False)


@dataclass
class FoldResult:
    model: str
    fold: int
    tasks: list[TaskResult]
    train_seconds: float
    predict_seconds: float
    #: With a grid of configurations: the one chosen by inner cross-validation (see
    #: :func:`select_config`).
    chosen: dict[str, Any] | None = None

    def per_instruction(self) -> float:
        return float(np.mean([t.dtw for t in self.tasks]))

    def per_manual(self) -> float:
        manuals: dict[str, list[float]] = {}
        for t in self.tasks:
            manuals.setdefault(t.manual, []).append(t.dtw)
        return float(np.mean([np.mean(v) for v in manuals.values()]))

    def accuracy(self, threshold: float) -> float:
        return 100.0 * float(np.mean([t.dtw < threshold for t in self.tasks]))


@dataclass
class ModelSummary:
    per_manual_dtw: dict[str, float]
    per_instruction_dtw: dict[str, float]
    accuracy: dict[str, float]
    folds: list[dict[str, Any]]
    accuracy_curve: list[float]
    train_seconds_per_fold: float
    #: Simulated success (%, mean and std over folds), once ``sim.simulate_results`` ran.
    success_rate: dict[str, float] | None = None


@dataclass
class EvaluationResult:
    ground_truth: str
    params: dict[str, Any]
    models: dict[str, ModelSummary] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    #: Every test task's result per model (not in results.json; see learning.task_results).
    tasks: dict[str, list[TaskResult]] = field(default_factory=dict, repr=False)
    #: The ranking agreement with the real crowd data and its bootstrap over test tasks,
    #: where three or more of the models were evaluated there.
    ranking: RankingBootstrap | None = None

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> EvaluationResult:
        """The inverse of :meth:`to_json` (e.g. to redraw the plots of a results.json)."""
        return cls(
            ground_truth=data["ground_truth"],
            params=data["params"],
            models={name: ModelSummary(**m) for name, m in data["models"].items()},
            skipped=data.get("skipped", {}),
            ranking=(
                RankingBootstrap.from_json(data["ranking_agreement"])
                if data.get("ranking_agreement")
                else None
            ),
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "ground_truth": self.ground_truth,
            "params": self.params,
            "models": {name: asdict(summary) for name, summary in self.models.items()},
            "skipped": self.skipped,
            "ranking_agreement": None if self.ranking is None else self.ranking.to_json(),
        }


def assign_folds(dataset: Dataset, n_folds: int = 5) -> dict[str, int]:
    """Folds by object: those of ``folds.json`` where present, else ``n_folds`` folds (as
    many as there are objects, at most) of balanced numbers of tasks (``GroupKFold``)."""
    if dataset.folds and all(oid in dataset.folds for oid in dataset.objects):
        return dict(dataset.folds)
    # One item per task (at least one per object), grouped by object.
    items = [
        oid
        for oid, obj in dataset.objects.items()
        for _ in range(max(1, sum(len(m.steps) for m in obj.manuals)))
    ]
    folds: dict[str, int] = {}
    for k, (_, test) in enumerate(group_folds(items, min(n_folds, len(dataset.objects)))):
        folds.update({items[i]: k + 1 for i in test})
    return {oid: folds[oid] for oid in dataset.objects}


def ground_truth(
    task: Task, config: DTWConfig, prefer: GroundTruthChoice = "auto"
) -> tuple[Trajectory, GroundTruthKind] | None:
    """The expert demonstration, else the consensus of the task's crowd set, else None
    (``prefer="consensus"``: the consensus even where an expert demonstration exists, as
    on real crowd data without experts; ``"expert"``: experts only)."""
    if task.expert and prefer != "consensus":
        return task.expert[0].trajectory, "expert"
    if prefer == "expert":
        return None
    if task.crowd:
        trajectories = [d.trajectory for d in task.crowd]
        return trajectories[consensus_index(dtw_mt_matrix(trajectories, config))], "consensus"
    return None


@dataclass(frozen=True)
class Contender:
    """A model in an evaluation: ``label`` names it in the results; ``model`` is its
    registry name, ``config`` its configuration (None: the default); ``train`` the data
    it learns from (None: the evaluated dataset itself).

    On each fold a contender is fitted on the objects of its ``train`` outside that fold
    and scored on the evaluated dataset's tasks of the fold, so contenders that learn
    from different data (a serving model and its successor) meet the same test tasks
    and the same ground truth.
    """

    label: str
    model: str
    config: ModelConfig | None = None
    train: Dataset | None = None
    #: Candidate configurations (nested cross-validation): on each fold, the one that
    #: :func:`select_config` chooses on the fold's training objects is fitted (``config``
    #: is then unused).
    grid: tuple[ModelConfig, ...] = ()

    def candidates(self) -> tuple[ModelConfig, ...]:
        """The configurations to choose from: the grid, else the one configuration."""
        return self.grid or (self.config or model_class(self.model).config_class(),)


def _score_fold(
    dataset: Dataset,
    contenders: Sequence[Contender],
    fold: int,
    config: DTWConfig,
    before_fit: Callable[[str], None] | None = None,
    after_fit: Callable[[str], None] | None = None,
    truth: GroundTruthChoice = "auto",
    checkpoint: Path | None = None,
) -> tuple[list[FoldResult], dict[str, str]]:
    """Fit every contender without ``fold``'s objects and score it on ``fold``.

    Each contender's model trains with ``config`` as its DTW-MT settings (the DTW-MT it
    is scored with). With a ``checkpoint`` folder, each contender's result is kept there
    as it is done and taken from there (not trained again) when the same model,
    configuration, ground truth and split come again: a long evaluation that stops can
    be run again and goes on where it stopped.
    """
    import time

    own_train, test = dataset.split(fold)
    held_out = set(test.objects)
    targets = []
    for task in test.tasks():
        found = ground_truth(task, config, truth)
        if found is not None:
            targets.append((task, found[0], found[1]))
    if not targets:
        raise RobobaristaError(f"fold {fold} has no task with a demonstration to test against")
    packed_truth = pack([t[1] for t in targets], config)
    results: list[FoldResult] = []
    skipped: dict[str, str] = {}
    fitted: dict[str, PoolModel] = {}  # this fold's, for an ensemble of them
    for contender in contenders:
        name = contender.label
        if before_fit:
            before_fit(name)
        data = contender.train
        train = own_train if data is None else data.subset(set(data.objects) - held_out)
        candidates = [dataclasses.replace(c, dtw=config) for c in contender.candidates()]
        kept = _Checkpoint(checkpoint, name, fold, candidates, truth, train) if checkpoint else None
        if kept is not None and (done := kept.read()) is not None:
            results.append(done)
            if after_fit:
                after_fit(name)
            continue
        start = time.perf_counter()
        chosen: dict[str, Any] | None = None
        try:
            if len(candidates) > 1:
                index, scores = select_config(
                    contender.model, candidates, train, config, truth, after_fit=after_fit
                )
                chosen = {
                    "index": index,
                    "inner_accuracy": [score.accuracy for score in scores],
                    "inner_dtw": [score.dtw for score in scores],
                }
            model = create(contender.model, candidates[chosen["index"] if chosen else 0])
            if isinstance(model, EnsembleModel) and data is None:
                model.reuse(fitted)
            model.fit(train)
        except InsufficientDataError as error:
            skipped[name] = str(error)
            if after_fit:
                after_fit(name)
            continue
        trained = time.perf_counter()
        if isinstance(model, PoolModel) and data is None:
            fitted[member_key(model)] = model
        predictions = [model.predict(task.part.points, task.instruction) for task, _, _ in targets]
        predicted = time.perf_counter()
        distances = dtw_mt_paired(pack(predictions, config), packed_truth, config)
        results.append(
            FoldResult(
                model=name,
                fold=fold,
                tasks=[
                    TaskResult(
                        str(task.key),
                        f"{task.key.object_id}/{task.key.manual_id}",
                        float(d),
                        kind,
                        fold,
                        prediction,
                    )
                    for (task, _, kind), d, prediction in zip(
                        targets, distances, predictions, strict=True
                    )
                ],
                train_seconds=trained - start,
                predict_seconds=(predicted - trained) / len(targets),
                chosen=chosen,
            )
        )
        if kept is not None:
            kept.write(results[-1])
        if after_fit:
            after_fit(name)
    return results, skipped


#: Folds by object of a fold's training objects in nested cross-validation.
INNER_FOLDS = 3


@dataclass(frozen=True)
class InnerScore:
    """A candidate configuration's score in nested cross-validation, over the tasks of
    every inner fold: accuracy (share below the threshold) and mean DTW-MT."""

    accuracy: float
    dtw: float


def _inner_folds(training_objects: int, folds: int = INNER_FOLDS) -> int:
    """How many inner folds :func:`select_config` makes of this many training objects
    (0: too few to choose on)."""
    return min(folds, training_objects) if training_objects >= 2 else 0


def select_config(
    model: str,
    candidates: Sequence[ModelConfig],
    train: Dataset,
    config: DTWConfig,
    truth: GroundTruthChoice = "auto",
    folds: int = INNER_FOLDS,
    after_fit: Callable[[str], None] | None = None,
) -> tuple[int, list[InnerScore]]:
    """Nested cross-validation: which of ``candidates`` (configurations of ``model``)
    transfers best within ``train`` alone.

    Each candidate is fitted on ``folds`` folds by object of ``train``'s objects and
    scored on the held-out ones as the outer evaluation scores (``truth``, DTW-MT
    ``config``). The choice is the figure models are judged by: the most accurate
    candidate (share of held-out tasks below ``config.accuracy_threshold``), on a tie
    the least mean DTW-MT, then the first. Returns its index and every candidate's
    :class:`InnerScore`; a candidate that cannot be fitted on some inner fold scores
    accuracy 0 and DTW-MT infinity. ``after_fit("candidate K")`` is called after each
    inner fit, for progress.
    """
    made = _inner_folds(len(train.objects), folds)
    if made == 0:
        raise InsufficientDataError(
            f"nested cross-validation needs at least 2 training objects, got {len(train.objects)}"
        )
    # New folds, not the outer ones that ``train`` keeps from folds.json.
    inner = Dataset(objects=train.objects, folds=assign_folds(Dataset(train.objects), made))
    contenders = [Contender(f"candidate {k}", model, c) for k, c in enumerate(candidates)]
    distances: dict[str, list[float]] = {c.label: [] for c in contenders}
    failed: set[str] = set()
    for fold in inner.fold_ids:
        results, skipped = _score_fold(
            inner, contenders, fold, config, after_fit=after_fit, truth=truth
        )
        failed.update(skipped)
        for result in results:
            distances[result.model].extend(t.dtw for t in result.tasks)
    scores = [
        InnerScore(0.0, math.inf)
        if c.label in failed
        else InnerScore(
            float(np.mean(np.asarray(distances[c.label]) < config.accuracy_threshold)),
            float(np.mean(distances[c.label])),
        )
        for c in contenders
    ]
    if all(math.isinf(score.dtw) for score in scores):
        raise InsufficientDataError(
            f"{model}: no candidate configuration could be fitted on every inner fold"
        )
    best = min(range(len(scores)), key=lambda k: (-scores[k].accuracy, scores[k].dtw, k))
    return best, scores


def evaluate_fold(
    dataset: Dataset,
    model_names: Sequence[str],
    fold: int,
    config: DTWConfig,
    model_configs: Mapping[str, ModelConfig] | None = None,
    on_model_done: Callable[[str], None] | None = None,
    truth: GroundTruthChoice = "auto",
    checkpoint: Path | None = None,
    model_grids: Mapping[str, Sequence[ModelConfig]] | None = None,
) -> tuple[list[FoldResult], dict[str, str]]:
    """Train every model on the other folds and score it on ``fold`` (see
    :func:`_score_fold`); a model with a ``model_grids`` entry is fitted with the
    configuration that :func:`select_config` chooses on the fold's training objects.
    ``on_model_done(name)`` is called after each model, for progress reports."""
    configs, grids = model_configs or {}, model_grids or {}
    contenders = [
        Contender(name, name, configs.get(name), grid=tuple(grids.get(name, ())))
        for name in model_names
    ]
    return _score_fold(dataset, contenders, fold, config, None, on_model_done, truth, checkpoint)


class _Checkpoint:
    """One model's result on one fold, kept in a file beside what it was computed from."""

    def __init__(
        self,
        folder: Path,
        name: str,
        fold: int,
        candidates: Sequence[ModelConfig],
        truth: GroundTruthChoice,
        train: Dataset,
    ) -> None:
        self.path = folder / f"fold{fold}-{name}.pickle"
        settings = [c.to_json() for c in candidates]
        self.key = json.dumps([name, settings, truth, fold, sorted(train.objects)], sort_keys=True)

    def read(self) -> FoldResult | None:
        try:
            key, result = pickle.loads(self.path.read_bytes())
        except (OSError, pickle.UnpicklingError, EOFError, ValueError):
            return None
        return result if key == self.key and isinstance(result, FoldResult) else None

    def write(self, result: FoldResult) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        partial = self.path.with_suffix(".partial")
        partial.write_bytes(pickle.dumps((self.key, result)))
        partial.replace(self.path)  # whole or not at all


def _fold_worker(
    args: tuple[
        Dataset,
        list[str],
        int,
        DTWConfig,
        dict[str, ModelConfig],
        Any,
        GroundTruthChoice,
        Path | None,
        dict[str, tuple[ModelConfig, ...]],
    ],
) -> tuple[list[FoldResult], dict[str, str]]:
    """One fold in a worker process, on one thread so that folds run side by side (torch,
    numba and the BLAS under numpy: the structured SVMs multiply small matrices, which a
    multi-threaded BLAS slows about five times when folds already fill the cores)."""
    import numba
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    numba.set_num_threads(1)
    threadpool_limits(1)
    dataset, names, fold, config, configs, done, truth, checkpoint, grids = args
    return evaluate_fold(dataset, names, fold, config, configs, done.put, truth, checkpoint, grids)


def _summarise(name: str, folds: list[FoldResult], threshold: float) -> ModelSummary:
    def stats(values: list[float]) -> dict[str, float]:
        return {"mean": float(np.mean(values)), "std": float(np.std(values))}

    all_tasks = [t for f in folds for t in f.tasks]
    dtws = np.array([t.dtw for t in all_tasks])
    return ModelSummary(
        per_manual_dtw=stats([f.per_manual() for f in folds]),
        per_instruction_dtw=stats([f.per_instruction() for f in folds]),
        accuracy=stats([f.accuracy(threshold) for f in folds]),
        folds=[
            {
                "fold": f.fold,
                "per_manual_dtw": f.per_manual(),
                "per_instruction_dtw": f.per_instruction(),
                "accuracy": f.accuracy(threshold),
                "train_seconds": f.train_seconds,
                "predict_ms": 1000.0 * f.predict_seconds,
                **({} if f.chosen is None else {"chosen": f.chosen}),
            }
            for f in folds
        ],
        accuracy_curve=[100.0 * float(np.mean(dtws < x)) for x in CURVE_THRESHOLDS],
        train_seconds_per_fold=float(np.mean([f.train_seconds for f in folds])),
    )


def cross_validate(
    dataset: Dataset,
    model_names: Sequence[str],
    *,
    dtw_config: DTWConfig | None = None,
    n_folds: int = 5,
    jobs: int | None = None,
    progress: bool = False,
    params: dict[str, Any] | None = None,
    model_configs: Mapping[str, ModelConfig] | None = None,
    truth: GroundTruthChoice = "auto",
    checkpoint: str | Path | None = None,
    model_grids: Mapping[str, Sequence[ModelConfig]] | None = None,
) -> EvaluationResult:
    """Cross-validate ``model_names`` by object; folds run in ``jobs`` processes.

    Each model is built with its ``model_configs`` entry, else its default configuration;
    a model with a ``model_grids`` entry (two or more configurations) is fitted on each
    fold with the one that nested cross-validation on the fold's training objects
    chooses (:func:`select_config`; each fold's choice is in its results).
    One DTW-MT configuration trains and scores every model: ``dtw_config`` where given
    (it replaces each model's), else the one the model configurations share. ``truth``
    chooses the ground truth (see :func:`ground_truth`). ``checkpoint``: a folder that
    keeps each model's result per fold as it is done (see :func:`evaluate_fold`).
    """
    kept = Path(checkpoint) if checkpoint is not None else None
    configs = {
        name: (model_configs or {}).get(name) or model_class(name).config_class()
        for name in model_names  # unknown names fail here, before any work
    }
    grids = {name: tuple(grid) for name, grid in (model_grids or {}).items()}
    for name, grid in grids.items():
        if name not in configs:
            raise ConfigError(f"a grid is given for {name!r}, which is not evaluated")
        if len(grid) < 2:
            raise ConfigError(f"the grid of {name!r} needs at least 2 configurations")
    if dtw_config is None:
        used = {c.dtw for name, c in configs.items() if name not in grids} | {
            c.dtw for grid in grids.values() for c in grid
        }
        if len(used) > 1:
            raise ConfigError(
                "the model configurations train with different DTW-MT settings; pass "
                "dtw_config to train and score every model with one"
            )
        dtw_config = used.pop() if used else DTWConfig()
    config = dtw_config
    configs = {name: dataclasses.replace(c, dtw=config) for name, c in configs.items()}
    grids = {
        name: tuple(dataclasses.replace(c, dtw=config) for c in g) for name, g in grids.items()
    }
    folded = Dataset(objects=dataset.objects, folds=assign_folds(dataset, n_folds))
    fold_ids = folded.fold_ids
    if len(fold_ids) < 2:
        raise RobobaristaError("cross-validation needs objects in at least two folds")
    jobs = jobs if jobs is not None else min(len(fold_ids), os.cpu_count() or 1)
    names = list(model_names)
    outcomes: list[tuple[list[FoldResult], dict[str, str]]] = []
    # A fit per model and fold, and a grid's inner fits on the fold's training objects.
    steps = sum(
        1 + _inner_folds(len(dataset.objects) - len(folded.objects_in_fold(fold))) * len(grid)
        for fold in fold_ids
        for grid in (grids.get(name, ()) for name in names)
    )
    bar = tqdm(
        total=steps,
        desc="cross-validation",
        unit="fit",
        file=sys.stderr,
        disable=not progress,
    )

    def tick(name: str) -> None:
        bar.set_postfix_str(name, refresh=False)
        bar.update()

    if jobs <= 1:
        # Fits on one torch thread, as in the workers: the networks' small matrices train
        # faster on one than on two (benchmarks/inference.py), and on two a job beside this
        # one oversubscribes the cores (OpenMP's threads spin at their barriers). numba's
        # DTW-MT kernels keep every core.
        from robobarista_core.learning.models.common.neural import torch_threads

        with torch_threads(1):
            for fold in fold_ids:
                outcomes.append(
                    evaluate_fold(folded, names, fold, config, configs, tick, truth, kept, grids)
                )
    else:
        context = multiprocessing.get_context("spawn")
        with (
            context.Manager() as manager,
            ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool,
        ):
            done = manager.Queue()
            futures = [
                pool.submit(
                    _fold_worker,
                    (folded, names, fold, config, configs, done, truth, kept, grids),
                )
                for fold in fold_ids
            ]
            reported = 0
            while reported < steps:
                try:
                    tick(done.get(timeout=0.5))
                    reported += 1
                except queue.Empty:
                    if all(f.done() for f in futures):
                        break
            outcomes = [future.result() for future in futures]
    bar.close()
    table_order = {name: k for k, name in enumerate(MODELS)}  # models run in the order given
    labels = sorted(names, key=lambda n: table_order.get(n, len(table_order)))
    model_params = {
        name: {"grid": [c.to_json() for c in grids[name]]}
        if name in grids
        else configs[name].to_json()
        for name in names
    }
    return _result(outcomes, labels, model_params, folded, config, params)


def _result(
    outcomes: list[tuple[list[FoldResult], dict[str, str]]],
    labels: list[str],
    model_params: dict[str, Any],
    folded: Dataset,
    config: DTWConfig,
    params: dict[str, Any] | None,
) -> EvaluationResult:
    """The summary of every label's fold results (in ``labels`` order)."""
    by_model: dict[str, list[FoldResult]] = {}
    skipped: dict[str, str] = {}
    for results, skips in outcomes:
        for r in results:
            by_model.setdefault(r.model, []).append(r)
        skipped.update(skips)
    kinds = {t.ground_truth for rs in by_model.values() for r in rs for t in r.tasks}
    kind = "expert" if kinds == {"expert"} else "consensus" if kinds == {"consensus"} else "mixed"
    result = EvaluationResult(
        ground_truth=kind,
        params={
            "dtw": config.as_dict(),
            "folds": {str(f): len(folded.objects_in_fold(f)) for f in folded.fold_ids},
            "accuracy_threshold": config.accuracy_threshold,
            "models": model_params,
            **(params or {}),
        },
        skipped={name: reason for name, reason in skipped.items() if name not in by_model},
    )
    for name in labels:
        if name in by_model:
            folds = sorted(by_model[name], key=lambda r: r.fold)
            result.models[name] = _summarise(name, folds, config.accuracy_threshold)
            result.tasks[name] = [t for f in folds for t in f.tasks]
    result.ranking = ranking_bootstrap(
        {name: [(t.fold, t.task, t.dtw) for t in ts] for name, ts in result.tasks.items()},
        config.accuracy_threshold,
    )
    return result


def compare(
    dataset: Dataset,
    contenders: Sequence[Contender],
    *,
    dtw_config: DTWConfig | None = None,
    n_folds: int = 5,
    params: dict[str, Any] | None = None,
) -> EvaluationResult:
    """Cross-validate ``contenders`` by object on the same folds and ground truth.

    The folds and the test tasks (with their ground truth) are ``dataset``'s; each
    contender learns from its own ``train`` (see :class:`Contender`) with the DTW-MT it
    is scored with. Folds run one after the other in this process; each fit is reported
    (phase ``"fit"``, see :mod:`robobarista_core.learning.progress`) before it starts,
    and once more at the end. Results are keyed by label.
    """
    config = dtw_config or DTWConfig()
    labels = [c.label for c in contenders]
    if len(set(labels)) != len(labels):
        raise RobobaristaError(f"contenders need distinct labels, got {labels}")
    configs = {
        c.label: c.config or model_class(c.model).config_class()
        for c in contenders  # unknown names fail here, before any work
    }
    folded = Dataset(objects=dataset.objects, folds=assign_folds(dataset, n_folds))
    fold_ids = folded.fold_ids
    if len(fold_ids) < 2:
        raise RobobaristaError("cross-validation needs objects in at least two folds")
    total = len(fold_ids) * len(contenders)
    outcomes: list[tuple[list[FoldResult], dict[str, str]]] = []
    for k, fold in enumerate(fold_ids):
        steps = iter(range(k * len(contenders), (k + 1) * len(contenders)))

        def before_fit(label: str, fold: int = fold, steps: Iterator[int] = steps) -> None:
            report("fit", next(steps), total, fold=fold, model=label)

        outcomes.append(_score_fold(folded, contenders, fold, config, before_fit=before_fit))
    report("fit", total, total)
    model_params = {
        c.label: {"model": c.model, **dataclasses.replace(configs[c.label], dtw=config).to_json()}
        for c in contenders
    }
    return _result(outcomes, labels, model_params, folded, config, params)
