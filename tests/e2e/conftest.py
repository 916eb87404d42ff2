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


@pytest.fixture(scope="session")
def short_platform(
    tmp_path_factory: pytest.TempPathFactory, dataset: Path
) -> Iterator[LocalPlatform]:
    """Sessions of the tutorial and one assignment, to reach the completion page."""
    settings = {"ROBOBARISTA_ASSIGNMENTS_PER_SESSION": "1"}
    data = tmp_path_factory.mktemp("data-short")
    with LocalPlatform(dataset=dataset, data_dir=data, settings=settings) as running:
        yield running


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = launch_chromium(playwright)
        yield chromium
        chromium.close()


@pytest.fixture
def page(browser: Any, request: pytest.FixtureRequest) -> Iterator[Any]:
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    # The editor works under the app's CSP (no inline script or style, no eval).
    violations: list[str] = []
    page.on(
        "console",
        lambda m: violations.append(m.text) if "Content Security Policy" in m.text else None,
    )
    yield page
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{request.node.name}-last.png"))
    context.close()
    assert not errors, f"uncaught errors in the page: {errors}"
    assert not violations, f"Content Security Policy violations: {violations}"


def shot(page: Any, name: str) -> Path:
    """Save a screenshot as a test artefact."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    page.screenshot(path=str(path))
    return path
