"""The real platform in a child process, and Debian's Chromium to drive it.

The shared harness of the end-to-end tests and the benchmarks: ``LocalPlatform``
runs ``robobarista serve`` (uvicorn, one process) on a free 127.0.0.1 port with a
throw-away data folder (and SQLite, or the database at ``database_url``), after
``robobarista db import`` of a dataset folder or with ``--demo``, and ``robobarista
worker`` processes beside it; ``launch_chromium`` starts /usr/bin/chromium headless
through Playwright (never a downloaded browser); ``pass_intro`` gets a page past the
editor's intro.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
#: Headless Chromium without a GPU (WebGL through SwiftShader), no network of its own.
CHROMIUM_ARGS = (
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)
COMMAND = (sys.executable, "-m", "robobarista_core.cli")


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class LocalPlatform:
    """``robobarista serve`` on 127.0.0.1 in a child process, healthy on entry.

    ``dataset``: a Robobarista-format folder to import first; else ``demo`` imports
    the default synthetic set. ``settings``: more ``ROBOBARISTA_*`` variables.
    ``database_url``: the database (default: SQLite in the data folder). ``workers``:
    names of ``robobarista worker`` processes to start once the server is healthy
    (more with :meth:`start_worker`); ``serve_args``: more options of ``serve``. The
    server's log goes to ``log_path`` (default: in the data folder), each worker's to
    ``worker-NAME.log`` there.
    """

    def __init__(
        self,
        *,
        dataset: Path | None = None,
        demo: bool = False,
        settings: Mapping[str, str] | None = None,
        data_dir: Path | None = None,
        log_path: Path | None = None,
        database_url: str | None = None,
        workers: tuple[str, ...] = (),
        serve_args: tuple[str, ...] = (),
        startup_timeout_s: float = 180,
    ) -> None:
        self._tmp = None if data_dir else tempfile.TemporaryDirectory(prefix="robobarista-")
        self.data_dir = data_dir or Path(self._tmp.name)  # type: ignore[union-attr]
        self.database_url = database_url or f"sqlite:///{self.data_dir / 'robobarista.sqlite3'}"
        self.env = {
            **os.environ,
            "ROBOBARISTA_DATA_DIR": str(self.data_dir),
            "ROBOBARISTA_ENVIRONMENT": "development",
            "ROBOBARISTA_DATABASE_URL": self.database_url,
            # the drivers sign in by this name (an install's default is owner-<random>)
            "ROBOBARISTA_FIRST_ADMIN_USERNAME": "admin",
            **(settings or {}),
        }
        self.worker_names = workers
        self.serve_args = serve_args
        self.workers: dict[str, subprocess.Popen[bytes]] = {}
        self._worker_logs: dict[str, IO[bytes]] = {}
        self.dataset, self.demo = dataset, demo
        self.log_path = log_path or self.data_dir / "server.log"
        self.startup_timeout_s = startup_timeout_s
        self.port = free_port()
        self.base_url = f"http://127.0.0.1:{self.port}"
        self._server: subprocess.Popen[bytes] | None = None
        self._log: IO[bytes] | None = None
        self._cpu_of_killed = 0.0

    def run(self, *args: str) -> str:
        """Run one ``robobarista`` command with this platform's settings; its stdout."""
        done = subprocess.run(
            [*COMMAND, *args], check=False, cwd=ROOT, env=self.env, capture_output=True, text=True
        )
        if done.returncode != 0:
            raise RuntimeError(f"robobarista {' '.join(args)} failed: {done.stderr.strip()}")
        return done.stdout.strip()

    def personal_invites(self, study: str, participants: Sequence[str]) -> list[str]:
        """Personal invite codes for ``participants``, signed here with the platform's key
        (the one kept in its data folder, or the one its settings set): as fast as
        ``robobarista invite`` is slow for hundreds."""
        from pydantic import SecretStr

        from server.config import Settings
        from server.security import make_invite

        key = self.env.get("ROBOBARISTA_SECRET_KEY")
        settings = Settings(
            environment="development",
            data_dir=self.data_dir,
            secret_key=None if key is None else SecretStr(key),
        )
        return [make_invite(settings=settings, study=study, participant=p) for p in participants]

    def query(self, sql: str, **params: Any) -> list[Any]:
        """The rows of one SQL query on the platform's database, read directly (checks of
        what was stored)."""
        import sqlalchemy as sa

        engine = sa.create_engine(self.database_url)
        try:
            with engine.connect() as connection:
                return list(connection.execute(sa.text(sql), params).all())
        finally:
            engine.dispose()

    def invite(self, study: str, participant: str | None = None) -> str:
        """The code of an invite link for ``study``: personal with ``participant``."""
        return self.run("invite", study, *(["--participant", participant] if participant else []))

    def __enter__(self) -> LocalPlatform:
        if self.dataset is not None:
            self.run("db", "import", str(self.dataset))
        self._log = self.log_path.open("wb")
        try:
            self._start()
            for name in self.worker_names:
                self.start_worker(name)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def start_worker(self, name: str) -> subprocess.Popen[bytes]:
        """``robobarista worker --name NAME`` with this platform's settings."""
        log = self._worker_logs.get(name) or (self.data_dir / f"worker-{name}.log").open("ab")
        self._worker_logs[name] = log
        self.workers[name] = subprocess.Popen(
            [*COMMAND, "worker", "--name", name],
            cwd=ROOT,
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        return self.workers[name]

    def signal_worker(self, name: str, signum: int = signal.SIGKILL) -> int:
        """Send ``signum`` to a worker and wait for it to end; its exit status."""
        process = self.workers.pop(name)
        process.send_signal(signum)
        return process.wait(timeout=120)

    def worker_log(self, name: str) -> str:
        path = self.data_dir / f"worker-{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def _start(self) -> None:
        assert self._log is not None
        serve = ["serve", "--port", str(self.port), *(["--demo"] if self.demo else [])]
        serve += self.serve_args
        self._server = subprocess.Popen(
            [*COMMAND, *serve], cwd=ROOT, env=self.env, stdout=self._log, stderr=subprocess.STDOUT
        )
        self._wait_healthy()

    def kill(self) -> None:
        """``kill -9`` the server (no clean-up of any kind), and wait for it to be gone."""
        assert self._server is not None
        self._cpu_of_killed += _cpu_seconds(self._server.pid)
        self._server.kill()
        self._server.wait()

    def cpu_seconds(self) -> float:
        """CPU time (user + system) the server has used, killed processes included: a cost
        per request that other load on the machine hardly changes (Linux ``/proc``)."""
        assert self._server is not None
        return self._cpu_of_killed + _cpu_seconds(self._server.pid)

    def restart(self) -> None:
        """Serve again on the same data folder and port (after :meth:`kill`); healthy."""
        assert self._server is not None and self._server.poll() is not None
        self._start()

    def _wait_healthy(self) -> None:
        assert self._server is not None
        deadline = time.monotonic() + self.startup_timeout_s
        while time.monotonic() < deadline:
            if self._server.poll() is not None:
                raise RuntimeError(
                    f"the server exited with {self._server.returncode}:\n{self.log_tail()}"
                )
            try:
                with urllib.request.urlopen(f"{self.base_url}/api/v1/utils/health", timeout=2):
                    return
            except (urllib.error.URLError, OSError):
                pass
            time.sleep(0.2)
        raise RuntimeError(f"not healthy within {self.startup_timeout_s:.0f} s:\n{self.log_tail()}")

    def log_tail(self, lines: int = 30) -> str:
        if not self.log_path.exists():
            return ""
        return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])

    def __exit__(
        self,
        _type: type[BaseException] | None,
        _value: BaseException | None,
        _traceback: TracebackType | None,
    ) -> None:
        for process in self.workers.values():
            process.terminate()
        for process in self.workers.values():
            try:
                process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        self.workers.clear()
        for log in self._worker_logs.values():
            log.close()
        self._worker_logs.clear()
        if self._server is not None:
            self._server.terminate()
            try:
                self._server.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self._server.kill()
                self._server.wait()
            self._server = None
        if self._log is not None:
            self._log.close()
            self._log = None
        if self._tmp is not None:
            self._tmp.cleanup()


#: The header in which the benchmarks' clients name their address (their "proxy" is the
#: loopback peer, which the platform trusts: ``ROBOBARISTA_FORWARDED_HEADER``).
FORWARDED_HEADER = "X-Forwarded-For"


def simulated_address(index: int, network: int = 0) -> str:
    """A distinct client address for simulated client ``index``, in the benchmarking
    range 198.18.0.0/15 (RFC 2544): it only ever travels in ``FORWARDED_HEADER``, no
    packet goes there. ``network`` 0..1 keeps two populations apart."""
    return f"198.{18 + network}.{index // 250}.{index % 250 + 1}"


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def launch_chromium(playwright: Any, **options: Any) -> Any:
    """Debian's headless Chromium through Playwright's ``chromium.launch``."""
    if not CHROMIUM.exists():
        raise RuntimeError(f"{CHROMIUM} not found: install the Debian package 'chromium'")
    return playwright.chromium.launch(
        executable_path=str(CHROMIUM), headless=True, args=list(CHROMIUM_ARGS), **options
    )


def wait_until(page: Any, expression: str, timeout_ms: float = 60_000) -> Any:
    """Poll a JavaScript expression in a Playwright page (or frame) until it is truthy;
    its value. Playwright's ``wait_for_function`` evaluates its predicate with ``eval``
    inside the page, which the app's CSP (no 'unsafe-eval') forbids; ``evaluate`` runs
    through the DevTools protocol, which the CSP does not govern."""
    deadline = time.monotonic() + timeout_ms / 1000
    while True:
        value = page.evaluate(expression)
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"not true within {timeout_ms / 1000:.0f} s: {expression}")
        time.sleep(0.05)


def pass_intro(page: Any, timeout_ms: float = 60_000) -> None:
    """Step a Playwright page through the editor's intro: "Next" until "Start the tutorial".

    Clicks whichever of the two is shown, so it cannot race the cards' transitions.
    """
    page.get_by_test_id("intro").wait_for(timeout=timeout_ms)
    button = page.get_by_test_id("intro-start").or_(page.get_by_test_id("intro-next"))
    for _ in range(10):
        shown = button.locator("visible=true").first
        shown.wait_for(timeout=timeout_ms)
        which = shown.get_attribute("data-testid")
        shown.click()
        if which == "intro-start":
            break
    page.get_by_test_id("intro").wait_for(state="detached", timeout=timeout_ms)
