"""The viewer in a real browser: Debian's Chromium (Playwright) opens the viser page, picks a
task in the sidebar, and a screenshot shows the cloud and the trajectories.

The screenshot goes to ``test-artifacts/viewer/viewer.png`` (and, with
``ROBOBARISTA_UPDATE_SCREENSHOTS=1``, to ``docs/images/viewer.png`` for the README).
"""

from __future__ import annotations

import os
import shutil
import socket
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from robobarista_core.dataset import Dataset, write_dataset

playwright_api = pytest.importorskip("playwright.sync_api")

ROOT = Path(__file__).resolve().parents[3]
ARTIFACTS = ROOT / "test-artifacts" / "viewer"
CHROMIUM = Path("/usr/bin/chromium")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def running(viewer_dataset: Dataset, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    from robobarista_core.viewer import serve

    folder = tmp_path_factory.mktemp("viewer") / "dataset"
    write_dataset(viewer_dataset, folder)
    server, app = serve(folder, port=_free_port())
    yield server, app
    server.stop()


@pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is not installed")
def test_viewer_selects_a_task_and_shows_cloud_and_trajectories(running: Any) -> None:
    from server.harness import launch_chromium

    server, app = running
    url = f"http://127.0.0.1:{server.get_port()}/"
    wanted = app.entries[3]
    outside: list[str] = []
    with playwright_api.sync_playwright() as p:
        browser = launch_chromium(p)
        try:
            page = browser.new_page(viewport={"width": 1366, "height": 800})
            page.on(
                "request",
                lambda r: (
                    outside.append(r.url)
                    if r.url.split("/")[2].split(":")[0] not in ("127.0.0.1", "localhost")
                    and "://" in r.url
                    else None
                ),
            )
            page.goto(url)
            task = page.get_by_role("combobox").nth(3)  # Fold, Kind, Part label, Task
            task.wait_for(timeout=30_000)
            task.click()
            page.get_by_role("option", name=wanted.title, exact=True).click()
            deadline = time.monotonic() + 20
            while (app.task is None or app.task.key != wanted.key) and time.monotonic() < deadline:
                time.sleep(0.1)
            assert app.task is not None and app.task.key == wanted.key
            # the task's heading reaches the page over the websocket a moment after the choice
            while str(wanted.key) not in page.inner_text("body") and time.monotonic() < deadline:
                time.sleep(0.1)
            assert str(wanted.key) in page.inner_text("body")
            time.sleep(3)  # the cloud and the polylines arrive over the websocket
            for close in page.locator("button.mantine-Notification-closeButton").all():
                close.click()
            ARTIFACTS.mkdir(parents=True, exist_ok=True)
            shot = ARTIFACTS / "viewer.png"
            page.screenshot(path=str(shot))
        finally:
            browser.close()
    assert shot.stat().st_size > 20_000
    assert not outside, outside  # the bundled client fetches nothing from the internet
    if os.environ.get("ROBOBARISTA_UPDATE_SCREENSHOTS"):
        shutil.copy(shot, ROOT / "docs" / "images" / "viewer.png")
