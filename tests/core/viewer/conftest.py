"""A small synthetic dataset for the viewer's tests."""

from __future__ import annotations

import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.synth import SynthConfig, generate


@pytest.fixture(scope="session")
def viewer_dataset() -> Dataset:
    return generate(SynthConfig(objects=8, seed=1))
