"""Issue 9 in real Chromium: the MTurk flow in a cross-site iframe (a partitioned
session cookie, CSRF, frame-ancestors, one workerId per assignmentId), the worker's
credential out of the page's reach, Swagger UI with no network, and the real
server's 413 for a chunked body over the limit."""

from __future__ import annotations

import html
import http.client
import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlencode, urlsplit

import pytest

from server.harness import LocalPlatform, free_port, pass_intro, wait_until
from tests.e2e.conftest import VIEWPORT, shot
from tests.e2e.driver import TIMEOUT_MS, do_the_tutorial, stored, submit_and_wait, wait_ready

MTURK = {"hitId": "HIT-E2E", "turkSubmitTo": "https://workersandbox.mturk.com"}


class Framer:
    """A marketplace's page on http://localhost:PORT that frames a URL full-size (a
    real HTTP server: the frame is cross-site, 127.0.0.1 inside localhost)."""

    def __init__(self) -> None:
        self.port = free_port()
        self.origin = f"http://localhost:{self.port}"

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                framed = parse_qs(urlsplit(self.path).query).get("frame", [""])[0]
                body = (
                    "<!doctype html><title>HIT</title><body style='margin:0'>"
                    f"<iframe src='{html.escape(framed, quote=True)}' "
                    f"width='{VIEWPORT['width']}' height='{VIEWPORT['height']}' "
                    "style='border:0;display:block'></iframe>"
                ).encode()
                self.send_response(200)
                self.send_header("Content-Type", "text/html")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *_: Any) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", self.port), Handler)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def url(self, framed: str) -> str:
        return f"{self.origin}/hit?{urlencode({'frame': framed})}"

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture(scope="module")
def framer() -> Iterator[Framer]:
    running = Framer()
    yield running
    running.close()


@pytest.fixture(scope="module")
def framed_platform(
    tmp_path_factory: pytest.TempPathFactory, dataset: Path, framer: Framer
) -> Iterator[LocalPlatform]:
    """The platform with the framing page's origin among its frame-ancestors (as the
    marketplaces' worker sites are by default)."""
    settings = {"ROBOBARISTA_FRAME_ANCESTORS": json.dumps([framer.origin])}
    data = tmp_path_factory.mktemp("data-framed")
    with LocalPlatform(dataset=dataset, data_dir=data, settings=settings) as running:
        yield running


class Framed:
    """A frame that the editor helpers can drive like a page (the mouse is the page's:
    the frame sits at the page's top-left corner, full size)."""

    def __init__(self, page: Any, frame: Any) -> None:
        self.mouse = page.mouse
        self._frame = frame

    def __getattr__(self, name: str) -> Any:
        return getattr(self._frame, name)


def _app_frame(page: Any, platform: LocalPlatform) -> Framed:
    def found() -> Any:
        return next((f for f in page.frames if f.url.startswith(platform.base_url)), None)

    wait_until(page, "document.querySelector('iframe') !== null")
    for _ in range(200):
        frame = found()
        if frame is not None:
            return Framed(page, frame)
        page.wait_for_timeout(50)
    raise AssertionError(f"no frame of {platform.base_url}: {[f.url for f in page.frames]}")


def _mturk_link(platform: LocalPlatform, worker: str, assignment: str) -> str:
    query = urlencode({"assignmentId": assignment, "workerId": worker, **MTURK})
    return f"{platform.base_url}/?{query}"


def _sessions_of(platform: LocalPlatform, assignment: str) -> list[tuple[int, int]]:
    rows = platform.query(
        "SELECT id, worker_id FROM sessions WHERE external_session = :a", a=assignment
    )
    return [(int(i), int(w)) for i, w in rows]


@contextmanager
def _framed(
    browser: Any, framer: Framer, platform: LocalPlatform, link: str
) -> Iterator[tuple[Any, Framed]]:
    """A fresh browser (no cookies) on the framer's page around ``link``: (page, frame)."""
    context = browser.new_context(viewport=VIEWPORT)
    try:
        page = context.new_page()
        page.goto(framer.url(link))
        yield page, _app_frame(page, platform)
    finally:
        context.close()


def _no_credential_in_reach(frame: Any) -> None:
    """Nothing a script of the page can read holds the credential (a third-party frame
    may have no storage at all: blocked with third-party cookies)."""
    reach = frame.evaluate(
        "(() => { const read = (f) => { try { return f(); } catch (e) { return String(e); } };"
        " return JSON.stringify({cookie: document.cookie, local: read(() => ({...localStorage})),"
        " session: read(() => ({...sessionStorage}))}); })()"
    )
    assert "robobarista-worker" not in reach and '"token"' not in reach, reach


def test_mturk_in_a_cross_site_frame_keeps_its_session_by_a_partitioned_cookie(
    browser: Any, framed_platform: LocalPlatform, framer: Framer
) -> None:
    link = _mturk_link(framed_platform, "A1FRAMED", "ASSIGN-FRAMED")
    with _framed(browser, framer, framed_platform, link) as (page, frame):
        pass_intro(frame)
        tutorial = wait_ready(frame)
        do_the_tutorial(frame)  # every edit, then a submission that needs the CSRF token
        submit_and_wait(frame, tutorial)
        task = wait_ready(frame)
        assert task != tutorial and len(stored(framed_platform, tutorial)) == 1
        _no_credential_in_reach(frame)
        cookies = [c for c in page.context.cookies() if c["name"] == "__Host-robobarista-worker"]
        assert cookies and cookies[0]["httpOnly"] and cookies[0]["secure"], cookies
        assert cookies[0]["sameSite"] == "None"
        shot(page, "10-mturk-framed")
        page.reload()  # the HIT reopened: the same session, by the partitioned cookie
        assert wait_ready(_app_frame(page, framed_platform)) == task
    assert len(_sessions_of(framed_platform, "ASSIGN-FRAMED")) == 1

    # Another browser with the very same ids has no cookie: a separate session.
    with _framed(browser, framer, framed_platform, link) as (_, frame):
        pass_intro(frame)
        assert wait_ready(frame) not in (tutorial, task)
    sessions = _sessions_of(framed_platform, "ASSIGN-FRAMED")
    assert len(sessions) == 2 and len({worker for _, worker in sessions}) == 2

    # The assignmentId belongs to A1FRAMED: another workerId is refused.
    stranger = _mturk_link(framed_platform, "A2STRANGER", "ASSIGN-FRAMED")
    with _framed(browser, framer, framed_platform, stranger) as (_, frame):
        refused = frame.get_by_test_id("error-page")
        refused.wait_for(timeout=TIMEOUT_MS)
        assert "belongs to another workerId" in refused.inner_text()


def test_a_site_not_among_the_frame_ancestors_cannot_frame_the_editor(
    browser: Any, platform: LocalPlatform, framer: Framer
) -> None:
    """``platform`` lists only the marketplaces' worker sites, not the framer."""
    context = browser.new_context(viewport=VIEWPORT)
    try:
        page = context.new_page()
        blocked: list[str] = []
        page.on(
            "console", lambda m: blocked.append(m.text) if "frame-ancestors" in m.text else None
        )
        page.goto(framer.url(_mturk_link(platform, "A3NOFRAME", "ASSIGN-NOFRAME")))
        wait_until(page, "document.querySelector('iframe') !== null")
        page.wait_for_timeout(1500)
        frames = [f for f in page.frames if f.url.startswith(platform.base_url)]
        assert all(not f.evaluate("!!window.__robobarista") for f in frames)
        assert blocked, "Chromium reported no frame-ancestors refusal"
    finally:
        context.close()
    assert _sessions_of(platform, "ASSIGN-NOFRAME") == []


def test_the_credential_is_an_httponly_cookie_out_of_the_pages_reach(
    page: Any, platform: LocalPlatform
) -> None:
    page.goto(f"{platform.base_url}/?invite={platform.invite('e2e', 'e2e-cookie')}")
    pass_intro(page)
    wait_ready(page)
    _no_credential_in_reach(page)
    cookies = [c for c in page.context.cookies() if c["name"] == "__Host-robobarista-worker"]
    assert len(cookies) == 1
    assert cookies[0]["httpOnly"] and cookies[0]["secure"] and cookies[0]["sameSite"] == "Strict"


def test_swagger_ui_renders_with_no_network(browser: Any, platform: LocalPlatform) -> None:
    context = browser.new_context(viewport=VIEWPORT)
    outside: list[str] = []

    def only_the_app(route: Any) -> None:
        if route.request.url.startswith(platform.base_url):
            route.continue_()
        else:
            outside.append(route.request.url)
            route.abort()

    try:
        context.route("**/*", only_the_app)
        page = context.new_page()
        violations: list[str] = []
        page.on(
            "console",
            lambda m: violations.append(m.text) if "Content Security Policy" in m.text else None,
        )
        page.goto(f"{platform.base_url}/docs")
        page.locator(".opblock").first.wait_for(timeout=TIMEOUT_MS)
        operations = page.locator(".opblock").count()
        assert operations >= 10, operations
        assert "/api/v1/sessions" in page.locator(".opblock-summary-path").all_inner_texts()
        shot(page, "11-docs-offline")
    finally:
        context.close()
    assert outside == [], outside
    assert violations == [], violations


def test_the_real_server_answers_413_to_a_chunked_body_over_the_limit(
    platform: LocalPlatform,
) -> None:
    host, port = platform.base_url.removeprefix("http://").split(":")
    connection = http.client.HTTPConnection(host, int(port), timeout=60)
    connection.putrequest("POST", "/api/v1/sessions")
    connection.putheader("Content-Type", "application/json")
    connection.putheader("Transfer-Encoding", "chunked")
    connection.endheaders()
    chunk = b" " * (1 << 20)
    try:
        for _ in range(50):  # 50 MB, if the server lets it in
            connection.send(b"%x\r\n%s\r\n" % (len(chunk), chunk))
        connection.send(b"0\r\n\r\n")
    except (BrokenPipeError, ConnectionResetError):
        pass  # refused before the end: the answer is already there
    response = connection.getresponse()
    body = response.read().decode()
    connection.close()
    assert response.status == 413, body
    assert "request body over" in body
