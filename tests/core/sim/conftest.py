"""A synthetic dataset with the appliance model, shared by the simulator's tests."""

from __future__ import annotations

import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.synth import SynthConfig, generate


@pytest.fixture(scope="session")
def sim_dataset() -> Dataset:
    """24 objects (about 50 tasks): quick, for the behaviours (chance, mirrored, determinism);
    the experts' rate is measured on the whole default set (``default_dataset``)."""
    return generate(SynthConfig(objects=24, seed=1))
