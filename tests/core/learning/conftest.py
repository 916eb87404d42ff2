"""Small synthetic datasets shared by the learning tests (generated once per session)."""

from __future__ import annotations

import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.synth import SynthConfig, generate


@pytest.fixture(scope="session")
def small_dataset() -> Dataset:
    """20 objects in 5 folds, with labels, colours and experts."""
    return generate(SynthConfig(objects=20, seed=1))


@pytest.fixture(scope="session")
def small_split(small_dataset: Dataset) -> tuple[Dataset, Dataset]:
    """(train, test): fold 1 held out."""
    return small_dataset.split(1)
