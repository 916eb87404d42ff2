import json
import os
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from robobarista_core.config import DTWConfig
from robobarista_core.dataset import Dataset
from robobarista_core.errors import ConfigError, RobobaristaError
from robobarista_core.learning.evaluation import (
    CURVE_THRESHOLDS,
    INNER_FOLDS,
    Contender,
    EvaluationResult,
    ModelSummary,
    assign_folds,
    compare,
    cross_validate,
    evaluate_fold,
    ground_truth,
    select_config,
)
from robobarista_core.learning.models.chance.configuration import ChanceConfig
from robobarista_core.learning.models.nearest_neighbour.configuration import (
    NearestNeighbourConfig,
)
from robobarista_core.learning.progress import ProgressEvent, listening
from robobarista_core.learning.reference import (
    REAL_CROWD_ACCURACY,
    agreement_with_the_others,
    draws_agreement,
    ranking_agreement,
    ranking_bootstrap,
)
from robobarista_core.learning.registry import model_class
from robobarista_core.learning.report import (
    draws_table,
    markdown_table,
    write_draws_report,
    write_report,
)
from robobarista_core.synth import SynthConfig, generate
from tests.core.examples import with_random_trajectories

GOLDEN = Path(__file__).parent / "golden" / "results_table.md"
TIMING_KEYS = {"train_seconds", "predict_ms", "train_seconds_per_fold"}


def _without_timings(value):
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


def _summary(acc: float, dtw: float) -> ModelSummary:
    return ModelSummary(
        per_manual_dtw={"mean": dtw + 0.5, "std": 1.25},
        per_instruction_dtw={"mean": dtw, "std": 0.75},
        accuracy={"mean": acc, "std": 2.0},
        folds=[],
        accuracy_curve=[],
        train_seconds_per_fold=0.0,
    )


def test_markdown_table_matches_golden_file():
    """Regenerate with ROBOBARISTA_REGENERATE_GOLDEN=1 pytest tests/core/learning/test_evaluation.py
    after an intended change of the table's layout, and review the diff."""
    result = EvaluationResult(
        ground_truth="expert",
        params={"accuracy_threshold": 10.0, "folds": {str(k): 23 for k in range(1, 6)}},
        models={"chance": _summary(11.2, 27.8), "ours": _summary(60.04, 12.2)},
        skipped={"part-classifier": "part-classifier needs part labels; the data has none"},
    )
    table = markdown_table(result)
    if os.environ.get("ROBOBARISTA_REGENERATE_GOLDEN"):
        GOLDEN.write_text(table)
    assert table == GOLDEN.read_text()


def test_cross_validation_is_reproducible_and_folds_by_object(small_dataset, tmp_path):
    first = cross_validate(small_dataset, ["chance"], jobs=1)
    second = cross_validate(small_dataset, ["chance"], jobs=2)
    assert _without_timings(first.to_json()) == _without_timings(second.to_json())
    summary = first.models["chance"]
    assert len(summary.folds) == 5
    assert first.ground_truth == "expert"
    assert 0.0 <= summary.accuracy["mean"] <= 100.0
    assert first.params["dtw"]["alpha_t_m"] == 0.0075
    assert "chance" in first.params["models"]
    files = write_report(first, tmp_path / "out")
    assert {p.name for p in files} == {
        "results.json",
        "results.md",
        "accuracy_curves.png",
        "fold_accuracy.png",
    }
    saved = json.loads((tmp_path / "out" / "results.json").read_text())
    assert set(saved["models"]["chance"]) >= {"per_manual_dtw", "per_instruction_dtw", "accuracy"}
    assert (tmp_path / "out" / "accuracy_curves.png").read_bytes()[:4] == b"\x89PNG"
    assert EvaluationResult.from_json(saved).to_json() == first.to_json()


def test_folds_in_this_process_fit_on_one_torch_thread(small_dataset, monkeypatch):
    """``jobs=1`` fits as the worker processes do, on one torch thread (two train these
    networks slower, and oversubscribe the cores beside another job), and gives the
    caller's thread count back."""
    import torch

    chance = model_class("chance")
    fit = chance.fit
    seen: list[int] = []

    def recording_fit(self, train):
        seen.append(torch.get_num_threads())
        return fit(self, train)

    monkeypatch.setattr(chance, "fit", recording_fit)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        cross_validate(small_dataset, ["chance"], jobs=1, n_folds=2)
        assert seen and set(seen) == {1}
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_ground_truth_is_consensus_without_experts():
    dataset = generate(SynthConfig(objects=10, seed=3, with_experts=False))
    result = cross_validate(dataset, ["chance"], jobs=1)
    assert result.ground_truth == "consensus"
    task = next(t for t in dataset.tasks() if t.crowd)
    truth = ground_truth(task, DTWConfig())
    assert truth is not None and truth[1] == "consensus"
    assert truth[0] in [d.trajectory for d in task.crowd]


def test_consensus_ground_truth_even_where_experts_exist(small_dataset):
    task = next(t for t in small_dataset.tasks() if t.expert and len(t.crowd) >= 2)
    found = ground_truth(task, DTWConfig(), "consensus")
    assert found is not None and found[1] == "consensus"
    assert found[0] in [d.trajectory for d in task.crowd]
    result = cross_validate(small_dataset, ["chance"], jobs=1, truth="consensus", n_folds=2)
    assert result.ground_truth == "consensus"


def test_assign_folds_keeps_folds_json_and_otherwise_is_deterministic(small_dataset):
    assert assign_folds(small_dataset) == small_dataset.folds
    unfolded = Dataset(objects=small_dataset.objects, folds={})
    folds = assign_folds(unfolded)
    assert folds == assign_folds(unfolded)
    assert sorted(set(folds.values())) == [1, 2, 3, 4, 5]
    assert set(folds) == set(small_dataset.objects)


def test_unknown_model_fails_before_any_work(small_dataset):
    with pytest.raises(RobobaristaError, match="unknown model 'nope'"):
        cross_validate(small_dataset, ["chance", "nope"])


def test_markdown_table_reports_noise_thresholds_of_each_model():
    result = {
        "ground_truth": "consensus",
        "params": {
            "accuracy_threshold": 10.0,
            "folds": {"1": 3, "2": 3},
            "models": {
                "ours": {"seed": 0, "noise": {"positive_below": 8.0, "negative_above": 16.0}},
                "chance": {"seed": 0},
            },
        },
        "models": {
            "ours": {
                key: {"mean": 50.0, "std": 1.0}
                for key in ("per_manual_dtw", "per_instruction_dtw", "accuracy")
            }
        },
    }
    table = markdown_table(result)
    assert "`ours` positives < 8, negatives > 16." in table
    assert "`chance` positives" not in table
    assert "crowd consensus τ* of each test instruction" in table


def test_models_that_need_missing_labels_are_skipped_not_faked():
    dataset = generate(SynthConfig(objects=10, seed=4, with_labels=False))
    result = cross_validate(dataset, ["chance", "part-classifier"], jobs=1)
    assert set(result.models) == {"chance"}
    assert "label" in result.skipped["part-classifier"]
    assert "Skipped `part-classifier`" in markdown_table(result)


def test_one_dtw_config_trains_and_scores_every_model(small_dataset):
    """``dtw_config`` scores the predictions and is every model's training DTW-MT."""
    dtw = DTWConfig(alpha_t_m=0.01)
    result = cross_validate(small_dataset, ["chance"], dtw_config=dtw, jobs=1, n_folds=2)
    assert result.params["dtw"]["alpha_t_m"] == 0.01
    assert result.params["models"]["chance"]["dtw"]["alpha_t_m"] == 0.01
    # Without dtw_config, the models' own (shared) setting is used for both.
    configs = {"chance": ChanceConfig(dtw=dtw)}
    shared = cross_validate(small_dataset, ["chance"], model_configs=configs, jobs=1)
    assert shared.params["dtw"]["alpha_t_m"] == 0.01
    assert (
        _without_timings(shared.to_json())["models"]
        == _without_timings(
            cross_validate(small_dataset, ["chance"], dtw_config=dtw, jobs=1).to_json()
        )["models"]
    )


def test_models_with_different_dtw_settings_need_one_dtw_config(small_dataset):
    configs = {"chance": ChanceConfig(dtw=DTWConfig(alpha_t_m=0.01))}
    with pytest.raises(ConfigError, match="different DTW-MT settings; pass dtw_config"):
        cross_validate(small_dataset, ["chance", "ssvm"], model_configs=configs)


def test_assign_folds_without_folds_json_balances_tasks_by_object(small_dataset):
    unfolded = Dataset(objects=small_dataset.objects, folds={})
    folds = assign_folds(unfolded, n_folds=4)
    tasks = Counter(folds[t.key.object_id] for t in unfolded.tasks())
    assert sorted(tasks) == [1, 2, 3, 4]
    assert max(tasks.values()) - min(tasks.values()) <= 4  # at most one object's tasks
    three = Dataset(objects=dict(list(small_dataset.objects.items())[:3]))
    assert sorted(assign_folds(three, n_folds=5).values()) == [1, 2, 3]  # one object each


def test_ranking_agreement_is_spearman_over_the_models_in_both():
    real = REAL_CROWD_ACCURACY
    same_order = {name: value / 2 for name, value in real.items()}
    assert ranking_agreement(same_order)[0] == pytest.approx(1.0)
    reversed_order = {name: -value for name, value in real.items()}
    assert ranking_agreement(reversed_order)[0] == pytest.approx(-1.0)
    rho, names = ranking_agreement({"chance": 1.0, "ours": 2.0, "unknown": 3.0})
    assert names == ["chance", "ours"] and np.isnan(rho)  # fewer than three shared


def _task_results(accuracy: dict[str, float], tasks_per_fold: int = 40, seed: int = 0):
    """Per model, (fold, task, DTW-MT) over 5 folds with about ``accuracy`` % below 10."""
    rng = np.random.default_rng(seed)
    return {
        name: [
            (fold, f"task{fold}-{k}", 5.0 if rng.random() < value / 100 else 15.0)
            for fold in range(1, 6)
            for k in range(tasks_per_fold)
        ]
        for name, value in accuracy.items()
    }


def test_the_ranking_bootstrap_is_tight_where_models_are_far_apart():
    spread = ranking_bootstrap(_task_results({"chance": 5, "ssvm": 50, "ours": 95}), 10.0)
    assert spread is not None
    assert spread.rho == pytest.approx(ranking_agreement({"chance": 5, "ssvm": 50, "ours": 95})[0])
    assert spread.low == spread.high == pytest.approx(0.5)  # ours above ssvm in every draw
    assert spread.reaching_target == 0.0
    low, high = spread.accuracy["ours"]
    assert 85 < low < 95 < high <= 100


def test_the_ranking_bootstrap_spreads_where_models_are_tied():
    tied = {name: 60.0 for name in REAL_CROWD_ACCURACY}
    spread = ranking_bootstrap(_task_results(tied, tasks_per_fold=10), 10.0)
    assert spread is not None
    assert spread.low < 0.0 < spread.high  # ties: the test tasks decide the order
    assert 0.0 < spread.reaching_target < 0.5


def test_the_ranking_bootstrap_counts_only_the_tasks_every_model_had():
    results = _task_results({"chance": 5, "ssvm": 50, "ours": 95})
    results["ours"] = [r for r in results["ours"] if r[0] != 3]  # fold 3 missing
    spread = ranking_bootstrap(results, 10.0)
    assert spread is not None
    without = {n: [r for r in rs if r[0] != 3] for n, rs in results.items()}
    assert spread == ranking_bootstrap(without, 10.0)
    assert ranking_bootstrap({"chance": results["chance"], "x": results["ssvm"]}, 10.0) is None
    disjoint = {n: [(f, f"{n}-{t}", d) for f, t, d in rs] for n, rs in results.items()}
    assert ranking_bootstrap(disjoint, 10.0) is None


def test_an_evaluation_carries_its_ranking_bootstrap_into_results_json(small_dataset):
    result = cross_validate(
        small_dataset, ["chance", "similarity-random", "similarity-weights"], jobs=1
    )
    assert result.ranking is not None
    accuracy = {name: m.accuracy["mean"] for name, m in result.models.items()}
    assert result.ranking.rho == pytest.approx(ranking_agreement(accuracy)[0])
    assert set(result.ranking.accuracy) == set(result.models)
    again = EvaluationResult.from_json(json.loads(json.dumps(result.to_json())))
    assert again.ranking == result.ranking
    assert "resamples of the test tasks (paired, by fold)" in markdown_table(result)
    alone = cross_validate(small_dataset, ["chance"], jobs=1)
    assert alone.ranking is None and alone.to_json()["ranking_agreement"] is None


def _draw(accuracy: dict[str, float]) -> EvaluationResult:
    return EvaluationResult(
        ground_truth="consensus",
        params={"accuracy_threshold": 10.0},
        models={name: _summary(value, 10.0) for name, value in accuracy.items()},
    )


def test_draws_table_sets_draws_side_by_side_with_their_mean_and_agreement(tmp_path):
    real = REAL_CROWD_ACCURACY
    agreeing = _draw(dict(real))
    reversed_order = _draw({name: 100 - value for name, value in real.items()})
    partial = _draw({"chance": 20.0, "ours": 70.0})
    table = draws_table({"a": agreeing, "b": reversed_order, "c": partial})
    lines = table.splitlines()
    assert lines[0] == "| model | real crowd data | a | b | c | mean ± std over draws |"
    ours = next(line for line in lines if line.startswith("| `ours` |"))
    r, draws = real["ours"], [real["ours"], 100 - real["ours"], 70.0]
    mean, std = np.mean(draws), np.std(draws)  # over the draws that have the model
    assert ours == f"| `ours` | {r:.1f} | {r:.1f} | {100 - r:.1f} | 70.0 | {mean:.1f} ± {std:.1f} |"
    ssvm = next(line for line in lines if line.startswith("| `ssvm` |"))
    r = real["ssvm"]
    spread = np.std([r, 100 - r])
    assert (
        ssvm == f"| `ssvm` | {r:.1f} | {r:.1f} | {100 - r:.1f} | – | 50.0 ± {spread:.1f} |"
    )  # not in c
    rho = next(line for line in lines if line.startswith("| ρ"))
    # Per draw: 1, -1, nan (two models); the means of the two complete models only.
    assert rho == "| ρ with the real crowd data | | 1.00 | -1.00 | – | nan (of the means) |"
    # a agrees with b at -1, and c shares too few models with either to count.
    between = lines[-2]
    assert (
        between == "| ρ with the other draws (median) | | -1.00 | -1.00 | – | -1.00 over 1 pair |"
    )
    # c shares only two models with the others: no draw can be held against their mean.
    assert lines[-1] == "| ρ with the other draws' mean | | – | – | – |  |"
    halved = _draw({name: value / 2 for name, value in real.items()})
    files = write_draws_report({"a": agreeing, "d": halved}, tmp_path / "draws")
    assert [p.name for p in files] == ["draws.md", "draws_accuracy.png"]
    assert "| 1.00 | 1.00 | 1.00 (of the means) |" in (tmp_path / "draws" / "draws.md").read_text()
    assert np.isnan(ranking_agreement({"a": 1.0, "b": 1.0, "c": 1.0}, {"a": 1, "b": 2, "c": 3})[0])


def test_draws_agreement_is_the_ranking_agreement_of_every_two_draws():
    real = dict(REAL_CROWD_ACCURACY)
    swapped = dict(real, ours=real["ssvm"], ssvm=real["ours"])  # two models trade places
    extra = dict(real, **{"nearest-neighbour": 0.0})  # not a real-measured row: ignored
    matrix = draws_agreement([real, swapped, extra, {"chance": 1.0, "ours": 2.0}])
    assert matrix.shape == (4, 4) and np.array_equal(matrix, matrix.T, equal_nan=True)
    assert np.array_equal(np.diag(matrix), np.ones(4))
    assert matrix[0, 2] == pytest.approx(1.0)  # the extra model does not count
    assert matrix[0, 1] == pytest.approx(ranking_agreement(swapped)[0])
    assert matrix[0, 1] < 1.0
    assert np.isnan(matrix[3, :3]).all()  # two shared models give no ρ
    restricted = draws_agreement([real, swapped], models=["chance", "similarity-random", "dme"])
    assert restricted[0, 1] == pytest.approx(1.0)  # ours and ssvm's swap is not among them


def test_agreement_with_the_others_holds_each_draw_against_the_mean_of_the_rest():
    real = dict(REAL_CROWD_ACCURACY)
    swapped = dict(real, ours=real["ssvm"], ssvm=real["ours"])
    shifted = {name: value + 5.0 for name, value in real.items()}
    rhos = agreement_with_the_others([real, swapped, shifted])
    for i, draw in enumerate([real, swapped, shifted]):
        others = [d for j, d in enumerate([real, swapped, shifted]) if j != i]
        mean = {n: float(np.mean([d[n] for d in others])) for n in real}
        assert rhos[i] == pytest.approx(ranking_agreement(draw, mean)[0])
    assert rhos[1] < 1.0 and rhos[0] == pytest.approx(rhos[2])
    # Only the models on every draw count; one draw alone has nothing to meet.
    partial = {n: v for n, v in real.items() if n not in ("ours", "ssvm")}
    assert agreement_with_the_others([swapped, partial, real]) == pytest.approx([1.0, 1.0, 1.0])
    assert np.isnan(agreement_with_the_others([real])).all()


def test_report_states_the_ranking_agreement_and_plots_it(tmp_path):
    models = {name: _summary(value, 10.0) for name, value in REAL_CROWD_ACCURACY.items()}
    for summary in models.values():
        summary.accuracy_curve = [summary.accuracy["mean"]] * len(CURVE_THRESHOLDS)
    result = EvaluationResult(
        ground_truth="consensus",
        params={"accuracy_threshold": 10.0, "folds": {"1": 3, "2": 3}},
        models=models,
    )
    assert "(Spearman over 9 models evaluated there): ρ = 1.00." in markdown_table(result)
    files = {p.name for p in write_report(result, tmp_path)}
    assert "ranking_agreement.png" in files


def _count_fits(monkeypatch, cls) -> Counter:
    fits: Counter = Counter()
    original = cls._fit

    def counted(self, train):
        fits[cls.name] += 1
        return original(self, train)

    monkeypatch.setattr(cls, "_fit", counted)
    return fits


def test_a_stopped_evaluation_goes_on_from_its_checkpoint(small_dataset, tmp_path, monkeypatch):
    from robobarista_core.learning.models.nearest_neighbour.modeling import NearestNeighbourModel

    names = ["chance", "nearest-neighbour"]
    first = cross_validate(small_dataset, names, jobs=1, checkpoint=tmp_path / "kept")
    assert len(list((tmp_path / "kept").glob("fold*-*.pickle"))) == 2 * 5
    (tmp_path / "kept" / "fold3-nearest-neighbour.pickle").unlink()  # stopped before it
    fits = _count_fits(monkeypatch, NearestNeighbourModel)
    again = cross_validate(small_dataset, names, jobs=1, checkpoint=tmp_path / "kept")
    assert fits["nearest-neighbour"] == 1  # only the missing fold is trained
    assert _without_timings(again.to_json()) == _without_timings(first.to_json())
    # Another configuration of a model is not taken from the checkpoint.
    other = cross_validate(
        small_dataset,
        ["chance"],
        jobs=1,
        checkpoint=tmp_path / "kept",
        model_configs={"chance": ChanceConfig(seed=7)},
    )
    assert fits["nearest-neighbour"] == 1
    assert other.to_json()["params"]["models"]["chance"]["seed"] == 7
    assert _without_timings(other.to_json()["models"]["chance"]) != _without_timings(
        first.to_json()["models"]["chance"]
    )


def test_an_ensemble_takes_its_members_fitted_in_the_same_fold(small_dataset, monkeypatch):
    from robobarista_core.learning.models.ensemble.configuration import EnsembleConfig
    from robobarista_core.learning.models.nearest_neighbour.modeling import NearestNeighbourModel

    configs = {"ensemble": EnsembleConfig(members=("nearest-neighbour", "chance"))}
    alone = cross_validate(small_dataset, ["ensemble"], jobs=1, model_configs=configs)
    fits = _count_fits(monkeypatch, NearestNeighbourModel)
    together = cross_validate(
        small_dataset, ["nearest-neighbour", "chance", "ensemble"], jobs=1, model_configs=configs
    )
    assert fits["nearest-neighbour"] == 5  # once per fold, not again for the ensemble
    assert _without_timings(together.to_json()["models"]["ensemble"]) == _without_timings(
        alone.to_json()["models"]["ensemble"]
    )


@pytest.fixture(scope="module")
def ten_objects():
    return generate(SynthConfig(objects=10, seed=5))


def test_compare_one_contender_matches_cross_validation(ten_objects):
    crossed = cross_validate(ten_objects, ["similarity-weights"], jobs=1)
    compared = compare(ten_objects, [Contender("similarity-weights", "similarity-weights")])
    assert _without_timings(compared.to_json()["models"]) == _without_timings(
        crossed.to_json()["models"]
    )
    assert compared.params["models"]["similarity-weights"]["model"] == "similarity-weights"


@pytest.fixture(scope="module")
def twenty_objects():
    """Enough whole-appliance objects that a model learns something on each fold (on ten,
    the crowd's similarity model is right on 5 % of the test tasks)."""
    return generate(SynthConfig(objects=20, seed=5))


def test_compare_scores_contenders_with_their_own_data_on_the_same_tasks(twenty_objects):
    """A contender that learnt from random trajectories meets the same test tasks and
    ground truth as one that learnt from the crowd, and loses."""
    noise = with_random_trajectories(twenty_objects, seed=3)
    events: list[ProgressEvent] = []
    with listening(events.append):
        result = compare(
            twenty_objects,
            [
                Contender("crowd", "similarity-weights"),
                Contender("random", "similarity-weights", train=noise),
            ],
        )
    crowd, random = result.models["crowd"], result.models["random"]
    assert [f["fold"] for f in crowd.folds] == [f["fold"] for f in random.folds] == [1, 2, 3, 4, 5]
    assert random.accuracy["mean"] < crowd.accuracy["mean"] - 20
    assert random.per_instruction_dtw["mean"] > crowd.per_instruction_dtw["mean"]
    assert result.ground_truth == "expert"
    fits = [e for e in events if e.phase == "fit"]
    assert [e.done for e in fits] == list(range(11)) and {e.total for e in fits} == {10}
    assert [(e.fields["fold"], e.fields["model"]) for e in fits[:3]] == [
        (1, "crowd"),
        (1, "random"),
        (2, "crowd"),
    ]
    assert "`random`" in markdown_table(result)


def test_compare_refuses_duplicate_labels_and_unknown_models(small_dataset):
    with pytest.raises(RobobaristaError, match="distinct labels"):
        compare(small_dataset, [Contender("a", "chance"), Contender("a", "chance")])
    with pytest.raises(RobobaristaError, match="unknown model 'nope'"):
        compare(small_dataset, [Contender("a", "nope")])


# -- nested cross-validation (a grid of configurations) ------------------------------------
NN_GRID = tuple(
    NearestNeighbourConfig(language_weight=language, grid_weight=grid)
    for language, grid in ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0))
)


def test_select_config_cross_validates_each_candidate_on_the_training_objects(small_split):
    """Each candidate is scored on inner folds of the training objects; the choice is the
    most accurate, then the least mean DTW-MT (the figure models are judged by first)."""
    train, _ = small_split
    index, scores = select_config("nearest-neighbour", NN_GRID, train, DTWConfig(), "consensus")
    expected = []
    for config in NN_GRID:
        inner = cross_validate(
            Dataset(train.objects),  # new folds, not the outer ones train keeps
            ["nearest-neighbour"],
            n_folds=INNER_FOLDS,
            jobs=1,
            truth="consensus",
            model_configs={"nearest-neighbour": config},
        )
        assert len(inner.params["folds"]) == INNER_FOLDS
        dtws = np.array([t.dtw for t in inner.tasks["nearest-neighbour"]])
        expected.append((float(np.mean(dtws < 10.0)), float(np.mean(dtws))))
    assert [s.accuracy for s in scores] == pytest.approx([e[0] for e in expected])
    assert [s.dtw for s in scores] == pytest.approx([e[1] for e in expected])
    assert len({round(s.dtw, 9) for s in scores}) == 3  # the candidates differ: a real choice
    assert index == min(range(3), key=lambda k: (-expected[k][0], expected[k][1], k))


def test_select_config_prefers_accuracy_to_mean_dtw(small_split, monkeypatch):
    """A candidate more often below the threshold wins over one with a lower mean."""
    from robobarista_core.learning import evaluation

    train, _ = small_split
    # candidate 0: every task at 9 (accurate, mean 9); candidate 1: half at 0, half at 12
    # (half accurate, mean 6). Accuracy chooses 0; the mean alone would choose 1.
    fake = {"candidate 0": [9.0, 9.0, 9.0, 9.0], "candidate 1": [0.0, 0.0, 12.0, 12.0]}

    def score_fold(dataset, contenders, fold, config, **kwargs):
        results = [
            evaluation.FoldResult(
                model=c.label,
                fold=fold,
                tasks=[
                    evaluation.TaskResult(f"t{k}", "m", d, "consensus", fold, None)
                    for k, d in enumerate(fake[c.label])
                ],
                train_seconds=0.0,
                predict_seconds=0.0,
            )
            for c in contenders
        ]
        return results, {}

    monkeypatch.setattr(evaluation, "_score_fold", score_fold)
    index, scores = select_config("nearest-neighbour", NN_GRID[:2], train, DTWConfig())
    assert index == 0
    assert (scores[0].accuracy, scores[1].accuracy) == (1.0, 0.5)
    assert scores[1].dtw < scores[0].dtw


def test_a_grid_fits_each_fold_with_what_its_training_objects_choose(small_dataset):
    result = cross_validate(
        small_dataset,
        ["nearest-neighbour"],
        jobs=1,
        truth="consensus",
        model_grids={"nearest-neighbour": NN_GRID},
    )
    assert result.params["models"]["nearest-neighbour"] == {"grid": [c.to_json() for c in NN_GRID]}
    for fold in result.to_json()["models"]["nearest-neighbour"]["folds"]:
        train, _ = small_dataset.split(fold["fold"])
        index, scores = select_config("nearest-neighbour", NN_GRID, train, DTWConfig(), "consensus")
        assert fold["chosen"] == {
            "index": index,
            "inner_accuracy": [s.accuracy for s in scores],
            "inner_dtw": [s.dtw for s in scores],
        }
        (alone,), _ = evaluate_fold(
            small_dataset,
            ["nearest-neighbour"],
            fold["fold"],
            DTWConfig(),
            {"nearest-neighbour": NN_GRID[index]},
            truth="consensus",
        )
        assert alone.accuracy(10.0) == fold["accuracy"]
        assert alone.per_instruction() == fold["per_instruction_dtw"]


def test_the_held_out_fold_never_sways_the_choice(small_dataset):
    """Nested means the test objects play no part: scrambling their demonstrations
    changes their scores, not the configuration chosen."""
    _, test = small_dataset.split(1)
    noisy = with_random_trajectories(small_dataset, seed=3)
    scrambled = Dataset(
        objects={
            oid: noisy.objects[oid] if oid in test.objects else obj
            for oid, obj in small_dataset.objects.items()
        },
        folds=dict(small_dataset.folds),
    )
    grids = {"nearest-neighbour": NN_GRID}
    runs = [
        evaluate_fold(
            data, ["nearest-neighbour"], 1, DTWConfig(), truth="consensus", model_grids=grids
        )
        for data in (small_dataset, scrambled)
    ]
    (clean,), _ = runs[0]
    (other,), _ = runs[1]
    assert clean.chosen == other.chosen
    assert [t.dtw for t in clean.tasks] != [t.dtw for t in other.tasks]


def test_a_grid_needs_two_configurations_of_a_model_evaluated(small_dataset):
    with pytest.raises(ConfigError, match="needs at least 2 configurations"):
        cross_validate(
            small_dataset, ["nearest-neighbour"], model_grids={"nearest-neighbour": NN_GRID[:1]}
        )
    with pytest.raises(ConfigError, match="not evaluated"):
        cross_validate(small_dataset, ["chance"], model_grids={"nearest-neighbour": NN_GRID})


def test_a_grid_without_objects_to_choose_on_skips_the_model_and_says_why():
    two = generate(SynthConfig(objects=2, folds=2, seed=2, with_scenes=False))
    result = cross_validate(
        two, ["chance", "nearest-neighbour"], jobs=1, model_grids={"nearest-neighbour": NN_GRID}
    )
    assert set(result.models) == {"chance"}
    assert (
        "nested cross-validation needs at least 2 training objects, got 1"
        in (result.skipped["nearest-neighbour"])
    )


def test_a_grid_is_kept_in_the_checkpoint_as_one_setting(small_dataset, tmp_path, monkeypatch):
    from robobarista_core.learning.models.nearest_neighbour.modeling import NearestNeighbourModel

    grids = {"nearest-neighbour": NN_GRID}
    kept = tmp_path / "kept"
    first = cross_validate(
        small_dataset, ["nearest-neighbour"], jobs=1, model_grids=grids, checkpoint=kept
    )
    fits = _count_fits(monkeypatch, NearestNeighbourModel)
    again = cross_validate(
        small_dataset, ["nearest-neighbour"], jobs=1, model_grids=grids, checkpoint=kept
    )
    assert fits["nearest-neighbour"] == 0
    assert _without_timings(again.to_json()) == _without_timings(first.to_json())
    cross_validate(
        small_dataset,
        ["nearest-neighbour"],
        jobs=1,
        model_grids={"nearest-neighbour": NN_GRID[:2]},
        checkpoint=kept,
    )
    assert fits["nearest-neighbour"] == 5 * (1 + 2 * INNER_FOLDS)  # another grid: trained


def test_a_grid_shows_its_inner_fits_in_the_progress(small_dataset, capsys):
    """Nested runs are long: every inner fit moves the bar, which ends exactly full."""
    done: list[str] = []
    evaluate_fold(
        small_dataset,
        ["nearest-neighbour"],
        1,
        DTWConfig(),
        on_model_done=done.append,
        model_grids={"nearest-neighbour": NN_GRID},
    )
    inner = [f"candidate {k}" for k in range(len(NN_GRID))] * INNER_FOLDS
    assert done == [*inner, "nearest-neighbour"]
    capsys.readouterr()
    cross_validate(
        small_dataset,
        ["chance", "nearest-neighbour"],
        jobs=1,
        progress=True,
        model_grids={"nearest-neighbour": NN_GRID[:2]},
    )
    steps = 5 * (1 + 1 + INNER_FOLDS * 2)  # per fold: chance, the grid's inner fits, its fit
    assert f"{steps}/{steps}" in capsys.readouterr().err
