"""The background worker (``robobarista worker``): claims jobs and runs their handlers.

Job kinds are pluggable: a handler is a function of a :class:`JobContext`, registered
for its kind with :func:`job_handler` in one of :data:`HANDLER_MODULES` (``retrain`` and
``evaluate`` live in :mod:`server.services.retraining`, the admin dashboard's
``scene.segment`` in :mod:`server.services.scenes`). A handler reports through
``context.progress`` (:class:`Progress`: phase, percent, fold, epoch, message) and
returns the job's result (JSON).

While a job runs, a heartbeat thread renews its lease and writes its progress; it
notices when an admin cancels the job or when the claim was lost (the lease expired
and another worker took the job), and the next progress report then stops the
handler (:class:`JobStopped`). The core's learning code reports its epochs and folds
(:mod:`robobarista_core.learning.progress`); ``progress.listen(start, end)`` maps them
into a span of the job's percent. On SIGTERM (or Ctrl-C) the worker releases the
current job at its next progress report (back to the queue, the attempt not counted)
and exits; a second signal ends it at once.
"""

from __future__ import annotations

import importlib
import os
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from types import FrameType
from typing import Any, Literal, Protocol

from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from robobarista_core.learning.progress import Listener, ProgressEvent, listening
from server.blobstore import BlobStore
from server.config import Settings
from server.db import make_engine, make_session_factory
from server.services import jobs
from server.services.jobs import Claim

#: Modules that register job handlers; the worker imports them all.
HANDLER_MODULES: tuple[str, ...] = ("server.services.retraining", "server.services.scenes")

StopReason = Literal["cancelled", "stopping", "lost"]


class JobStopped(Exception):  # noqa: N818  (an outcome, not an error)
    """The running job must stop: cancelled by an admin, the worker is shutting down,
    or the claim was lost. Raised at the handler's next progress report."""

    def __init__(self, reason: StopReason) -> None:
        super().__init__(reason)
        self.reason = reason


class Progress(Protocol):
    """What a job handler reports through; every call may raise :class:`JobStopped`."""

    def update(
        self, *, phase: str | None = None, percent: float | None = None, **detail: Any
    ) -> None:
        """Set the phase, the job's percent (0..100) and details (``fold``, ``epoch``,
        ``epochs``, ``model``, ``message``)."""

    def listen(self, start: float, end: float) -> Any:
        """A context manager: the core's progress events inside it (fits, epochs) move
        the percent from ``start`` to ``end``."""

    def check(self) -> None:
        """Raise :class:`JobStopped` when the job must stop."""


@dataclass
class JobContext:
    """What a handler gets: its job, the settings, database sessions, blobs, progress."""

    claim: Claim
    settings: Settings
    sessions: sessionmaker[Session]
    blobs: BlobStore
    progress: Progress
    log: Callable[[str], None]

    @property
    def job_id(self) -> int:
        return self.claim.job_id

    @property
    def payload(self) -> dict[str, Any]:
        return self.claim.payload


JobHandler = Callable[[JobContext], dict[str, Any] | None]
_HANDLERS: dict[str, JobHandler] = {}


def job_handler(kind: str) -> Callable[[JobHandler], JobHandler]:
    """Decorator: ``handler`` runs the jobs of ``kind``."""

    def register(handler: JobHandler) -> JobHandler:
        if kind in _HANDLERS and _HANDLERS[kind] is not handler:
            raise RuntimeError(f"two handlers for job kind {kind!r}")
        _HANDLERS[kind] = handler
        return handler

    return register


def job_handlers() -> dict[str, JobHandler]:
    """Every registered handler by kind (importing :data:`HANDLER_MODULES`)."""
    for module in HANDLER_MODULES:
        importlib.import_module(module)
    return dict(_HANDLERS)


#: Work an idle worker does between its looks for jobs (e.g. enqueue a retrain that time
#: made due): given the settings and a session factory, it returns what it did, or None.
IdleTask = Callable[[Settings, "sessionmaker[Session]"], str | None]
_IDLE_TASKS: list[IdleTask] = []


def idle_task(task: IdleTask) -> IdleTask:
    """Decorator: an idle worker runs ``task`` (see :data:`IdleTask`) at most once every
    ``worker_idle_s`` (in a module of :data:`HANDLER_MODULES`)."""
    if task not in _IDLE_TASKS:
        _IDLE_TASKS.append(task)
    return task


class JobProgress:
    """The progress of the running job, shared by the handler and the heartbeat thread."""

    def __init__(self, log: Callable[[str], None] | None = None) -> None:
        self._lock = threading.Lock()
        self._state: dict[str, Any] = {"percent": 0.0}
        self._version = 0
        self._logged: tuple[str | None, int] = (None, -1)
        self._stop: StopReason | None = None
        self._log = log

    def update(
        self, *, phase: str | None = None, percent: float | None = None, **detail: Any
    ) -> None:
        with self._lock:
            if phase is not None and phase != self._state.get("phase"):
                for key in ("fold", "epoch", "epochs", "model", "step", "steps"):
                    self._state.pop(key, None)
                self._state["phase"] = phase
            elif percent is not None:  # within a phase the percent only goes up
                percent = max(percent, self._state["percent"])
            if percent is not None:
                self._state["percent"] = round(max(0.0, min(100.0, percent)), 1)
            self._state.update({k: v for k, v in detail.items() if v is not None})
            self._version += 1
            current = (self._state.get("phase"), int(self._state["percent"]) // 10)
            say = self._log is not None and current != self._logged
            self._logged = current if say else self._logged
            state = dict(self._state)
        if say and self._log is not None:
            details = ", ".join(
                f"{k} {state[k]}" for k in ("fold", "model", "epoch", "message") if k in state
            )
            suffix = f" ({details})" if details else ""
            self._log(f"{state.get('phase')} {state['percent']:.0f} %{suffix}")
        self.check()

    def listen(self, start: float, end: float) -> Any:
        return listening(self._listener(start, end))

    def _listener(self, start: float, end: float) -> Listener:
        outer = {"done": 0, "total": 1}

        def on_event(event: ProgressEvent) -> None:
            if event.phase == "fit":
                outer.update(done=event.done, total=max(event.total, 1))
                inner = 0.0
                detail = {"fold": event.fields.get("fold"), "model": event.fields.get("model")}
                detail |= {"step": event.done, "steps": event.total}
            elif event.phase == "epoch":
                inner = event.fraction
                detail = {"epoch": event.done, "epochs": event.total}
            else:
                self.check()
                return
            fraction = min(1.0, (outer["done"] + inner) / outer["total"])
            self.update(percent=start + (end - start) * fraction, **detail)

        return on_event

    def snapshot(self) -> tuple[int, dict[str, Any]]:
        with self._lock:
            return self._version, dict(self._state)

    def stop(self, reason: StopReason) -> None:
        with self._lock:
            if self._stop is None:
                self._stop = reason

    def check(self) -> None:
        with self._lock:
            reason = self._stop
        if reason is not None:
            raise JobStopped(reason)


class _Heartbeat(threading.Thread):
    """Renews the lease every ``heartbeat_s`` and writes progress when it changed (at
    most every ``min(1 s, heartbeat_s)``); tells the progress when the job must stop."""

    def __init__(
        self,
        claim: Claim,
        progress: JobProgress,
        sessions: sessionmaker[Session],
        settings: Settings,
        log: Callable[[str], None],
    ) -> None:
        super().__init__(name=f"heartbeat-job-{claim.job_id}", daemon=True)
        self.claim, self.progress, self.sessions = claim, progress, sessions
        self.settings, self.log = settings, log
        self.done = threading.Event()

    def run(self) -> None:
        interval = min(1.0, self.settings.job_heartbeat_s)
        written, last = -1, time.monotonic()
        while not self.done.wait(interval):
            version, state = self.progress.snapshot()
            if version == written and time.monotonic() - last < self.settings.job_heartbeat_s:
                continue
            try:
                with self.sessions() as db:
                    outcome = jobs.heartbeat(
                        db=db, claim=self.claim, lease_s=self.settings.job_lease_s, progress=state
                    )
            except Exception as error:  # the database is away: try again next tick
                self.log(f"heartbeat failed ({type(error).__name__}: {error}); retrying")
                continue
            written, last = version, time.monotonic()
            if outcome == "cancel":
                self.progress.stop("cancelled")
            elif outcome == "lost":
                self.progress.stop("lost")


class Worker:
    """Claims jobs one at a time and runs them (see the module docstring)."""

    def __init__(
        self,
        settings: Settings,
        name: str | None = None,
        *,
        sessions: sessionmaker[Session] | None = None,
        log: Callable[[str], None] | None = None,
    ) -> None:
        self.settings = settings
        self.name = name or f"{socket.gethostname()}:{os.getpid()}"
        #: The engine this worker made for itself (none when given ``sessions``), closed
        #: when :meth:`run` ends.
        self._own_engine: Engine | None = None
        if sessions is None:
            self._own_engine = make_engine(settings.sqlalchemy_url, pool_size=2, max_overflow=2)
            sessions = make_session_factory(self._own_engine)
        self.sessions = sessions
        self.blobs = BlobStore(settings.blob_path)
        self.handlers = job_handlers()
        self._print = log or (lambda line: print(line, file=sys.stderr, flush=True))
        self.stopping = threading.Event()
        self._current: JobProgress | None = None
        self._next_idle = 0.0

    def log(self, message: str) -> None:
        self._print(f"worker {self.name}: {message}")

    # -- stopping ----------------------------------------------------------------------
    def stop(self) -> None:
        """Finish soon: release the running job at its next progress report, then exit."""
        self.stopping.set()
        if self._current is not None:
            self._current.stop("stopping")

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        self.log(f"{signal.Signals(signum).name}: releasing the current job and stopping")
        signal.signal(signum, signal.SIG_DFL)  # a second signal ends the process at once
        self.stop()

    # -- the loop ----------------------------------------------------------------------
    def run(self, *, once: bool = False) -> int:
        """Claim and run jobs until stopped (``once``: until none is left). Exit status 0."""
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, self._on_signal)
            signal.signal(signal.SIGINT, self._on_signal)
        try:
            self._loop(once=once)
        finally:
            if self._own_engine is not None:
                self._own_engine.dispose()  # its pooled connections closed, not left to gc
        self.log("stopped")
        return 0

    def _loop(self, *, once: bool) -> None:
        kinds = set(self.handlers)
        self.log(f"started; job kinds {', '.join(sorted(kinds))}")
        while not self.stopping.is_set():
            try:
                with self.sessions() as db:
                    claim = jobs.claim_next_job(
                        db=db, worker_name=self.name, lease_s=self.settings.job_lease_s, kinds=kinds
                    )
            except Exception as error:  # the database is away: wait and try again
                self.log(f"cannot claim a job ({type(error).__name__}: {error}); retrying")
                claim = None
            if claim is None:
                if once:
                    break
                self._idle()
                self.stopping.wait(self.settings.worker_poll_s)
                continue
            self.run_job(claim)

    def _idle(self) -> None:
        """Run the idle tasks, at most once every ``worker_idle_s``."""
        now = time.monotonic()
        if now < self._next_idle:
            return
        self._next_idle = now + self.settings.worker_idle_s
        for task in _IDLE_TASKS:
            try:
                done = task(self.settings, self.sessions)
            except Exception as error:  # the database is away: try again next time
                self.log(f"idle task {task.__name__} failed ({type(error).__name__}: {error})")
                continue
            if done:
                self.log(done)

    def run_job(self, claim: Claim) -> None:
        """Run one claimed job to its end: succeeded, failed, cancelled or released."""
        handler = self.handlers[claim.kind]
        where = f"job {claim.job_id} ({claim.kind}, attempt {claim.attempt})"
        self.log(f"claimed {where}")
        progress = JobProgress(log=lambda line: self.log(f"job {claim.job_id}: {line}"))
        self._current = progress
        if self.stopping.is_set():
            progress.stop("stopping")
        beat = _Heartbeat(claim, progress, self.sessions, self.settings, self.log)
        beat.start()
        context = JobContext(claim, self.settings, self.sessions, self.blobs, progress, self.log)
        outcome: dict[str, Any] = {}
        try:
            outcome = {"result": handler(context) or {}}
        except JobStopped as stopped:
            outcome = {"stopped": stopped.reason}
        except Exception as error:
            self.log(f"{where} failed:\n{traceback.format_exc()}")
            outcome = {"error": f"{type(error).__name__}: {error}"}
        finally:
            beat.done.set()
            beat.join()
            self._current = None
        self._record(claim, where, outcome, progress.snapshot()[1])

    def _record(
        self, claim: Claim, where: str, outcome: dict[str, Any], progress: dict[str, Any]
    ) -> None:
        try:
            with self.sessions() as db:
                stopped = outcome.get("stopped")
                if stopped == "lost":
                    self.log(f"{where}: lost its lease to another worker; its result dropped")
                elif stopped == "stopping":
                    jobs.release_job(db=db, claim=claim, reason=f"released by {self.name}")
                    self.log(f"{where} released to the queue")
                elif stopped == "cancelled":
                    jobs.finish_job(
                        db=db, claim=claim, status="cancelled", error="cancelled", progress=progress
                    )
                    self.log(f"{where} cancelled")
                elif "error" in outcome:
                    jobs.finish_job(db=db, claim=claim, error=outcome["error"], progress=progress)
                else:
                    done = {**progress, "phase": "done", "percent": 100.0}
                    jobs.finish_job(db=db, claim=claim, result=outcome["result"], progress=done)
                    self.log(f"{where} succeeded: {outcome['result']}")
        except Exception as error:  # lost meanwhile, or the database is away
            self.log(f"{where}: its end could not be recorded ({type(error).__name__}: {error})")
