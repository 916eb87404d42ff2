"""``robobarista analyse``: where the models of an evaluation fail, task by task."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from robobarista_core.cli import main
from robobarista_core.config import DTWConfig
from robobarista_core.dataset import Dataset, read_dataset, write_dataset
from robobarista_core.dataset.model import ManualStep
from robobarista_core.dtw import consensus_index, dtw_mt_matrix
from robobarista_core.errors import RobobaristaError
from robobarista_core.learning.evaluation import CURVE_THRESHOLDS, cross_validate
from robobarista_core.learning.failures import (
    FailureAnalysis,
    analyse,
    analysis_markdown,
    bucket_table,
    cosine_bucket,
    cosine_buckets,
    pairwise_wins,
    spread_bucket,
    spread_buckets,
)
from robobarista_core.learning.features import Vocabulary
from robobarista_core.learning.models.ensemble.configuration import EnsembleConfig
from robobarista_core.learning.report import write_report
from robobarista_core.learning.task_results import (
    read_task_results,
    task_records,
    write_task_results,
)
from robobarista_core.synth import SynthConfig, generate

MODELS = ["chance", "nearest-neighbour", "ensemble"]
MEMBERS = ("chance", "nearest-neighbour")


def _consensus(task):
    trajectories = [d.trajectory for d in task.crowd]
    return trajectories[consensus_index(dtw_mt_matrix(trajectories))]


def _planted() -> tuple[Dataset, str, str]:
    """A small dataset where a test task of fold 1 repeats a training instruction word for
    word, and another task's consensus is copied into a third task's crowd set."""
    dataset = generate(SynthConfig(objects=10, seed=8, with_experts=False))
    tasks = dataset.tasks()
    test_object = next(o for o, f in dataset.folds.items() if f == 1)
    source = next(t for t in tasks if dataset.folds[t.key.object_id] != 1 and t.crowd)
    manual = dataset.objects[test_object].manuals[0]
    manual.steps[0] = ManualStep(manual.steps[0].part_id, source.instruction)
    repeated = f"{test_object}/{manual.id}#0"
    copied = next(t for t in tasks if t.key.object_id not in (test_object, source.key.object_id))
    host = next(
        t
        for t in tasks
        if t.crowd and dataset.folds[t.key.object_id] != dataset.folds[copied.key.object_id]
    )
    record = dataset.objects[host.key.object_id]
    record.crowd.append(
        dataclasses.replace(
            host.crowd[0], uuid="copy-of-a-consensus", trajectory=_consensus(copied)
        )
    )
    return dataset, repeated, str(copied.key)


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory) -> tuple[Path, Path, str, str]:
    """(evaluation folder, dataset folder, repeated task, copied task)."""
    root = tmp_path_factory.mktemp("failures")
    dataset, repeated, copied = _planted()
    write_dataset(dataset, root / "dataset")
    result = cross_validate(
        read_dataset(root / "dataset"),
        MODELS,
        jobs=1,
        truth="consensus",
        model_configs={"ensemble": EnsembleConfig(members=MEMBERS)},
    )
    write_report(result, root / "evaluation")
    write_task_results(task_records(result), root / "evaluation")
    return root / "evaluation", root / "dataset", repeated, copied


@pytest.fixture(scope="module")
def analysis(evaluated) -> FailureAnalysis:
    folder, data, _, _ = evaluated
    return analyse(read_dataset(data), read_task_results(folder), dtw_config=DTWConfig(), n_folds=5)


def _results(folder: Path) -> dict:
    return json.loads((folder / "results.json").read_text())


def test_analyse_has_every_test_task_of_every_model(evaluated, analysis):
    records = read_task_results(evaluated[0])
    assert analysis.models == tuple(MODELS)
    assert {t.task for t in analysis.tasks} == {r.task for r in records}
    assert len(analysis.tasks) == len(records) // len(MODELS)


def test_analyse_nearest_cosine_is_the_largest_over_the_training_tasks(evaluated, analysis):
    dataset = read_dataset(evaluated[1])
    tasks = {str(t.key): t for t in dataset.tasks()}
    for row in analysis.tasks[::4]:
        train = [
            t for t in tasks.values() if dataset.folds[t.key.object_id] != row.fold and t.crowd
        ]
        vocabulary = Vocabulary.fit(t.instruction for t in train)
        query = vocabulary.encode(tasks[row.task].instruction)
        cosines = [
            float(query @ (bag := vocabulary.encode(t.instruction)))
            / (np.linalg.norm(query) * np.linalg.norm(bag))
            for t in train
        ]
        assert row.nearest_cosine == pytest.approx(max(cosines))
        assert row.nearest_task == str(train[int(np.argmax(cosines))].key)


def test_analyse_a_repeated_instruction_has_cosine_one(evaluated, analysis):
    row = next(t for t in analysis.tasks if t.task == evaluated[2])
    assert row.nearest_cosine == pytest.approx(1.0)
    assert row.identical_bag
    assert not all(t.identical_bag for t in analysis.tasks)


def test_analyse_flags_a_consensus_copied_into_another_task(evaluated, analysis):
    row = next(t for t in analysis.tasks if t.task == evaluated[3])
    assert row.consensus_copied and row.copied_from_training
    assert sum(t.consensus_copied for t in analysis.tasks) < len(analysis.tasks)


def test_analyse_oracle_is_no_worse_than_any_transferred_consensus(evaluated, analysis):
    dataset = read_dataset(evaluated[1])
    tasks = dataset.tasks()
    rows = {t.task: t for t in analysis.tasks}
    transfers = 0
    for record in read_task_results(evaluated[0]):
        consensuses = [
            _consensus(t)
            for t in tasks
            if dataset.folds[t.key.object_id] != record.fold and t.crowd
        ]
        if record.trajectory in consensuses:
            transfers += 1
            assert rows[record.task].oracle_dtw <= record.dtw + 1e-9
        row = rows[record.task]
        assert row.oracle_dtw <= row.shortlist_dtw <= row.nearest_language_dtw
    # nearest-neighbour always transfers a training consensus
    assert transfers >= len(analysis.tasks)


def test_bucket_accuracies_average_to_the_overall_accuracy(evaluated, analysis):
    summary = _results(evaluated[0])["models"]
    pooled = CURVE_THRESHOLDS.index(analysis.threshold)
    for label_of, labels in (
        (lambda t: cosine_bucket(t.nearest_cosine), cosine_buckets()),
        (lambda t: spread_bucket(t.spread, analysis.threshold), spread_buckets(10.0)),
    ):
        rows = bucket_table(analysis, label_of, labels)
        assert sum(r["tasks"] for r in rows) == len(analysis.tasks)
        for model in MODELS:
            weighted = sum(r["tasks"] * r["models"][model] for r in rows if r["tasks"])
            overall = summary[model]["accuracy_curve"][pooled]
            assert weighted / len(analysis.tasks) == pytest.approx(overall)


def test_pairwise_wins_differ_by_the_accuracy_difference(analysis):
    wins = pairwise_wins(analysis)
    assert len(wins) == len(MODELS) * (len(MODELS) - 1)
    for (a, b), won in wins.items():
        difference = (analysis.accuracy(a) - analysis.accuracy(b)) * len(analysis.tasks) / 100
        assert won - wins[b, a] == pytest.approx(difference)


def test_analysis_markdown_sets_the_ensemble_against_its_members(analysis):
    wins = pairwise_wins(analysis)
    text = analysis_markdown(analysis, ensemble_members=MEMBERS)
    for member in MEMBERS:
        assert f"- `{member}`: {wins['ensemble', member]} / {wins[member, 'ensemble']}" in text
    alone = sum(
        t.accurate["ensemble"] and not any(t.accurate[m] for m in MEMBERS) for t in analysis.tasks
    )
    assert f"every member wrong, the ensemble right: {alone} tasks" in text
    assert "The ensemble against" not in analysis_markdown(analysis)


def test_cli_analyse_writes_the_report_and_the_plot(evaluated, tmp_path, capsys):
    folder = tmp_path / "evaluation"
    shutil.copytree(evaluated[0], folder)
    assert main(["analyse", str(folder), str(evaluated[1])]) == 0
    out = capsys.readouterr().out
    assert "## Accuracy (%) by nearest-instruction cosine" in out
    assert "The ensemble against its members" in out  # read from results.json
    assert (folder / "analysis.md").read_text() == out
    assert (folder / "analysis.png").read_bytes().startswith(b"\x89PNG")
    assert sorted(p.name for p in folder.iterdir() if p.name.startswith(("analysis", "."))) == [
        "analysis.md",
        "analysis.png",
    ]


def test_cli_analyse_refuses_a_folder_without_results(evaluated, tmp_path, capsys):
    assert main(["analyse", str(tmp_path), str(evaluated[1])]) == 2
    err = capsys.readouterr().err
    assert "results.json" in err and "robobarista evaluate" in err
    assert not (tmp_path / "analysis.md").exists()


def test_cli_analyse_refuses_a_dataset_without_a_tested_task(evaluated, tmp_path, capsys):
    dataset = read_dataset(evaluated[1])
    gone = next(iter(dataset.objects))
    write_dataset(dataset.subset(set(dataset.objects) - {gone}), tmp_path / "other")
    folder = tmp_path / "evaluation"
    shutil.copytree(evaluated[0], folder)
    assert main(["analyse", str(folder), str(tmp_path / "other")]) == 2
    err = capsys.readouterr().err
    assert "does not match the dataset" in err and f"{gone}/" in err
    assert not (folder / "analysis.md").exists()


def test_analyse_refuses_results_of_other_folds(evaluated):
    records = read_task_results(evaluated[0])
    moved = [dataclasses.replace(records[0], fold=records[0].fold % 5 + 1), *records[1:]]
    with pytest.raises(RobobaristaError, match=f"task {records[0].task} was tested in fold"):
        analyse(read_dataset(evaluated[1]), moved, dtw_config=DTWConfig(), n_folds=5)
