"""Progress of long learning work (training, cross-validation), for whoever listens.

Training and evaluation call :func:`report` at each step (an epoch, a model fitted on
a fold); nothing happens unless a caller listens with :func:`listening`. The listener
is per thread of control (a context variable), so the library keeps no global state
and its signatures stay as they are::

    with listening(lambda event: print(event.phase, event.done, event.total)):
        model.fit(train)

A listener may raise to stop the work at the next step (a background job that was
cancelled does so); the exception goes up through ``fit`` or the evaluation unchanged.

Events name their ``phase``: ``"epoch"`` (one epoch of a network's training,
``fields``: ``model``), ``"fit"`` (one model fitted and scored on one fold of an
evaluation, reported *before* it starts; ``fields``: ``fold``, ``model``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class ProgressEvent:
    """Step ``done`` of ``total`` of ``phase`` (0 <= done <= total), with details."""

    phase: str
    done: int
    total: int
    fields: dict[str, Any] = field(default_factory=dict)

    @property
    def fraction(self) -> float:
        return 1.0 if self.total <= 0 else min(1.0, max(0.0, self.done / self.total))


Listener = Callable[[ProgressEvent], None]
_listener: ContextVar[Listener | None] = ContextVar("robobarista_progress", default=None)


def report(phase: str, done: int, total: int, **fields: Any) -> None:
    """Tell the current listener, if any, that ``done`` of ``total`` steps are done."""
    listener = _listener.get()
    if listener is not None:
        listener(ProgressEvent(phase, done, total, fields))


@contextmanager
def listening(listener: Listener) -> Iterator[None]:
    """Send the events reported inside the block (this thread of control) to ``listener``."""
    token = _listener.set(listener)
    try:
        yield
    finally:
        _listener.reset(token)
