"""A synthetic dataset with the appliance model, shared by the simulator's tests."""

from __future__ import annotations

import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.synth import SynthConfig, generate


@pytest.fixture(scope="session")
def sim_dataset() -> Dataset:
    """24 objects (about 50 tasks): enough for the calibration's rates to mean something."""
    return generate(SynthConfig(objects=24, seed=1))
