"""First render of each admin page in headless Chromium, on the default demo data.

    python benchmarks/admin_load.py [--runs 3]

Starts the real platform (``robobarista serve --demo``: the default synthetic set, 116
objects, 1225 crowd demonstrations; uvicorn on 127.0.0.1) and Debian's Chromium
(SwiftShader WebGL, no GPU). Each run opens ``/admin/`` in a fresh browser context (cold
cache), signs in, then opens every page once, in the order of the navigation (plus an
object's labelling page and a task's overlay, both 3D): a page's first render is the
time from its route to the moment it has its data and has drawn (3D pages: their first
frame), as ``window.__admin`` reports it (``readyAt - routedAt``). The quality pages pay
for their DTW-MT on the first visit of the first run (the server's cache is empty).

Baseline, same browser, same server: the cold load of the login page (navigation start
to the sign-in form), which fetches the same scripts; each page's time is also given as a
ratio to it. Target: every page under 2 s. The LAST line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import urllib.request
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from server.harness import LocalPlatform, launch_chromium, wait_until  # noqa: E402

PASSWORD = "benchmark-admin-password"
VIEWPORT = {"width": 1366, "height": 768}
#: (route, page name): the navigation's pages, an object's labelling page, a task.
PAGES = [
    ("objects", "objects"),
    ("objects/{object}", "object"),
    ("quality", "quality"),
    ("quality/tasks/{task}", "task"),
    ("workers", "workers"),
    ("folds", "folds"),
    ("jobs", "jobs"),
    ("models", "models"),
    ("studies", "studies"),
    ("studies/{study}", "study"),
    ("expert/{task}", "expert"),
    ("export", "export"),
    ("accounts", "accounts"),
    ("api-keys", "api-keys"),
    ("audit", "audit"),
]


def _ready(page: Any, name: str, timeout_ms: float) -> None:
    wait_until(
        page,
        f"window.__admin && window.__admin.page === {json.dumps(name)} && window.__admin.ready",
        timeout_ms=timeout_ms,
    )


def make_study(base: str, tasks: int = 40) -> str:
    """A study of the demo data's first ``tasks`` tasks with an invite and a Prolific link
    (through the API), for the studies pages to show; its id."""

    def call(method: str, path: str, body: object, token: str | None = None) -> Any:
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if token:
            headers["Authorization"] = f"Bearer {token}"
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(f"{base}/api/v1{path}", data, headers, method=method)
        with urllib.request.urlopen(request, timeout=120) as response:
            return json.loads(response.read())

    token = call("POST", "/admin/login", {"username": "admin", "password": PASSWORD})
    token = token["access_token"]
    steps = [t["step_id"] for t in call("GET", "/admin/quality/tasks", None, token)["data"]]
    body = {"name": "benchmark", "tasks": [{"step_id": s} for s in steps[1 : tasks + 1]]}
    study = call("POST", "/admin/studies", body, token)
    for kind in ("invite", "prolific"):
        call("POST", f"/admin/studies/{study['id']}/links", {"kind": kind}, token)
    return str(study["id"])


def one_run(browser: Any, base: str, timeout_ms: float, study: str) -> dict[str, float]:
    context = browser.new_context(viewport=VIEWPORT)
    try:
        page = context.new_page()
        page.goto(f"{base}/admin/")
        page.get_by_test_id("login").wait_for(timeout=timeout_ms)
        login_ms = float(page.evaluate("performance.now()"))  # since navigation start
        page.get_by_test_id("login-username").fill("admin")
        page.get_by_test_id("login-password").fill(PASSWORD)
        page.get_by_test_id("login-submit").click()
        _ready(page, "objects", timeout_ms)
        object_id = page.locator("[data-testid^='objects-row-']").first.get_attribute("data-testid")
        ids = {"object": str(object_id).rsplit("-", 1)[1], "study": study}
        times = {"login_page": login_ms}
        for route, name in PAGES:
            page.evaluate(f"location.hash = {json.dumps('#/' + route.format(**ids))}")
            _ready(page, name, timeout_ms)
            times[name] = float(page.evaluate("window.__admin.readyAt - window.__admin.routedAt"))
            if name == "quality":
                row = page.locator("[data-testid^='tasks-row-']").first.get_attribute("data-testid")
                ids["task"] = str(row).rsplit("-", 1)[1]
        return times
    finally:
        context.close()


def main(argv: list[str] | None = None) -> int:
    from playwright.sync_api import sync_playwright

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="cold first visits to time")
    parser.add_argument("--timeout-s", type=float, default=120)
    args = parser.parse_args(argv)
    timeout_ms = args.timeout_s * 1000
    settings = {"ROBOBARISTA_FIRST_ADMIN_PASSWORD": PASSWORD}
    with sync_playwright() as playwright:
        browser = launch_chromium(playwright)
        try:
            with LocalPlatform(demo=True, settings=settings) as platform:
                study = make_study(platform.base_url)
                runs = [
                    one_run(browser, platform.base_url, timeout_ms, study) for _ in range(args.runs)
                ]
        finally:
            browser.close()

    names = ["login_page"] + [name for _, name in PAGES]
    base = statistics.median(r["login_page"] for r in runs)
    print(f"{'page':<12} {'median ms':>10} {'max ms':>8} {'first run ms':>13} {'× login':>8}")
    summary: dict[str, Any] = {}
    for name in names:
        values = [r[name] for r in runs]
        m = statistics.median(values)
        print(f"{name:<12} {m:10.0f} {max(values):8.0f} {values[0]:13.0f} {m / base:8.1f}")
        summary[f"{name}_ms"] = round(m, 1)
        summary[f"{name}_ms_max"] = round(max(values), 1)
    worst = max(statistics.median(r[name] for r in runs) for _, name in PAGES)
    ok = worst < 2000
    print(f"baseline: the login page's cold load, {base:.0f} ms")
    print("target: every page's first render under 2000 ms (median):", "met" if ok else "NOT met")
    print(
        json.dumps(
            {
                **summary,
                "worst_page_ms": round(worst, 1),
                "baseline_login_ms": round(base, 1),
                "runs": args.runs,
            }
        )
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
