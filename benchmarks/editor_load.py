"""First render of the editor in headless Chromium, and the bytes it costs on the wire.

Starts the real platform (``robobarista serve --demo``: the default synthetic set,
uvicorn on 127.0.0.1) and Debian's Chromium (SwiftShader WebGL, no GPU). Each run
opens a worker's entry link in a fresh browser context (cold cache, first visit)
and reads ``performance.mark("robobarista:first-render")``, which the editor sets
right after the first frame that shows the assignment's scene: the time from
navigation start to that frame. The bytes are the encoded (on-the-wire) sizes of
every response until then, and of the scene alone.

Baseline, same browser, same server: the same built page opened without an entry
link, which loads the same scripts and stops at its first paint with a message;
``first_render_ms`` is also given as a ratio to it.

The table goes to stdout; the LAST line is one JSON object (``first_render_ms``,
``scene_bytes``, ...). Targets: first render under 2 s, scene under 1 MB.

    python benchmarks/editor_load.py [--runs 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from typing import Any

from server.harness import LocalPlatform, launch_chromium

FIRST_RENDER = "robobarista:first-render"


def _encoded_sizes(page: Any) -> dict[str, int]:
    """Encoded body sizes (bytes on the wire, before decompression) of every response."""
    entries = page.evaluate(
        "[...performance.getEntriesByType('navigation'), ...performance.getEntriesByType("
        "'resource')].map(e => [e.name, e.encodedBodySize])"
    )
    return {str(name): int(size) for name, size in entries}


def first_render(browser: Any, url: str, timeout_ms: float) -> dict[str, float]:
    context = browser.new_context(viewport={"width": 1366, "height": 768})
    try:
        page = context.new_page()
        page.goto(url)
        page.wait_for_function(
            f"performance.getEntriesByName({FIRST_RENDER!r}).length > 0", timeout=timeout_ms
        )
        ms = float(page.evaluate(f"performance.getEntriesByName({FIRST_RENDER!r})[0].startTime"))
        sizes = _encoded_sizes(page)
        scene = sum(v for k, v in sizes.items() if "scene.ply" in k)
        return {"ms": ms, "scene_bytes": scene, "total_bytes": sum(sizes.values())}
    finally:
        context.close()


def baseline(browser: Any, url: str) -> float:
    """Milliseconds from navigation to the first contentful paint of the page alone."""
    context = browser.new_context(viewport={"width": 1366, "height": 768})
    try:
        page = context.new_page()
        page.goto(url, wait_until="load")
        page.wait_for_function(
            "performance.getEntriesByName('first-contentful-paint').length > 0", timeout=30_000
        )
        return float(
            page.evaluate("performance.getEntriesByName('first-contentful-paint')[0].startTime")
        )
    finally:
        context.close()


def main(argv: list[str] | None = None) -> int:
    from playwright.sync_api import sync_playwright

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="cold first visits to time")
    parser.add_argument("--timeout-s", type=float, default=60)
    args = parser.parse_args(argv)

    with LocalPlatform(demo=True) as platform, sync_playwright() as playwright:
        browser = launch_chromium(playwright)
        try:
            invite = platform.invite("editor-load")
            baseline(browser, f"{platform.base_url}/")  # warm-up: the browser's own start
            runs = [
                first_render(
                    browser,
                    f"{platform.base_url}/?invite={invite}&participant=load-{i}",
                    args.timeout_s * 1000,
                )
                for i in range(args.runs)
            ]
            base = statistics.median(
                baseline(browser, f"{platform.base_url}/") for _ in range(args.runs)
            )
        finally:
            browser.close()

    ms = [r["ms"] for r in runs]
    median = statistics.median(ms)
    scene = int(statistics.median(r["scene_bytes"] for r in runs))
    total = int(statistics.median(r["total_bytes"] for r in runs))
    print(f"{'run':>4} {'first render ms':>16} {'scene bytes':>12} {'all bytes':>10}")
    for i, r in enumerate(runs):
        print(f"{i:4d} {r['ms']:16.0f} {int(r['scene_bytes']):12d} {int(r['total_bytes']):10d}")
    print(f"baseline (page alone, first paint): {base:.0f} ms; first render {median / base:.1f}×")
    ok = median < 2000 and scene < 1_000_000
    print("targets: first render < 2000 ms, scene < 1 MB:", "met" if ok else "NOT met")
    print(
        json.dumps(
            {
                "first_render_ms": round(median, 1),
                "first_render_ms_max": round(max(ms), 1),
                "scene_bytes": scene,
                "total_bytes": total,
                "baseline_first_paint_ms": round(base, 1),
                "ratio_to_baseline": round(median / base, 2),
                "runs": args.runs,
            }
        )
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
