"""The rate limits' storages: the in-process one (no timer thread) and the database's
count the same fixed windows."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import pytest
import sqlalchemy as sa
from limits import parse
from limits.storage import Storage

from server import ratelimit
from server.ratelimit import DatabaseStorage, Limiter, LocalStorage


class Clock:
    def __init__(self) -> None:
        self.now = 1_000_000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> Clock:
    fake = Clock()
    monkeypatch.setattr(ratelimit.time, "time", fake)
    return fake


@pytest.fixture(params=["local", "database"])
def storage(request: pytest.FixtureRequest, engine: sa.Engine) -> Iterator[Storage]:
    if request.param == "local":
        yield LocalStorage()
    else:
        store = DatabaseStorage(engine)
        store.reset()
        yield store


def test_storage_refuses_over_the_limit_until_the_window_ends(
    storage: Storage, clock: Clock
) -> None:
    limiter = Limiter(storage)
    items = [parse("3/minute")]
    assert [limiter.hit("predict", "key-1", items) for _ in range(3)] == [None] * 3
    wait = limiter.hit("predict", "key-1", items)
    assert wait is not None and 1 <= wait <= 61
    assert limiter.hit("predict", "key-2", items) is None  # another key, its own window
    assert limiter.check("predict", "key-1", items) is not None
    clock.now += 61  # the window ended: a new one starts at the next hit
    assert limiter.check("predict", "key-1", items) is None
    assert [limiter.hit("predict", "key-1", items) for _ in range(3)] == [None] * 3
    assert limiter.hit("predict", "key-1", items) is not None


def test_storage_clear_forgets_a_key(storage: Storage, clock: Clock) -> None:
    limiter = Limiter(storage)
    items = [parse("1/hour")]
    limiter.hit("login", "alice", items)
    assert limiter.hit("login", "alice", items) is not None
    limiter.clear("login", "alice", items)
    assert limiter.hit("login", "alice", items) is None


def test_local_storage_forgets_ended_windows(clock: Clock) -> None:
    storage = LocalStorage(sweep_s=60)
    limiter = Limiter(storage)
    for k in range(100):
        limiter.hit("requests", f"198.18.0.{k}", [parse("5/second")])
    assert len(storage._windows) == 100
    clock.now += 61  # every window ended; the next hit sweeps them
    limiter.hit("requests", "198.18.1.1", [parse("5/second")])
    assert list(storage._windows) == [next(iter(storage._windows))]
    assert storage.get(next(iter(storage._windows))) == 1


def test_local_storage_starts_no_thread_per_hit(monkeypatch: pytest.MonkeyPatch) -> None:
    limiter = Limiter(LocalStorage())
    before = threading.active_count()
    started = threading.Thread.start
    starts: list[threading.Thread] = []

    def spy(thread: threading.Thread) -> None:
        starts.append(thread)
        started(thread)

    monkeypatch.setattr(threading.Thread, "start", spy)
    for _ in range(50):
        limiter.hit("requests", "127.0.0.1", [parse("1000/minute")])
    assert starts == [] and threading.active_count() == before


def test_local_storage_counts_every_hit_of_concurrent_threads() -> None:
    storage = LocalStorage()

    def hits() -> None:
        for _ in range(500):
            storage.incr("k", 60)

    threads = [threading.Thread(target=hits) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert storage.get("k") == 2000
