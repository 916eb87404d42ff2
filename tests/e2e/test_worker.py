"""What a crowd worker sees and does (issue 12): one test per problem found by trying the
editor as a new worker would, at 1366×768 in Chromium.

1. the scene is the whole appliance, in quiet tones, the part highlighted and in view;
2. a plain invite link is the same worker in a new tab and in a reopened browser;
3. the timeline holds still while the worker edits;
4. the gripper's three states are offered and explained; coincident waypoints take turns;
5. at the workspace limit the gizmo stays on the waypoint, and a notice says why;
6. a bad link gets one clear page; removing stops at two waypoints;
7. checks before submitting warn, are recorded, and a task can be skipped or reported;
8. everything fits the screen; banners lie over the view; errors name the waypoint.
"""

from __future__ import annotations

import itertools
import json
import math
import re
import time
from typing import Any

from server.api.cookies import WORKER_COOKIE
from server.harness import LocalPlatform, pass_intro, wait_until
from tests.e2e.conftest import TIGHT_WORKSPACE_M, Watched, shot
from tests.e2e.driver import (
    TIMEOUT_MS,
    centre_x,
    drag,
    drag_with_gizmo,
    longest_arrow,
    marker_boxes,
    screen_of,
    select_waypoint,
    selected,
    set_gripper,
    stored,
    submit_and_wait,
    submit_tutorial,
    toast,
    wait_next,
    wait_ready,
    wait_scene_complete,
    waypoints,
)


def enter(page: Any, platform: LocalPlatform, participant: str) -> str:
    """Open a personal invite link, past the intro, until the tutorial is ready; its code."""
    code = platform.invite("e2e", participant)
    page.goto(f"{platform.base_url}/?invite={code}")
    pass_intro(page)
    wait_ready(page)
    return code


def hook(page: Any, name: str) -> Any:
    return page.evaluate(f"window.__robobarista.{name}()")


def playhead_x(page: Any) -> float:
    box = page.locator(".playhead").bounding_box()
    return float(box["x"] + box["width"] / 2)


def marker_centres(page: Any) -> list[float]:
    return [b["x"] + b["width"] / 2 for b in marker_boxes(page)]


def assert_markers_apart(page: Any) -> None:
    boxes = marker_boxes(page)
    for a, b in itertools.pairwise(boxes):
        assert a["x"] + a["width"] <= b["x"] + 0.5, f"markers overlap: {a} {b}"


# -- 1 ------------------------------------------------------------------------------------------
def check_scene(page: Any) -> None:
    wait_scene_complete(page)
    points = int(page.evaluate("window.__robobarista.scenePoints()"))
    assert points >= 30_000, f"{points} scene points: not a whole appliance"
    colours = hook(page, "colours")
    assert colours["restSaturation"] < 0.08, colours  # the appliance in neutral tones
    assert colours["highlighted"] > 0 and colours["highlighted"] >= 0.5 * colours["region"], colours
    framing = hook(page, "framing")
    canvas, part = framing["canvas"], framing["part"]
    assert canvas["left"] <= part["left"] < part["right"] <= canvas["right"], framing
    assert canvas["top"] <= part["top"] < part["bottom"] <= canvas["bottom"], framing
    assert framing["gripperOverPart"] < 0.1, framing  # the gripper does not hide the part
    assert framing["contextInView"] > 0.9, framing  # the appliance around it is in view


def test_p1_the_whole_appliance_in_quiet_tones_the_part_highlighted_and_in_view(
    page: Any, platform: LocalPlatform
) -> None:
    levels: list[str] = []
    page.on("request", lambda r: levels.append(r.url) if "scene.ply" in r.url else None)
    code = enter(page, platform, "p1-scene")
    check_scene(page)
    # the coarsest level first (on the screen at once), then the finest under 1 MB with it
    assert [url.rsplit("lod=", 1)[1] for url in levels] == ["0", "2"], levels
    shot(page, "p1-tutorial-scene")
    submit_tutorial(page, platform, code)
    wait_ready(page)
    check_scene(page)
    shot(page, "p1-task-scene")


# -- 2 ------------------------------------------------------------------------------------------
def test_p2_a_plain_invite_is_the_same_worker_in_a_new_tab_and_a_reopened_browser(
    watched: Watched, short_platform: LocalPlatform
) -> None:
    code = short_platform.invite("e2e-plain")  # no participant: anyone with the link
    link = f"{short_platform.base_url}/?invite={code}"
    first = watched.context()
    page = first.new_page()
    page.goto(link)
    pass_intro(page)
    tutorial = wait_ready(page)
    submit_tutorial(page, short_platform, code)
    task = wait_ready(page)
    assert page.get_by_test_id("progress").inner_text() == "1 of 1"

    tab = first.new_page()  # the link again, in a new tab
    tab.goto(link)
    assert wait_ready(tab) == task
    assert tab.get_by_test_id("intro").count() == 0  # no intro, no tutorial again
    assert tab.get_by_test_id("progress").inner_text() == "1 of 1"

    state = first.storage_state()  # the browser closed, then opened again
    (cookie,) = [c for c in state["cookies"] if c["name"] == WORKER_COOKIE]
    # kept when the browser closes (not a session cookie), out of the page's scripts' reach
    assert cookie["expires"] > time.time() + 24 * 3600 and cookie["httpOnly"], cookie
    first.close()
    again = watched.context(storage_state=state).new_page()
    again.goto(link)
    assert wait_ready(again) == task
    assert again.get_by_test_id("intro").count() == 0
    shot(again, "p2-reopened-browser")

    stranger = watched.context().new_page()  # another browser: a new worker
    stranger.goto(link)
    pass_intro(stranger)
    theirs = wait_ready(stranger)
    assert theirs not in (tutorial, task)
    assert stranger.get_by_test_id("progress").inner_text() == "0 of 1"

    submit_and_wait(again, task)
    again.get_by_test_id("completion").wait_for(timeout=TIMEOUT_MS)
    completion = again.get_by_test_id("completion-code").inner_text().strip()
    state = again.context.storage_state()
    again.context.close()
    later = watched.context(storage_state=state).new_page()  # reopened after the end
    later.goto(link)
    later.get_by_test_id("completion").wait_for(timeout=TIMEOUT_MS)
    assert later.get_by_test_id("completion-code").inner_text().strip() == completion
    shot(later, "p2-completion-again")
    sessions = short_platform.query(
        "SELECT s.id FROM sessions s JOIN assignments a ON a.session_id = s.id WHERE a.id = :t",
        t=task,
    )
    (session,) = sessions
    worker_sessions = short_platform.query(
        "SELECT count(*) FROM sessions WHERE worker_id = "
        "(SELECT worker_id FROM sessions WHERE id = :s)",
        s=session[0],
    )
    assert worker_sessions[0][0] == 1


# -- 3 ------------------------------------------------------------------------------------------
def test_p3_the_timeline_holds_still_while_the_worker_edits(
    page: Any, platform: LocalPlatform
) -> None:
    enter(page, platform, "p3-timeline")
    n = len(waypoints(page))
    select_waypoint(page, 1)
    before = marker_centres(page)
    assert abs(playhead_x(page) - before[1]) <= 1.5
    position = page.locator(".position")
    assert position.inner_text() == f"Waypoint 2 of {n}"
    start = waypoints(page)[1]["translation"]
    arrow = longest_arrow(page, 1)
    sign = arrow.roomier(page)
    way = sign * min(260, arrow.room(page, sign) - 4)
    drag(page, arrow.tip, (way * arrow.unit[0], way * arrow.unit[1]), steps=12)  # a long move
    moved = math.dist(start, waypoints(page)[1]["translation"])
    assert moved > 0.05, f"the drag moved waypoint 2 by {moved:.3f} m only"
    assert selected(page) == 1
    after = marker_centres(page)
    assert all(abs(a - b) <= 1 for a, b in zip(after, before, strict=True)), (before, after)
    assert abs(playhead_x(page) - after[1]) <= 1.5, "the playhead left the selected waypoint"
    assert position.inner_text() == f"Waypoint 2 of {n}"
    assert not page.locator(".add-chip").is_visible(), "'+' popped up unasked"
    assert_markers_apart(page)
    shot(page, "p3-after-a-long-move")

    set_gripper(page, 1)
    assert marker_centres(page) == after and abs(playhead_x(page) - after[1]) <= 1.5
    assert not page.locator(".add-chip").is_visible()

    # "+" shows where the worker asks for it: a gray point clicked
    samples = page.locator("[data-testid^='timeline-sample-']")
    sample = samples.nth(samples.count() // 2)
    sample.click()
    chip = page.locator(".add-chip")
    assert chip.is_visible()
    box = sample.bounding_box()
    assert abs(centre_x(page, "add-chip") - (box["x"] + box["width"] / 2)) <= 1.5
    chip.click()
    assert len(waypoints(page)) == n + 1
    added = selected(page)
    assert added is not None
    assert abs(playhead_x(page) - marker_centres(page)[added]) <= 1.5
    assert not chip.is_visible()
    assert_markers_apart(page)


# -- 4 ------------------------------------------------------------------------------------------
def coincident_pair(page: Any) -> int:
    """A waypoint i with i + 1 at the same pose in another state (made with "+" if none;
    a seed that never changes the gripper, as some crowd demonstrations do not, gets its
    second waypoint closed first)."""
    w = waypoints(page)
    for i in range(len(w) - 1):
        a, b = w[i], w[i + 1]
        same_pose = a["translation"] == b["translation"] and a["rotation"] == b["rotation"]
        if a["gripper"] != b["gripper"] and same_pose:
            return i
    if all(x["gripper"] == w[0]["gripper"] for x in w):
        other = "closed" if w[0]["gripper"] != "closed" else "open"
        page.evaluate(f"window.__robobarista.model().setGripper(1, '{other}')")
        w = waypoints(page)
    # "+" at the very start of a move to a key in another state: the same pose, its state
    i = next(i for i in range(len(w) - 1) if w[i]["gripper"] != w[i + 1]["gripper"])
    page.evaluate(f"window.__robobarista.model().insertAt({i}, 0)")
    return i


def test_p4_the_gripper_shows_its_state_offers_all_three_and_coincident_waypoints_take_turns(
    page: Any, platform: LocalPlatform
) -> None:
    enter(page, platform, "p4-gripper")
    i = coincident_pair(page)
    select_waypoint(page, i)
    state = waypoints(page)[i]["gripper"]
    for option in ("open", "closed", "holding"):  # all three offered, the current one pressed
        pressed = page.get_by_test_id(f"gripper-{option}").get_attribute("aria-pressed")
        assert pressed == str(option == state).lower()
    assert state.lower() in page.get_by_test_id("gripper-explanation").inner_text().lower()
    for option in ("holding", "open", "closed", "holding"):  # holding can be restored
        assert set_gripper(page, i, option) == option
    explanation = page.get_by_test_id("gripper-explanation").inner_text()
    assert explanation.startswith("Holding:") and "part" in explanation
    states = page.get_by_test_id("tutorial-gripper-states").inner_text()
    assert all(word in states for word in ("Open", "Closed", "Holding"))
    set_gripper(page, i, "open" if waypoints(page)[i + 1]["gripper"] != "open" else "closed")

    # Two waypoints at one place in 3D: clicks there take turns.
    page.keyboard.press("Escape")
    point = screen_of(page, "waypoint", i)
    page.mouse.click(*point)
    first = selected(page)
    assert first in (i, i + 1)
    assert "same place" in toast(page)
    page.mouse.click(*point)
    second = selected(page)
    assert second in (i, i + 1) and second != first
    page.mouse.click(*point)
    assert selected(page) == first
    shot(page, "p4-gripper-states")


# -- 5 ------------------------------------------------------------------------------------------
def test_p5_at_the_workspace_limit_the_gizmo_stays_on_the_waypoint_and_a_notice_says_why(
    page: Any, fresh_short_platform: LocalPlatform
) -> None:
    enter(page, fresh_short_platform, "p5-limit")
    select_waypoint(page, 0)
    centre = screen_of(page, "waypoint", 0)
    arrow = longest_arrow(page, 0)
    axis, tip, unit, length = arrow
    k = "xyz".index(axis)
    sign = arrow.roomier(page)
    offset = (tip[0] - centre[0], tip[1] - centre[1])  # the arrow on its waypoint
    page.mouse.move(*tip)
    page.mouse.down()
    reached: int | None = None
    for step in range(1, int(arrow.room(page, sign) // 12)):
        page.mouse.move(tip[0] + sign * unit[0] * 12 * step, tip[1] + sign * unit[1] * 12 * step)
        if reached is None and abs(waypoints(page)[0]["translation"][k]) >= TIGHT_WORKSPACE_M:
            reached = step
        if reached is not None and step >= reached + 12:  # 144 px past the edge, still dragging
            break
    assert reached is not None, f"the drag along {axis} did not reach the workspace's edge"
    assert abs(waypoints(page)[0]["translation"][k]) == TIGHT_WORKSPACE_M
    now_tip, now_centre = screen_of(page, f"gizmo-{axis}"), screen_of(page, "waypoint", 0)
    drift = math.dist((now_tip[0] - now_centre[0], now_tip[1] - now_centre[1]), offset)
    assert drift < 0.35 * length, f"the gizmo left its waypoint by {drift:.0f} px"
    assert math.dist(screen_of(page, "gizmo"), now_centre) < 2  # its centre on the waypoint
    notice = toast(page)
    assert "edge of the workspace" in notice and f"{TIGHT_WORKSPACE_M} m" in notice, notice
    shot(page, "p5-workspace-limit")
    page.mouse.up()
    assert math.dist(screen_of(page, "gizmo"), screen_of(page, "waypoint", 0)) < 2


# -- 6 ------------------------------------------------------------------------------------------
def test_p6_a_bad_link_gets_one_clear_page_and_removing_stops_at_two_waypoints(
    page: Any, platform: LocalPlatform
) -> None:
    entries: list[str] = []
    page.on("request", lambda r: entries.append(r.url) if "/api/v1/sessions" in r.url else None)
    page.goto(f"{platform.base_url}/?invite=garbage")
    refused = page.get_by_test_id("error-page")
    refused.wait_for(timeout=15_000)
    text = refused.inner_text()
    assert "This link does not work" in text and "organisers" in text, text
    page.wait_for_timeout(2500)  # nothing retries, nothing spins
    assert len(entries) == 1, entries
    assert page.locator(".spinner:visible").count() == 0
    assert page.get_by_text("Retry").count() == 0
    assert page.get_by_test_id("error-banner").count() == 0
    shot(page, "p6-bad-link")

    enter(page, platform, "p6-two-waypoints")
    while len(waypoints(page)) > 2:
        select_waypoint(page, len(waypoints(page)) - 1)
        page.get_by_test_id("remove-waypoint").click()
    select_waypoint(page, 1)
    remove = page.get_by_test_id("remove-waypoint")
    assert remove.is_disabled() and "at least 2" in (remove.get_attribute("title") or "")
    page.keyboard.press("Delete")
    assert len(waypoints(page)) == 2 and "at least 2" in toast(page)
    assert page.get_by_test_id("add-waypoint").is_enabled()  # no dead end: "+" goes on
    page.get_by_test_id("add-waypoint").click()
    assert len(waypoints(page)) == 3


# -- 7 ------------------------------------------------------------------------------------------
def reports(platform: LocalPlatform, assignment: int) -> list[tuple[str, str, str | None]]:
    rows = platform.query(
        "SELECT kind, reason, comment FROM task_reports WHERE assignment_id = :a ORDER BY id",
        a=assignment,
    )
    return [(str(k), str(r), c) for k, r, c in rows]


def test_p7_checks_before_submit_warn_and_are_recorded_and_a_task_can_be_skipped_or_reported(
    page: Any, platform: LocalPlatform
) -> None:
    code = enter(page, platform, "p7-checks")
    submit_tutorial(page, platform, code)
    first = wait_ready(page)
    # an unchanged seed: warned, kept, then overridden and recorded
    page.get_by_test_id("submit").click()
    page.get_by_test_id("submit-warnings").wait_for(timeout=TIMEOUT_MS)
    assert page.get_by_test_id("warning-unchanged_seed").is_visible()
    shot(page, "p7-warning")
    page.get_by_test_id("keep-editing").click()
    assert page.get_by_test_id("submit-warnings").count() == 0 and wait_ready(page) == first
    page.get_by_test_id("submit").click()
    page.get_by_test_id("submit-anyway").click()
    second = wait_next(page, first)
    assert "Saved. 1 of 10 tasks done." in toast(page)
    (record,) = stored(platform, first)
    assert "unchanged_seed" in record["checks"]["warnings"]
    assert "unchanged_seed" in record["checks"]["overridden"] and record["edit_count"] == 0

    # an undone edit is no edit: one edit counted
    select_waypoint(page, 1)
    page.keyboard.press("g")
    page.keyboard.press("Control+z")
    drag_with_gizmo(page, 1)
    submit_and_wait(page, second)
    (record,) = stored(platform, second)
    assert record["edit_count"] == 1 and "unchanged_seed" not in record["checks"]["warnings"]

    # the gripper kept 40 cm away from the part: warned; then the task is skipped
    third = wait_next(page, second)
    page.evaluate(
        "(() => { const m = window.__robobarista.model(); m.beginGesture();"
        " m.waypoints.forEach((w, i) => m.setPose(i, [w.translation[0], w.translation[1],"
        " w.translation[2] + 0.4], [...w.rotation])); m.endGesture(); })()"
    )
    page.get_by_test_id("submit").click()
    far = page.get_by_test_id("warning-far_from_part")
    far.wait_for(timeout=TIMEOUT_MS)
    assert re.search(r"never comes within 3 cm of the \w", far.inner_text()), far.inner_text()
    page.get_by_test_id("keep-editing").click()
    page.get_by_test_id("skip-task").click()
    page.get_by_test_id("skip-dialog-instruction_unclear").check()
    page.get_by_test_id("skip-dialog-comment").fill("which way is 'up'?")
    page.get_by_test_id("skip-dialog-send").click()
    fourth = wait_next(page, third)
    assert "Skipped." in toast(page)
    assert reports(platform, third) == [("skip", "instruction_unclear", "which way is 'up'?")]
    assert stored(platform, third) == []
    status = platform.query("SELECT status FROM assignments WHERE id = :a", a=third)
    assert status[0][0] == "skipped"

    # a problem report: sent, and the task stays
    page.get_by_test_id("report-problem").click()
    page.get_by_test_id("report-dialog-editor_problem").check()
    page.get_by_test_id("report-dialog-send").click()
    wait_until(page, "document.querySelector('[data-testid=report-dialog]') === null")
    wait_until(page, "document.querySelector('[data-testid=toast]').innerText.includes('sent')")
    assert wait_ready(page) == fourth
    assert reports(platform, fourth) == [("problem", "editor_problem", None)]

    # two waypoints that are one: refused, back to editing
    page.evaluate(
        "(() => { const m = window.__robobarista.model(); while (m.waypoints.length > 2)"
        " m.remove(m.waypoints.length - 1); const w = m.waypoints[0]; m.setGripper(1, w.gripper);"
        " for (const i of [0, 1]) m.setPose(i, [...w.translation], [...w.rotation]); })()"
    )
    page.get_by_test_id("submit").click()
    page.get_by_test_id("submit-refused").wait_for(timeout=TIMEOUT_MS)
    page.get_by_test_id("keep-editing").click()
    assert wait_ready(page) == fourth and stored(platform, fourth) == []


# -- 8 ------------------------------------------------------------------------------------------
def assert_fits(page: Any) -> None:
    """Nothing scrolls, every part of the editor is on the 1366×768 screen."""
    scroll = page.evaluate(
        "({page: document.documentElement.scrollHeight - innerHeight,"
        " side: (s => s.scrollHeight - s.clientHeight)(document.querySelector('.side'))})"
    )
    assert scroll["page"] <= 0 and scroll["side"] <= 0, f"it scrolls: {scroll}"
    view = page.viewport_size
    for testid in ("manual-heading", "your-job", "edit-bar", "timeline", "submit", "viewer"):
        box = page.get_by_test_id(testid).bounding_box()
        assert box is not None, f"{testid} is not shown"
        assert box["x"] >= 0 and box["x"] + box["width"] <= view["width"] + 1, testid
        assert box["y"] >= 0 and box["y"] + box["height"] <= view["height"] + 1, testid


def header_fits(page: Any) -> bool:
    return bool(
        page.evaluate(
            "(el => el.scrollHeight <= el.clientHeight + 1 && el.scrollWidth <= el.clientWidth + 1)"
            "(document.querySelector('.instruction'))"
        )
    )


def appliance_of(platform: LocalPlatform, assignment: int) -> str:
    ((kind,),) = platform.query(
        "SELECT o.kind FROM assignments a JOIN manual_steps s ON s.id = a.step_id "
        "JOIN manuals m ON m.id = s.manual_id JOIN objects o ON o.id = m.object_id "
        "WHERE a.id = :a",
        a=assignment,
    )
    return str(kind)


def test_p8_everything_fits_a_laptop_screen_and_errors_name_the_waypoint(
    page: Any, platform: LocalPlatform
) -> None:
    code = enter(page, platform, "p8-layout")
    assert_fits(page)
    assert page.get_by_test_id("tutorial-checklist").is_visible()
    shot(page, "p8-tutorial-fits")
    submit_tutorial(page, platform, code)
    task = wait_ready(page)

    # a connection problem: the banner lies over the view, nothing moves
    boxes = {t: page.get_by_test_id(t).bounding_box() for t in ("viewer", "edit-bar", "timeline")}
    failures = {"left": 2}  # the client retries after 0.5 s, then 1 s: the banner shows

    def flaky(route: Any) -> None:
        if failures["left"] > 0:
            failures["left"] -= 1
            route.fulfill(status=503, body="busy")
        else:
            route.continue_()

    page.route("**/api/v1/assignments/*/demonstration", flaky)
    page.get_by_test_id("submit").click()
    page.get_by_test_id("submit-anyway").click()
    banner = page.get_by_test_id("error-banner")
    banner.wait_for(timeout=TIMEOUT_MS)
    moved = {t: page.get_by_test_id(t).bounding_box() for t in boxes}
    assert moved == boxes, "the banner pushed the editor"
    shot(page, "p8-banner-over-the-view")
    wait_next(page, task)  # delivered on the third try
    page.unroute("**/api/v1/assignments/*/demonstration")

    # the server refuses waypoint 3: said in the editor's words, selected and marked
    def break_waypoint_3(route: Any) -> None:
        body = json.loads(route.request.post_data)
        body["waypoints"][2]["translation"][0] = 9.0
        route.continue_(post_data=json.dumps(body))

    page.route("**/api/v1/assignments/*/demonstration", break_waypoint_3)
    page.get_by_test_id("submit").click()
    if page.get_by_test_id("submit-anyway").count() > 0:
        page.get_by_test_id("submit-anyway").click()
    wait_until(page, "document.querySelector('[data-testid=error-banner]:not([hidden])') !== null")
    message = banner.inner_text()
    assert "Waypoint 3" in message and "waypoints.2" not in message, message
    assert selected(page) == 2
    marker = page.get_by_test_id("timeline-waypoint-2")
    assert "flagged" in (marker.get_attribute("class") or "")
    assert marker.get_attribute("aria-invalid") == "true"
    shot(page, "p8-error-in-the-workers-words")
    page.unroute("**/api/v1/assignments/*/demonstration")

    # every task of the session: the instruction whole, the appliance named
    for _ in range(12):
        assignment = wait_ready(page)
        wait_until(page, "!!document.querySelector('.instruction').textContent")
        page.wait_for_timeout(100)  # the header's size is chosen in the next frame
        assert header_fits(page), page.get_by_test_id("instruction").inner_text()
        heading = page.get_by_test_id("manual-heading").inner_text()
        assert not re.search(r"manual[ _]?\d|obj\d", heading, re.I), heading
        assert appliance_of(platform, assignment).lower() in heading.lower(), heading
        assert_fits(page)
        submit_and_wait(page, assignment)
        if page.get_by_test_id("completion").count() > 0:
            break
    else:
        raise AssertionError("the session did not end")
