"""The test suite's own tiny dataset in the Robobarista folder format (tests/fixtures)."""

from pathlib import Path

EXAMPLE_DATASET = Path(__file__).parents[1] / "fixtures" / "format-example"
EXAMPLE_TRAJECTORY = EXAMPLE_DATASET / "obj002" / "user_input" / "3f1c09a2b7d64e15_1"
OTHER_TRAJECTORY = EXAMPLE_DATASET / "obj002" / "user_input" / "c5d2e8f0a1b34967_2"
