"""The synthetic generator shows the real crowd data's aggregate figures.

Each test holds one figure, averaged over the generator's draws of ``CALIBRATION_SEEDS``
(the default set, ``robobarista synth``, and three more seeds), to the real value
measured on the original study's crowd data (``REAL_CROWD``, ``REAL_TRANSFER``,
``REAL_LANGUAGE``, DESIGN.md), within the tolerance stated beside it. A change of the
crowd model (synth/demos.py), the manuals' language (synth/language.py), the catalog or
the scenes that moves a figure out of its band fails here; recalibrate the model's knobs,
do not widen the band. The default set alone is not held to the bands: one draw's
transfer figures lie several points from the next draw's.
"""

from __future__ import annotations

import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.synth import SynthConfig, generate
from robobarista_core.synth.calibration import (
    CALIBRATION_SEEDS,
    REAL_CROWD,
    REAL_LANGUAGE,
    REAL_TRANSFER,
    CrowdStatistics,
    LanguageStatistics,
    TransferStatistics,
    crowd_statistics,
    language_statistics,
    mean_over_draws,
    transfer_statistics,
)

#: Tolerances: absolute, in the unit of each figure (DTW-MT, a fraction, a count).
CROWD_TOLERANCE = CrowdStatistics(
    random_pair_mean=2.0,
    random_pair_below=0.02,
    same_task_median=0.8,
    same_task_mean=1.0,
    same_task_below=0.06,
    demonstrations_per_task=0.15,
    gripper_changes_per_demonstration=0.08,
    other_fold_consensus_within=0.04,
)
#: Plain transfers, cross-validated by object (fractions of test tasks within DTW-MT 10).
#: Grid cosine alone is not yet held to its real 23 %: the synthetic parts' shapes still
#: say more about their motion than real scans do. Controls of one look that move
#: differently (synth/catalog.py) brought the default set's from 40 % to about 34 % (35 %
#: over the draws); it is held below GRID_ALONE_AT_MOST, so that no change makes the
#: shapes more telling again.
TRANSFER_TOLERANCE = {"nearest_neighbour": 0.05, "language_alone": 0.06, "best_possible": 0.04}
GRID_ALONE_AT_MOST = 0.40
LANGUAGE_TOLERANCE = LanguageStatistics(
    content_words=25,
    content_words_per_instruction=0.5,
    same_bag_in_other_fold=0.05,
)


@pytest.fixture(scope="module")
def draws(default_dataset: Dataset) -> list[Dataset]:
    """The default set and the other calibration draws (scenes left out: not measured)."""
    others = [
        generate(SynthConfig(seed=seed, with_scenes=False))
        for seed in CALIBRATION_SEEDS
        if seed != SynthConfig().seed
    ]
    return [default_dataset, *others]


@pytest.fixture(scope="module")
def crowd(draws: list[Dataset]) -> CrowdStatistics:
    return mean_over_draws([crowd_statistics(d) for d in draws])


@pytest.fixture(scope="module")
def transfer(draws: list[Dataset]) -> TransferStatistics:
    return mean_over_draws([transfer_statistics(d) for d in draws])


@pytest.fixture(scope="module")
def language(draws: list[Dataset]) -> LanguageStatistics:
    return mean_over_draws([language_statistics(d) for d in draws])


def test_calibration_draws_are_the_default_set_and_other_seeds(draws: list[Dataset]) -> None:
    assert len(draws) == len(CALIBRATION_SEEDS) >= 3
    assert SynthConfig().seed in CALIBRATION_SEEDS
    instructions = [{t.instruction for t in d.tasks()} for d in draws]
    assert all(a != b for i, a in enumerate(instructions) for b in instructions[i + 1 :])


def test_mean_over_draws_averages_each_figure_and_refuses_mixed_kinds() -> None:
    a = LanguageStatistics(200, 8.0, 0.1)
    b = LanguageStatistics(240, 9.0, 0.3)
    assert mean_over_draws([a, b]) == LanguageStatistics(220, 8.5, 0.2)
    with pytest.raises(TypeError, match="LanguageStatistics"):
        mean_over_draws([a, REAL_TRANSFER])
    with pytest.raises(ValueError, match="at least one"):
        mean_over_draws([])


def _near(measured: float, real: float, tolerance: float) -> None:
    assert abs(measured - real) <= tolerance, f"{measured:.3f}, real {real} ± {tolerance}"


# -- crowd agreement and diversity ----------------------------------------------------------
def test_random_pairs_mean_dtw_like_real(crowd):
    _near(crowd.random_pair_mean, REAL_CROWD.random_pair_mean, CROWD_TOLERANCE.random_pair_mean)


def test_random_pairs_below_threshold_like_real(crowd):
    _near(crowd.random_pair_below, REAL_CROWD.random_pair_below, CROWD_TOLERANCE.random_pair_below)


def test_same_task_pairs_median_dtw_like_real(crowd):
    _near(crowd.same_task_median, REAL_CROWD.same_task_median, CROWD_TOLERANCE.same_task_median)


def test_same_task_pairs_mean_dtw_like_real(crowd):
    _near(crowd.same_task_mean, REAL_CROWD.same_task_mean, CROWD_TOLERANCE.same_task_mean)


def test_same_task_pairs_below_threshold_like_real(crowd):
    _near(crowd.same_task_below, REAL_CROWD.same_task_below, CROWD_TOLERANCE.same_task_below)


def test_demonstrations_per_task_like_real(crowd):
    _near(
        crowd.demonstrations_per_task,
        REAL_CROWD.demonstrations_per_task,
        CROWD_TOLERANCE.demonstrations_per_task,
    )


def test_gripper_changes_per_demonstration_like_real(crowd):
    _near(
        crowd.gripper_changes_per_demonstration,
        REAL_CROWD.gripper_changes_per_demonstration,
        CROWD_TOLERANCE.gripper_changes_per_demonstration,
    )


def test_best_other_fold_consensus_within_threshold_like_real(crowd):
    _near(
        crowd.other_fold_consensus_within,
        REAL_CROWD.other_fold_consensus_within,
        CROWD_TOLERANCE.other_fold_consensus_within,
    )


# -- what a plain transfer reaches ------------------------------------------------------------
def test_nearest_neighbour_transfer_like_real(transfer):
    """Language + grid cosine, the training task's consensus: about 60 % on real data."""
    _near(
        transfer.nearest_neighbour,
        REAL_TRANSFER.nearest_neighbour,
        TRANSFER_TOLERANCE["nearest_neighbour"],
    )


def test_language_alone_transfer_like_real(transfer):
    _near(
        transfer.language_alone, REAL_TRANSFER.language_alone, TRANSFER_TOLERANCE["language_alone"]
    )


def test_grid_alone_transfer_no_higher_than_today(transfer):
    """The part's shape alone, 2.5 cm grid cosine: about 23 % on real data."""
    assert transfer.grid_alone <= GRID_ALONE_AT_MOST, (
        f"{transfer.grid_alone:.3f}: the shapes say more about the motion than before "
        f"(at most {GRID_ALONE_AT_MOST}; real {REAL_TRANSFER.grid_alone})"
    )


def test_best_possible_transfer_like_real(transfer):
    """The best training consensus for each test task: about 93 % on real data."""
    _near(transfer.best_possible, REAL_TRANSFER.best_possible, TRANSFER_TOLERANCE["best_possible"])


# -- the manuals' language --------------------------------------------------------------------
def test_distinct_content_words_like_real(language):
    _near(language.content_words, REAL_LANGUAGE.content_words, LANGUAGE_TOLERANCE.content_words)


def test_content_words_per_instruction_like_real(language):
    _near(
        language.content_words_per_instruction,
        REAL_LANGUAGE.content_words_per_instruction,
        LANGUAGE_TOLERANCE.content_words_per_instruction,
    )


def test_instructions_sharing_a_bag_of_words_across_folds_like_real(language):
    _near(
        language.same_bag_in_other_fold,
        REAL_LANGUAGE.same_bag_in_other_fold,
        LANGUAGE_TOLERANCE.same_bag_in_other_fold,
    )
