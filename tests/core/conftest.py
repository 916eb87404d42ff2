"""Datasets shared by the core tests (generated once per session)."""

from __future__ import annotations

import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.synth import SynthConfig, generate


@pytest.fixture(scope="session")
def default_dataset() -> Dataset:
    """The embedded default synthetic set (the sizes of the real one)."""
    return generate(SynthConfig())
