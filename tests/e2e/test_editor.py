"""A worker in real headless Chromium against the real app under uvicorn.

The tutorial, then an assignment: drag a waypoint with the gizmo, add and remove a
waypoint, toggle the gripper, play, submit — and the stored demonstration equals
what was edited. Then what must never be lost (a reload, a failed network) and
MTurk's read-only preview.
"""

from __future__ import annotations

import json
from typing import Any

import pytest

from server.harness import LocalPlatform, pass_intro, wait_until
from tests.e2e.conftest import shot
from tests.e2e.driver import (
    TIMEOUT_MS,
    add_and_remove,
    as_rows,
    assert_same_rows,
    canonical_rows,
    do_the_tutorial,
    drag_with_gizmo,
    open_link,
    play,
    select_waypoint,
    set_gripper,
    stored,
    submit_and_wait,
    wait_ready,
    waypoints,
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
    set_gripper(page, 0)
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
    set_gripper(page, 0)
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
    set_gripper(page, 0)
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


def test_a_task_the_session_needs_cannot_be_skipped_and_the_editor_says_why(
    page: Any, short_platform: LocalPlatform
) -> None:
    """A session of one task needs its demonstration (issue 24.5): the skip is refused
    with the reason, the worker goes back to the task, submits it and gets the code."""
    open_link(page, short_platform, "e2e-no-skip")
    pass_intro(page)
    tutorial = wait_ready(page)
    do_the_tutorial(page)
    submit_and_wait(page, tutorial)
    task = wait_ready(page)
    page.get_by_test_id("skip-task").click()
    refused = page.get_by_test_id("skip-refused")
    refused.wait_for(timeout=TIMEOUT_MS)
    assert "cannot skip more" in refused.inner_text() and "at least 1" in refused.inner_text()
    shot(page, "09b-skip-refused")
    page.get_by_test_id("skip-refused-ok").click()
    assert wait_ready(page) == task
    set_gripper(page, 0)
    submit_and_wait(page, task)
    page.get_by_test_id("completion").wait_for(timeout=TIMEOUT_MS)


def test_the_edit_bar_works_from_the_keyboard(page: Any, platform: LocalPlatform) -> None:
    open_link(page, platform, "e2e-keyboard")
    pass_intro(page)
    wait_ready(page)
    select_waypoint(page, 1)
    before = waypoints(page)
    page.keyboard.press("g")  # the gripper's next state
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
    tools = ("play", "add-waypoint", "remove-waypoint", "gripper-open", "undo", "help")
    for testid in (*tools, "manual-step-0", "timeline-waypoint-0", "reset-view", "point-size"):
        assert testid in reached, f"{testid} is not reachable with Tab ({sorted(reached)})"
