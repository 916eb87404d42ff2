"""A worker in real headless Chromium against the real app under uvicorn.

The tutorial, then an assignment: drag a waypoint with the gizmo, add and remove a
waypoint, toggle the gripper, play, submit — and the stored demonstration equals
what was edited. Then what must never be lost (a reload, a failed network) and
MTurk's read-only preview.
"""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from robobarista_core.trajectory import Trajectory, Waypoint
from server.harness import LocalPlatform, pass_intro, wait_until
from server.services.trajectories import trajectory_rows
from tests.e2e.conftest import shot

GRIPPER_CODES = {"open": 0, "closed": 1, "holding": 2}
TIMEOUT_MS = 60_000


# -- driving the editor -------------------------------------------------------------------------
def open_link(page: Any, platform: LocalPlatform, participant: str) -> None:
    """Open the participant's personal invite link."""
    page.goto(f"{platform.base_url}/?invite={platform.invite('e2e', participant)}")


def wait_ready(page: Any) -> int:
    """Wait until the editor is interactive; the open assignment's id."""
    wait_until(
        page,
        "window.__robobarista && window.__robobarista.ready && "
        "window.__robobarista.assignmentId() !== null",
        timeout_ms=TIMEOUT_MS,
    )
    return int(page.evaluate("window.__robobarista.assignmentId()"))


def waypoints(page: Any) -> list[dict[str, Any]]:
    return list(
        page.evaluate(
            "window.__robobarista.model().waypoints.map(w => "
            "({gripper: w.gripper, translation: [...w.translation], rotation: [...w.rotation]}))"
        )
    )


def screen_of(page: Any, kind: str, index: int | None = None) -> tuple[float, float]:
    point = page.evaluate(f"window.__robobarista.screenOf({json.dumps(kind)}, {index or 0})")
    assert point is not None, f"{kind} is not on the screen"
    return float(point["x"]), float(point["y"])


def drag(page: Any, start: tuple[float, float], by: tuple[float, float]) -> None:
    page.mouse.move(*start)
    page.mouse.down()
    page.mouse.move(start[0] + by[0] / 2, start[1] + by[1] / 2, steps=5)
    page.mouse.move(start[0] + by[0], start[1] + by[1], steps=5)
    page.mouse.up()


def orbit(page: Any) -> None:
    box = page.get_by_test_id("viewer").bounding_box()
    drag(page, (box["x"] + 40, box["y"] + 40), (120, 30))


def select_waypoint(page: Any, index: int) -> None:
    page.get_by_test_id(f"timeline-waypoint-{index}").click()
    wait_until(page, f"window.__robobarista.model().selected === {index}")


def drag_with_gizmo(page: Any, index: int) -> None:
    """Select waypoint ``index`` and drag the gizmo's x arrow; its position must change."""
    select_waypoint(page, index)
    before = waypoints(page)[index]
    drag(page, screen_of(page, "gizmo-x"), (70, 0))
    after = waypoints(page)[index]
    assert after["translation"] != before["translation"], "the gizmo drag moved nothing"
    assert after["gripper"] == before["gripper"]
    turned = [abs(a - b) for a, b in zip(after["rotation"], before["rotation"], strict=True)]
    assert max(turned) < 1e-6, "a translate drag turned the gripper"  # renormalised only


def add_and_remove(page: Any) -> None:
    count = len(waypoints(page))
    samples = page.locator("[data-testid^='timeline-sample-']")
    assert samples.count() > 0, "no interpolated points on the timeline"
    samples.nth(samples.count() // 2).click()
    page.get_by_test_id("add-waypoint").click()
    assert len(waypoints(page)) == count + 1
    added = page.evaluate("window.__robobarista.model().selected")
    assert added is not None
    page.get_by_test_id("remove-waypoint").click()
    assert len(waypoints(page)) == count


def toggle_gripper(page: Any, index: int) -> None:
    select_waypoint(page, index)
    before = waypoints(page)[index]["gripper"]
    page.get_by_test_id("toggle-gripper").click()
    after = waypoints(page)[index]["gripper"]
    assert after != before
    assert page.get_by_test_id(f"timeline-waypoint-{index}").get_attribute("data-gripper") == after


def play(page: Any) -> None:
    page.evaluate("window.__robobarista.model().setPlayhead(0)")
    frames = int(page.evaluate("window.__robobarista.framesRendered"))
    page.get_by_test_id("play").click()
    assert page.get_by_test_id("play").get_attribute("aria-pressed") == "true"
    wait_until(page, "window.__robobarista.model().playhead > 0.2", timeout_ms=TIMEOUT_MS)
    assert int(page.evaluate("window.__robobarista.framesRendered")) > frames
    page.get_by_test_id("play").click()  # pause
    assert page.get_by_test_id("play").get_attribute("aria-pressed") == "false"


def do_the_tutorial(page: Any) -> None:
    """Every basic move once; the checklist must tick each and allow submitting."""
    orbit(page)
    drag_with_gizmo(page, 1)
    add_and_remove(page)
    toggle_gripper(page, 1)
    play(page)
    for move in ("orbit", "select", "drag", "add", "remove", "toggle", "play"):
        item = page.get_by_test_id(f"tutorial-item-{move}")
        assert item.get_attribute("data-done") == "true", f"the tutorial did not see {move!r}"
    assert page.get_by_test_id("submit").is_enabled()


def submit_and_wait(page: Any, assignment: int) -> None:
    page.get_by_test_id("submit").click()
    wait_until(
        page,
        f"window.__robobarista.assignmentId() !== {assignment} || "
        "document.querySelector('[data-testid=completion]') !== null",
        timeout_ms=TIMEOUT_MS,
    )


# -- reading what was stored ------------------------------------------------------------------
def stored(platform: LocalPlatform, assignment: int) -> list[dict[str, Any]]:
    """Every crowd demonstration of an assignment: idempotency key and waypoint rows."""
    rows = platform.query(
        "SELECT idempotency_key, waypoints FROM crowd_demonstrations WHERE assignment_id = :a",
        a=assignment,
    )
    return [
        {"key": key, "rows": json.loads(rows) if isinstance(rows, str) else rows}
        for key, rows in rows
    ]


def as_rows(edited: list[dict[str, Any]]) -> list[list[float]]:
    return [[GRIPPER_CODES[w["gripper"]], *w["translation"], *w["rotation"]] for w in edited]


def canonical_rows(edited: list[dict[str, Any]]) -> list[list[float]]:
    """The edited waypoints as the platform keeps every trajectory: where the gripper
    changes while the pose moves, the change happens at the earlier pose, held."""
    trajectory = Trajectory.from_waypoints(
        Waypoint.make(w["gripper"], w["translation"], w["rotation"]) for w in edited
    )
    return [[float(v) for v in row] for row in trajectory_rows(trajectory)]


def assert_same_rows(got: list[list[float]], want: list[list[float]]) -> None:
    assert len(got) == len(want), f"{len(got)} waypoints stored, {len(want)} edited"
    for i, (g, w) in enumerate(zip(got, want, strict=True)):
        assert g[0] == w[0], f"waypoint {i}: gripper {g[0]} stored, {w[0]} edited"
        assert all(math.isclose(a, b, abs_tol=1e-9) for a, b in zip(g[1:], w[1:], strict=True)), (
            f"waypoint {i}: {g} stored, {w} edited"
        )


# -- the tests ----------------------------------------------------------------------------------
def test_worker_tutorial_then_an_edited_assignment_is_stored_as_edited(
    page: Any, platform: LocalPlatform
) -> None:
    open_link(page, platform, "e2e-main")
    shot(page, "01-intro")
    pass_intro(page)
    tutorial = wait_ready(page)
    checklist = page.get_by_test_id("tutorial-checklist")
    assert checklist.is_visible()
    shot(page, "02-tutorial")

    assert page.get_by_test_id("submit").is_disabled()  # until every move is done
    do_the_tutorial(page)
    shot(page, "03-tutorial-done")
    submit_and_wait(page, tutorial)

    task = wait_ready(page)
    assert task != tutorial
    assert "1 of" in page.get_by_test_id("progress").inner_text()
    seeded = waypoints(page)
    drag_with_gizmo(page, 1)
    shot(page, "04-gizmo-drag")
    add_and_remove(page)
    toggle_gripper(page, 0)
    play(page)
    edited = waypoints(page)
    assert edited != seeded
    body = page.evaluate("window.__robobarista.model().demonstration('probe-key-0', 1).waypoints")
    shot(page, "05-edited")
    submit_and_wait(page, task)

    records = stored(platform, task)
    assert len(records) == 1, records
    assert_same_rows(as_rows(body), as_rows(edited))  # what is sent is what was edited
    assert_same_rows(records[0]["rows"], canonical_rows(edited))
    assert len(stored(platform, tutorial)) == 1


def test_work_in_progress_survives_a_reload(page: Any, platform: LocalPlatform) -> None:
    open_link(page, platform, "e2e-reload")
    pass_intro(page)
    assignment = wait_ready(page)
    drag_with_gizmo(page, 1)
    toggle_gripper(page, 0)
    edited = waypoints(page)
    page.reload()
    assert wait_ready(page) == assignment
    assert waypoints(page) == edited
    assert page.evaluate("window.__robobarista.model().canUndo")


def test_a_failed_submission_is_shown_and_retried_with_the_same_key(
    page: Any, platform: LocalPlatform
) -> None:
    open_link(page, platform, "e2e-network")
    pass_intro(page)
    assignment = wait_ready(page)  # the tutorial: its submission is the first one
    do_the_tutorial(page)
    keys: list[str] = []
    failures = {"left": 2}

    def flaky(route: Any) -> None:
        keys.append(json.loads(route.request.post_data)["idempotency_key"])
        if failures["left"] > 0:
            failures["left"] -= 1
            route.abort("connectionreset")
        else:
            route.continue_()

    page.route("**/api/v1/assignments/*/demonstration", flaky)
    page.get_by_test_id("submit").click()
    page.get_by_test_id("error-banner").wait_for(timeout=TIMEOUT_MS)
    shot(page, "06-network-error")
    wait_until(
        page, f"window.__robobarista.assignmentId() !== {assignment}", timeout_ms=2 * TIMEOUT_MS
    )
    assert len(keys) >= 3 and len(set(keys)) == 1, keys
    records = stored(platform, assignment)
    assert len(records) == 1 and records[0]["key"] == keys[0]


def test_mturk_preview_shows_the_task_read_only(page: Any, platform: LocalPlatform) -> None:
    page.goto(
        f"{platform.base_url}/?assignmentId=ASSIGNMENT_ID_NOT_AVAILABLE&hitId=HIT1"
        "&turkSubmitTo=https://workersandbox.mturk.com"
    )
    page.get_by_test_id("preview-banner").wait_for(timeout=TIMEOUT_MS)
    assert page.get_by_test_id("submit").is_disabled()
    assert page.get_by_test_id("add-waypoint").is_disabled()
    shot(page, "07-preview")


@pytest.mark.parametrize("width", [1366])
def test_editor_fits_a_laptop_screen(page: Any, platform: LocalPlatform, width: int) -> None:
    open_link(page, platform, "e2e-layout")
    pass_intro(page)
    wait_ready(page)
    for testid in ("edit-bar", "timeline", "submit", "progress", "viewer", "help"):
        box = page.get_by_test_id(testid).bounding_box()
        assert box is not None, f"{testid} is not shown"
        assert box["x"] >= 0 and box["x"] + box["width"] <= width + 1, f"{testid} overflows"
        assert box["y"] >= 0 and box["y"] + box["height"] <= 769, f"{testid} is below the fold"
    page.keyboard.press("?")
    page.get_by_test_id("help-overlay").wait_for(timeout=TIMEOUT_MS)
    assert "undo" in page.get_by_test_id("help-overlay").inner_text().lower()
    shot(page, "08-help")


def test_the_session_ends_with_the_completion_code(
    page: Any, short_platform: LocalPlatform
) -> None:
    open_link(page, short_platform, "e2e-complete")
    pass_intro(page)
    tutorial = wait_ready(page)
    do_the_tutorial(page)
    submit_and_wait(page, tutorial)
    task = wait_ready(page)
    assert "1 of 1" in page.get_by_test_id("progress").inner_text()
    toggle_gripper(page, 0)
    submit_and_wait(page, task)
    page.get_by_test_id("completion").wait_for(timeout=TIMEOUT_MS)
    code = page.get_by_test_id("completion-code").inner_text().strip()
    shot(page, "09-completion")
    ((stored_code, status),) = short_platform.query(
        "SELECT s.completion_code, s.status FROM sessions s "
        "JOIN workers w ON w.id = s.worker_id WHERE w.external_id LIKE :who",
        who="%:e2e-complete",
    )
    assert code == stored_code and status == "completed"


def test_the_edit_bar_works_from_the_keyboard(page: Any, platform: LocalPlatform) -> None:
    open_link(page, platform, "e2e-keyboard")
    pass_intro(page)
    wait_ready(page)
    select_waypoint(page, 1)
    before = waypoints(page)
    page.keyboard.press("g")  # toggle the gripper
    assert waypoints(page)[1]["gripper"] != before[1]["gripper"]
    page.keyboard.press("Control+z")
    assert waypoints(page) == before
    page.keyboard.press("Control+Shift+z")
    assert waypoints(page)[1]["gripper"] != before[1]["gripper"]
    page.keyboard.press("ArrowRight")
    assert page.evaluate("window.__robobarista.model().selected") == 2
    reached = set()
    for _ in range(60):  # the panels and every enabled tool are reachable with Tab
        page.keyboard.press("Tab")
        reached.add(page.evaluate("document.activeElement?.dataset?.testid ?? ''"))
    tools = ("play", "add-waypoint", "remove-waypoint", "toggle-gripper", "undo", "help")
    for testid in (*tools, "manual-step-0", "timeline-waypoint-0", "reset-view", "point-size"):
        assert testid in reached, f"{testid} is not reachable with Tab ({sorted(reached)})"
