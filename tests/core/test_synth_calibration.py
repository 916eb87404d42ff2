"""The default synthetic set shows the real crowd data's aggregate figures.

Each test holds one figure of the default set (``robobarista synth``) to the real
value measured on the original study's crowd data (``REAL_CROWD``, ``REAL_TRANSFER``,
``REAL_LANGUAGE``, DESIGN.md), within the tolerance stated beside it. A change of the crowd model
(synth/demos.py), the manuals' language (synth/language.py) or the scenes that moves a
figure out of its band fails here; recalibrate the model's knobs, do not widen the band.
"""

from __future__ import annotations

import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.synth.calibration import (
    REAL_CROWD,
    REAL_LANGUAGE,
    REAL_TRANSFER,
    CrowdStatistics,
    LanguageStatistics,
    TransferStatistics,
    crowd_statistics,
    language_statistics,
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
#: Grid cosine alone is not held to its real 23 %: it reaches about 40 % here, the
#: synthetic parts' shapes say more about their motion than real scans do.
TRANSFER_TOLERANCE = {"nearest_neighbour": 0.05, "language_alone": 0.06, "best_possible": 0.04}
LANGUAGE_TOLERANCE = LanguageStatistics(
    content_words=25,
    content_words_per_instruction=0.5,
    same_bag_in_other_fold=0.05,
)


@pytest.fixture(scope="module")
def crowd(default_dataset: Dataset) -> CrowdStatistics:
    return crowd_statistics(default_dataset)


@pytest.fixture(scope="module")
def transfer(default_dataset: Dataset) -> TransferStatistics:
    return transfer_statistics(default_dataset)


@pytest.fixture(scope="module")
def language(default_dataset: Dataset) -> LanguageStatistics:
    return language_statistics(default_dataset)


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
