"""End-to-end fixtures: the real platform under uvicorn, Debian's Chromium through Playwright.

The editor must be built (``./scripts/test`` and ``./scripts/start`` build it into
``webapp/dist``). Screenshots go to ``test-artifacts/e2e/``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from robobarista_core.dataset.format import write_dataset
from robobarista_core.synth import SynthConfig, generate
from server.config import Settings
from server.harness import ROOT, LocalPlatform, launch_chromium

ARTIFACTS = ROOT / "test-artifacts" / "e2e"
VIEWPORT = {"width": 1366, "height": 768}
#: short_platform's workspace half-extent (metres).
TIGHT_WORKSPACE_M = 0.45


@pytest.fixture(scope="session")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if not (Settings().webapp_dir / "index.html").is_file():
        pytest.fail("the editor is not built: run ./scripts/test (it runs npm run build)")
    folder = tmp_path_factory.mktemp("dataset") / "synthetic"
    write_dataset(generate(SynthConfig(objects=8, seed=1)), folder)
    return folder


@pytest.fixture(scope="session")
def platform(tmp_path_factory: pytest.TempPathFactory, dataset: Path) -> Iterator[LocalPlatform]:
    """Sessions of 10 assignments, as deployed."""
    with LocalPlatform(dataset=dataset, data_dir=tmp_path_factory.mktemp("data")) as running:
        yield running


def _short_platform(
    tmp_path_factory: pytest.TempPathFactory, dataset: Path
) -> Iterator[LocalPlatform]:
    settings = {
        "ROBOBARISTA_ASSIGNMENTS_PER_SESSION": "1",
        "ROBOBARISTA_WORKSPACE_HALF_EXTENT_M": str(TIGHT_WORKSPACE_M),
    }
    data = tmp_path_factory.mktemp("data-short")
    with LocalPlatform(dataset=dataset, data_dir=data, settings=settings) as running:
        yield running


@pytest.fixture(scope="session")
def short_platform(
    tmp_path_factory: pytest.TempPathFactory, dataset: Path
) -> Iterator[LocalPlatform]:
    """Sessions of the tutorial and one assignment, to reach the completion page; a
    workspace of ±0.45 m around the part (the data's trajectories stay within 0.39 m),
    so that a drag reaches its edge."""
    yield from _short_platform(tmp_path_factory, dataset)


@pytest.fixture()
def fresh_short_platform(
    tmp_path_factory: pytest.TempPathFactory, dataset: Path
) -> Iterator[LocalPlatform]:
    """``short_platform`` new for one test, whose first session is always the same one
    (the seed trajectory a session starts from depends on the sessions before it)."""
    yield from _short_platform(tmp_path_factory, dataset)


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = launch_chromium(playwright)
        yield chromium
        chromium.close()


class Watched:
    """Browser contexts whose pages' uncaught errors and CSP violations are collected."""

    def __init__(self, browser: Any) -> None:
        self.browser = browser
        self.contexts: list[Any] = []
        self.errors: list[str] = []
        self.violations: list[str] = []

    def context(self, **options: Any) -> Any:
        """A new context (a browser of its own: ``storage_state`` to reopen one)."""
        context = self.browser.new_context(viewport=VIEWPORT, **options)
        context.on("page", self.watch)
        self.contexts.append(context)
        return context

    def watch(self, page: Any) -> None:
        page.on("pageerror", lambda error: self.errors.append(str(error)))
        # The editor works under the app's CSP (no inline script or style, no eval).
        page.on("console", self._console)

    def _console(self, message: Any) -> None:
        if "Content Security Policy" in message.text:
            self.violations.append(message.text)

    def close(self) -> None:
        for context in self.contexts:
            context.close()
        assert not self.errors, f"uncaught errors in the page: {self.errors}"
        assert not self.violations, f"Content Security Policy violations: {self.violations}"


@pytest.fixture
def watched(browser: Any) -> Iterator[Watched]:
    """New browser contexts on demand, checked like ``page``'s when the test ends."""
    contexts = Watched(browser)
    yield contexts
    contexts.close()


@pytest.fixture
def page(watched: Watched, request: pytest.FixtureRequest) -> Iterator[Any]:
    page = watched.context().new_page()
    yield page
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{request.node.name}-last.png"))


def shot(page: Any, name: str) -> Path:
    """Save a screenshot as a test artefact."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    page.screenshot(path=str(path))
    return path
