"""The model the platform trains and serves by default is the one the real crowd data
chooses: the most accurate in ``docs/evaluation-real/results.json`` (nested
cross-validation on the public real data, derived figures only)."""

from __future__ import annotations

import json
from pathlib import Path

from robobarista_core.learning import model_names
from robobarista_core.learning.registry import RECOMMENDED_MODEL

RESULTS = Path(__file__).resolve().parents[3] / "docs" / "evaluation-real" / "results.json"


def test_the_recommended_model_is_the_most_accurate_on_real_crowd_data():
    results = json.loads(RESULTS.read_text(encoding="utf-8"))
    accuracy = {name: row["accuracy"]["mean"] for name, row in results["models"].items()}
    assert RECOMMENDED_MODEL in model_names()
    assert max(accuracy, key=accuracy.__getitem__) == RECOMMENDED_MODEL
    # Every model of the registry that can run without part labels or experts is there.
    assert set(accuracy) >= set(model_names()) - {"part-classifier", "ours-experts"}
    assert results["ground_truth"] == "consensus"
