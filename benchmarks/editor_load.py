"""First render of the editor in headless Chromium, and the bytes it costs on the wire.

Starts the real platform (``robobarista serve --demo``: the default synthetic set,
uvicorn on 127.0.0.1) and Debian's Chromium (SwiftShader WebGL, no GPU). Each run
opens a worker's entry link in a fresh browser context (cold cache, first visit)
and reads ``performance.mark("robobarista:first-render")``, which the editor sets
right after the first frame that shows the assignment's scene: the time from
navigation start to that frame; then ``robobarista:scene-complete``, once the finer level
of detail is drawn too. The bytes are the encoded (on-the-wire) sizes of every response
until then, and of the scene's levels alone (both of them).

Baseline, same browser, same server: the same built page opened without an entry
link, which loads the same scripts and stops at its first paint with a message;
``first_render_ms`` is also given as a ratio to it.

The default scene is a whole appliance in its surroundings (the synthetic generator's
appliance body, its parts and its support, scanned from one to three viewpoints and
stitched: 30k-300k points). It travels in levels of detail, as gzip-compressed binary PLY:
the editor fetches the coarsest (4k points) and draws it at once, then the finest that
keeps the two under 1 MB together (60k points by default) and draws that instead; the
target part's own points come whole with the assignment (up to ``part_max_points``), so
the part stays at full density however far the appliance is thinned. The default set's
scene sizes are read from the platform's database.

Second part, smoothness: the tutorial of the default platform (the scene as a worker gets
it), then a second platform serving a small synthetic set with a level that holds the
whole scan (``ROBOBARISTA_SCENE_LOD_POINTS=[4000, 16000, 60000, 300000]``, the editor
opened with ``detail=full``: every point of the appliance). Each is orbited by a scripted
mouse drag and played back, once with the adaptive point budget (thinned while moving,
whole at rest) and once drawing every point every frame. Frame times are the deltas
between the viewer's own rendered frames (their requestAnimationFrame timestamps, from
``window.__robobarista.frameLog()``); ``*_ratio_default`` = full-scene fps / default fps.

Software WebGL (SwiftShader on the machine's CPU cores) is a worst case: a laptop GPU
draws 300k points far faster; the budget then grows to the whole cloud.

The table goes to stdout; the LAST line is one JSON object (``first_render_ms``,
``scene_complete_ms``, ``scene_bytes``, ``scene_points``, ``orbit_fps``, ``orbit_fps_full``,
...). Targets: first render under 2 s, the scene's levels under 1 MB on the wire, whole
appliances (>= 30k points in the default set's scenes), the full level drawn whole at rest.

    python benchmarks/editor_load.py [--runs 5] [--motion-s 4]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from robobarista_core.dataset.format import write_dataset
from robobarista_core.synth import SynthConfig, generate
from server.harness import LocalPlatform, launch_chromium, pass_intro, wait_until

FIRST_RENDER = "robobarista:first-render"
SCENE_COMPLETE = "robobarista:scene-complete"
FULL_LEVELS = json.dumps([4_000, 16_000, 60_000, 300_000])
WHOLE_APPLIANCE_POINTS = 30_000
VIEWPORT = {"width": 1366, "height": 768}
READY = "window.__robobarista && window.__robobarista.ready"


def _encoded_sizes(page: Any) -> dict[str, int]:
    """Encoded body sizes (bytes on the wire, before decompression) of every response."""
    entries = page.evaluate(
        "[...performance.getEntriesByType('navigation'), ...performance.getEntriesByType("
        "'resource')].map(e => [e.name, e.encodedBodySize])"
    )
    return {str(name): int(size) for name, size in entries}


def first_render(browser: Any, url: str, timeout_ms: float) -> dict[str, float]:
    context = browser.new_context(viewport=VIEWPORT)
    try:
        page = context.new_page()
        page.goto(url)
        wait_until(
            page,
            f"performance.getEntriesByName({FIRST_RENDER!r}).length > 0",
            timeout_ms=timeout_ms,
        )
        ms = float(page.evaluate(f"performance.getEntriesByName({FIRST_RENDER!r})[0].startTime"))
        first = sum(v for k, v in _encoded_sizes(page).items() if "scene.ply" in k)
        wait_until(
            page,
            f"performance.getEntriesByName({SCENE_COMPLETE!r}).length > 0",
            timeout_ms=timeout_ms,
        )
        complete = float(
            page.evaluate(f"performance.getEntriesByName({SCENE_COMPLETE!r})[0].startTime")
        )
        sizes = _encoded_sizes(page)
        scene = sum(v for k, v in sizes.items() if "scene.ply" in k)
        return {
            "ms": ms,
            "complete_ms": complete,
            "first_scene_bytes": first,
            "scene_bytes": scene,
            "total_bytes": sum(sizes.values()),
        }
    finally:
        context.close()


def baseline(browser: Any, url: str) -> float:
    """Milliseconds from navigation to the first contentful paint of the page alone."""
    context = browser.new_context(viewport=VIEWPORT)
    try:
        page = context.new_page()
        page.goto(url, wait_until="load")
        wait_until(
            page,
            "performance.getEntriesByName('first-contentful-paint').length > 0",
            timeout_ms=30_000,
        )
        return float(
            page.evaluate("performance.getEntriesByName('first-contentful-paint')[0].startTime")
        )
    finally:
        context.close()


# -- smoothness --------------------------------------------------------------------------
def _frames(page: Any, since: float, until: float) -> list[dict[str, Any]]:
    log = page.evaluate("window.__robobarista.frameLog()")
    return [f for f in log if since <= f["at"] <= until]


def frame_stats(frames: list[dict[str, Any]]) -> dict[str, float]:
    """p50/p95 of the time between consecutive rendered frames, fps and points drawn."""
    deltas = [b["at"] - a["at"] for a, b in itertools.pairwise(frames)]
    if not deltas:
        return {"frames": len(frames), "p50_ms": math.nan, "p95_ms": math.nan, "fps": 0.0}
    span = frames[-1]["at"] - frames[0]["at"]
    return {
        "frames": len(frames),
        "p50_ms": float(np.percentile(deltas, 50)),
        "p95_ms": float(np.percentile(deltas, 95)),
        "fps": 1000 * len(deltas) / span if span > 0 else 0.0,
        "points": float(statistics.median(f["points"] for f in frames)),
    }


def _now(page: Any) -> float:
    return float(page.evaluate("performance.now()"))


def orbit(page: Any, seconds: float) -> dict[str, float]:
    """Drag the view round in circles for ``seconds``; the frames drawn meanwhile."""
    box = page.get_by_test_id("viewer").bounding_box()
    cx, cy = box["x"] + 80, box["y"] + box["height"] / 2
    page.mouse.move(cx + 40, cy)
    page.mouse.down()
    since, step, end = _now(page), 0, time.monotonic() + seconds
    while time.monotonic() < end:
        step += 1
        angle = step * 0.15
        page.mouse.move(cx + 40 * math.cos(angle), cy + 25 * math.sin(angle))
    until = _now(page)
    page.mouse.up()
    return frame_stats(_frames(page, since, until))


def playback(page: Any, seconds: float) -> dict[str, float]:
    """Play the trajectory from the start for ``seconds`` (or to its end)."""
    page.evaluate("window.__robobarista.model().setPlayhead(0)")
    page.wait_for_timeout(400)
    since = _now(page)
    page.get_by_test_id("play").click()
    end = time.monotonic() + seconds
    while (
        time.monotonic() < end
        and page.get_by_test_id("play").get_attribute("aria-pressed") == "true"
    ):
        page.wait_for_timeout(100)
    until = _now(page)
    if page.get_by_test_id("play").get_attribute("aria-pressed") == "true":
        page.get_by_test_id("play").click()
    return frame_stats(_frames(page, since, until))


def at_rest(page: Any) -> dict[str, Any]:
    """Once the view has settled: the last frame and whether it drew the whole cloud."""
    page.wait_for_timeout(1500)
    log = page.evaluate("window.__robobarista.frameLog()")
    points = int(page.evaluate("window.__robobarista.scenePoints()"))
    last = log[-1] if log else {"points": 0, "moving": True}
    return {"points": int(last["points"]), "whole": int(last["points"]) == points}


def motion(browser: Any, url: str, seconds: float, timeout_ms: float) -> dict[str, Any]:
    """Orbit and playback frame times of the tutorial at ``url``, adaptive and drawing all."""
    context = browser.new_context(viewport=VIEWPORT)
    try:
        page = context.new_page()
        page.goto(url)
        pass_intro(page, timeout_ms)
        wait_until(page, READY, timeout_ms=timeout_ms)
        wait_until(page, "window.__robobarista.sceneComplete", timeout_ms=timeout_ms)
        out: dict[str, Any] = {
            "points": int(page.evaluate("window.__robobarista.scenePoints()")),
            "first_render_ms": float(
                page.evaluate(f"performance.getEntriesByName({FIRST_RENDER!r})[0].startTime")
            ),
        }
        for mode, adaptive in (("adaptive", True), ("all", False)):
            page.evaluate(f"window.__robobarista.adaptive = {json.dumps(adaptive)}")
            out[f"orbit_{mode}"] = orbit(page, seconds)
            out[f"rest_{mode}"] = at_rest(page)
            out[f"play_{mode}"] = playback(page, seconds)
            out[f"rest_after_play_{mode}"] = at_rest(page)
        page.evaluate("window.__robobarista.adaptive = true")
        return out
    finally:
        context.close()


def _motion_table(name: str, m: dict[str, Any]) -> None:
    print(f"{name}: {m['points']} scene points, first render {m['first_render_ms']:.0f} ms")
    print(f"  {'':18} {'fps':>6} {'p50 ms':>8} {'p95 ms':>8} {'points drawn':>13} {'frames':>7}")
    for key in ("orbit_adaptive", "orbit_all", "play_adaptive", "play_all"):
        r = m[key]
        print(
            f"  {key:18} {r['fps']:6.1f} {r['p50_ms']:8.1f} {r['p95_ms']:8.1f} "
            f"{r.get('points', 0):13.0f} {r['frames']:7d}"
        )
    print(
        f"  at rest after orbit / playback: whole cloud {m['rest_adaptive']['whole']}"
        f" / {m['rest_after_play_adaptive']['whole']}"
    )


def full_scene(browser: Any, seconds: float, timeout_ms: float) -> dict[str, Any]:
    """The motion measurement of a whole appliance scan loaded whole (``detail=full``)."""
    with tempfile.TemporaryDirectory(prefix="robobarista-full-") as tmp:
        dataset = write_dataset(generate(SynthConfig(objects=2, folds=1, seed=1)), Path(tmp) / "s")
        settings = {"ROBOBARISTA_SCENE_LOD_POINTS": FULL_LEVELS}
        with LocalPlatform(dataset=dataset, settings=settings) as platform:
            link = f"{platform.base_url}/?invite={platform.invite('editor-full')}"
            return motion(browser, f"{link}&detail=full", seconds, timeout_ms)


def _summary(default: dict[str, Any], full: dict[str, Any]) -> dict[str, Any]:
    """The motion keys of the JSON line: the default scene's, the full scene's, their ratio."""
    out: dict[str, Any] = {
        "scene_points": default["points"],
        "points_full": full["points"],
        "first_render_ms_full": round(full["first_render_ms"], 1),
    }
    for key, name in (("orbit_adaptive", "orbit"), ("play_adaptive", "play")):
        for m, suffix in ((default, ""), (full, "_full")):
            out[f"{name}_fps{suffix}"] = round(m[key]["fps"], 1)
            out[f"{name}_frame_ms_p50{suffix}"] = round(m[key]["p50_ms"], 1)
            out[f"{name}_frame_ms_p95{suffix}"] = round(m[key]["p95_ms"], 1)
            out[f"{name}_points_drawn{suffix}"] = int(m[key].get("points", 0))
        fps = default[key]["fps"]
        out[f"{name}_fps_ratio_default"] = round(full[key]["fps"] / fps, 2) if fps else None
    for key, name in (("orbit_all", "orbit"), ("play_all", "play")):
        out[f"{name}_all_points_fps"] = round(default[key]["fps"], 1)
        out[f"{name}_all_points_fps_full"] = round(full[key]["fps"], 1)
    out["whole_at_rest"] = bool(
        default["rest_adaptive"]["whole"] and default["rest_after_play_adaptive"]["whole"]
    )
    out["whole_at_rest_full"] = bool(
        full["rest_adaptive"]["whole"] and full["rest_after_play_adaptive"]["whole"]
    )
    return out


def main(argv: list[str] | None = None) -> int:
    from playwright.sync_api import sync_playwright

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="cold first visits to time")
    parser.add_argument("--timeout-s", type=float, default=60)
    parser.add_argument("--motion-s", type=float, default=4, help="seconds of orbit, of play")
    args = parser.parse_args(argv)
    timeout_ms = args.timeout_s * 1000

    with sync_playwright() as playwright:
        browser = launch_chromium(playwright)
        try:
            with LocalPlatform(demo=True) as platform:
                # a plain invite: each cold context (no cookie) is a new worker
                link = f"{platform.base_url}/?invite={platform.invite('editor-load')}"
                baseline(browser, f"{platform.base_url}/")  # warm-up: the browser's own start
                runs = [first_render(browser, link, timeout_ms) for _ in range(args.runs)]
                base = statistics.median(
                    baseline(browser, f"{platform.base_url}/") for _ in range(args.runs)
                )
                default = motion(browser, link, args.motion_s, timeout_ms)
                ((smallest, largest, mean),) = platform.query(
                    "SELECT min(n_points), max(n_points), avg(n_points) FROM scenes"
                )
            full = full_scene(browser, args.motion_s, timeout_ms)
        finally:
            browser.close()

    ms = [r["ms"] for r in runs]
    median = statistics.median(ms)
    scene = int(statistics.median(r["scene_bytes"] for r in runs))
    total = int(statistics.median(r["total_bytes"] for r in runs))
    complete = statistics.median(r["complete_ms"] for r in runs)
    first_scene = int(statistics.median(r["first_scene_bytes"] for r in runs))
    print(
        f"{'run':>4} {'first render ms':>16} {'fine level ms':>14} {'coarse bytes':>13}"
        f" {'scene bytes':>12} {'all bytes':>10}"
    )
    for i, r in enumerate(runs):
        print(
            f"{i:4d} {r['ms']:16.0f} {r['complete_ms']:14.0f} {int(r['first_scene_bytes']):13d}"
            f" {int(r['scene_bytes']):12d} {int(r['total_bytes']):10d}"
        )
    print(f"baseline (page alone, first paint): {base:.0f} ms; first render {median / base:.1f}×")
    print(
        f"default set: scenes of {smallest}-{largest} points (mean {float(mean):.0f}); "
        f"the editor loads {default['points']} of its tutorial's"
    )
    _motion_table("default scene (levels of detail)", default)
    _motion_table("whole scan (detail=full)", full)
    ok = (
        median < 2000
        and scene < 1_000_000
        and smallest >= WHOLE_APPLIANCE_POINTS
        and full["rest_adaptive"]["whole"]
    )
    print(
        "targets: first render < 2000 ms, scene < 1 MB on the wire, whole appliances"
        f" (>= {WHOLE_APPLIANCE_POINTS} points), the full level drawn whole at rest:",
        "met" if ok else "NOT met",
    )
    print(
        json.dumps(
            {
                "first_render_ms": round(median, 1),
                "first_render_ms_max": round(max(ms), 1),
                "scene_complete_ms": round(complete, 1),
                "first_scene_bytes": first_scene,
                "scene_bytes": scene,
                "total_bytes": total,
                "baseline_first_paint_ms": round(base, 1),
                "ratio_to_baseline": round(median / base, 2),
                "runs": args.runs,
                "scene_points_min": int(smallest),
                "scene_points_max": int(largest),
                **_summary(default, full),
            }
        )
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
