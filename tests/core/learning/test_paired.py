"""The promotion guard's paired comparison: equal models pass, clearly worse ones do not,
and the decision says why in numbers."""

from __future__ import annotations

import numpy as np
import pytest

from robobarista_core.errors import RobobaristaError
from robobarista_core.learning.paired import paired_comparison


def _errors(rng: np.random.Generator, n: int, accurate: float) -> np.ndarray:
    """Per-task DTW-MT of a model that is accurate (< 10) on about ``accurate`` of tasks."""
    good = rng.random(n) < accurate
    return np.where(good, rng.uniform(3, 9.9, n), rng.uniform(10.1, 30, n))


def test_two_models_of_equal_quality_pass_nearly_always() -> None:
    """Two independent draws of one model's errors (the same quality, different tasks
    won): the guard refuses at most at the rate its level allows."""
    rng = np.random.default_rng(0)
    refused = 0
    for _ in range(200):
        a, b = _errors(rng, 150, 0.6), _errors(rng, 150, 0.6)
        refused += paired_comparison(a, b, threshold=10.0, resamples=500).worse
    assert refused <= 200 * 0.1


def test_the_same_errors_are_no_difference() -> None:
    rng = np.random.default_rng(1)
    a = _errors(rng, 80, 0.5)
    comparison = paired_comparison(a, a.copy(), threshold=10.0)
    assert comparison.accuracy.difference == 0 and comparison.dtw.difference == 0
    assert comparison.accuracy.low == comparison.accuracy.high == 0
    assert not comparison.worse
    assert comparison.explain().startswith("not worse beyond noise on the same 80 test tasks")


def test_a_clearly_worse_model_is_refused_with_its_numbers() -> None:
    rng = np.random.default_rng(2)
    serving = _errors(rng, 150, 0.65)
    candidate = serving + rng.uniform(0, 12, 150)  # worse on nearly every task
    comparison = paired_comparison(candidate, serving, threshold=10.0)
    assert comparison.worse_accuracy and comparison.worse_dtw and comparison.worse
    assert comparison.accuracy.high < -1 and comparison.dtw.low > 0.5
    text = comparison.explain()
    assert text.startswith("not promoted: worse beyond noise on the same 150 test tasks")
    assert f"{comparison.accuracy.candidate:.1f} %" in text and "margin -1)" in text
    assert comparison.to_json()["worse"] is True


def test_a_small_loss_within_noise_passes_and_a_margin_decides_a_certain_one() -> None:
    rng = np.random.default_rng(3)
    serving = _errors(rng, 60, 0.6)
    candidate = serving.copy()
    flipped = np.flatnonzero(serving < 10)[:2]  # two tasks of 60 lost: -3.3 points
    candidate[flipped] = 12.0
    assert not paired_comparison(candidate, serving, threshold=10.0, dtw_margin=5).worse
    # Every task equally a little worse in DTW-MT: certain, and past a margin of 0.1.
    shifted = serving + 0.3
    assert paired_comparison(shifted, serving, threshold=10.0, dtw_margin=0.1).worse_dtw
    assert not paired_comparison(shifted, serving, threshold=10.0, dtw_margin=0.5).worse_dtw


def test_the_decision_is_repeatable() -> None:
    rng = np.random.default_rng(4)
    a, b = _errors(rng, 100, 0.5), _errors(rng, 100, 0.55)
    assert paired_comparison(a, b, threshold=10.0) == paired_comparison(a, b, threshold=10.0)


@pytest.mark.parametrize(
    ("candidate", "serving", "options", "message"),
    [
        ([1.0, 2.0], [1.0], {}, "the same tasks for both models, got 2 and 1"),
        ([], [], {}, "got 0 and 0"),
        ([1.0], [2.0], {"level": 0.4}, "level in (0.5, 1)"),
        ([1.0], [2.0], {"resamples": 10}, "resamples >= 100"),
    ],
)
def test_bad_input_is_refused(
    candidate: list[float], serving: list[float], options: dict[str, float], message: str
) -> None:
    with pytest.raises(RobobaristaError, match=message.replace("(", r"\(").replace(")", r"\)")):
        paired_comparison(candidate, serving, threshold=10.0, **options)  # type: ignore[arg-type]
