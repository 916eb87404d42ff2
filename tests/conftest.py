"""Leaks fail the test that made them.

An unclosed resource (a database connection whose engine was never disposed, a file)
warns when the garbage collector frees it, and with ``filterwarnings = error`` that
fails whichever test happens to be running then, often an unrelated one in another
module. So every test ends with a collection: the warning is raised in the teardown
of the test that left the garbage. What the collection session imported is frozen
first (out of the collector's reach), which keeps each of these collections short.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator

import pytest


def pytest_collection_finish(session: pytest.Session) -> None:
    gc.collect()
    gc.freeze()


@pytest.fixture(autouse=True)
def _garbage_of_this_test_is_collected_now() -> Iterator[None]:
    yield
    gc.collect()
