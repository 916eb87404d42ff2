"""Driving the editor in a Playwright page as a worker would, and reading what was stored.

Shared by the end-to-end tests. Pointer and keyboard input go through Playwright; what
the page shows is read from the DOM and from ``window.__robobarista`` (the editor's
test hooks: the model, screen positions, the view's framing). ``submit_tutorial`` uses
the browser's own cookie through Playwright's request context, as the editor would, for
tests about the tasks after it.
"""

from __future__ import annotations

import json
import math
from typing import Any, NamedTuple

from robobarista_core.trajectory import Trajectory, Waypoint
from server.harness import LocalPlatform, wait_until
from server.services.trajectories import trajectory_rows

GRIPPER_CODES = {"open": 0, "closed": 1, "holding": 2}
GRIPPER_STATES = ("open", "closed", "holding")
TIMEOUT_MS = 60_000


# -- entering --------------------------------------------------------------------------------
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


def wait_next(page: Any, previous: int) -> int:
    """Wait until the editor is interactive on another assignment than ``previous``; its id."""
    wait_until(
        page,
        "window.__robobarista && window.__robobarista.ready && "
        f"![null, {previous}].includes(window.__robobarista.assignmentId())",
        timeout_ms=TIMEOUT_MS,
    )
    return int(page.evaluate("window.__robobarista.assignmentId()"))


def wait_scene_complete(page: Any) -> None:
    """Wait until the open task's scene is drawn at the finest level the editor fetches."""
    wait_until(
        page, "window.__robobarista && window.__robobarista.sceneComplete", timeout_ms=TIMEOUT_MS
    )


def submit_tutorial(page: Any, platform: LocalPlatform, invite: str) -> None:
    """Submit the open tutorial through the API with the page's own cookie (its seeded
    trajectory), then reload: the first task opens."""
    request = page.context.request
    entered = request.post(
        f"{platform.base_url}/api/v1/sessions", data={"marketplace": "invite", "invite": invite}
    )
    assert entered.ok, entered.text()
    body = entered.json()
    csrf = {"X-CSRF-Token": body["csrf_token"]}
    (tutorial,) = [a for a in body["session"]["assignments"] if a["kind"] == "tutorial"]
    payload = request.get(f"{platform.base_url}/api/v1/assignments/{tutorial['id']}").json()
    done = request.post(
        f"{platform.base_url}/api/v1/assignments/{tutorial['id']}/demonstration",
        data={
            "idempotency_key": f"e2e-tutorial-{tutorial['id']}",
            "waypoints": payload["seed"]["waypoints"],
            "stats": {"duration_s": 1.0, "edit_count": 0},
        },
        headers=csrf,
    )
    assert done.status == 201, done.text()
    page.reload()


# -- reading the editor ----------------------------------------------------------------------
def waypoints(page: Any) -> list[dict[str, Any]]:
    return list(
        page.evaluate(
            "window.__robobarista.model().waypoints.map(w => "
            "({gripper: w.gripper, translation: [...w.translation], rotation: [...w.rotation]}))"
        )
    )


def selected(page: Any) -> int | None:
    value = page.evaluate("window.__robobarista.model().selected")
    return None if value is None else int(value)


def screen_of(page: Any, kind: str, index: int | None = None) -> tuple[float, float]:
    point = page.evaluate(f"window.__robobarista.screenOf({json.dumps(kind)}, {index or 0})")
    assert point is not None, f"{kind} is not on the screen"
    return float(point["x"]), float(point["y"])


def centre_x(page: Any, testid: str) -> float:
    box = page.get_by_test_id(testid).bounding_box()
    assert box is not None, f"{testid} is not shown"
    return float(box["x"] + box["width"] / 2)


def marker_boxes(page: Any) -> list[dict[str, float]]:
    """The timeline's waypoint markers' boxes, in waypoint order."""
    return [
        page.get_by_test_id(f"timeline-waypoint-{i}").bounding_box()
        for i in range(len(waypoints(page)))
    ]


def toast(page: Any) -> str:
    el = page.get_by_test_id("toast")
    return str(el.inner_text()) if el.is_visible() else ""


# -- driving the editor ----------------------------------------------------------------------
def drag(page: Any, start: tuple[float, float], by: tuple[float, float], steps: int = 5) -> None:
    page.mouse.move(*start)
    page.mouse.down()
    page.mouse.move(start[0] + by[0] / 2, start[1] + by[1] / 2, steps=steps)
    page.mouse.move(start[0] + by[0], start[1] + by[1], steps=steps)
    page.mouse.up()


def orbit(page: Any) -> None:
    box = page.get_by_test_id("viewer").bounding_box()
    drag(page, (box["x"] + 40, box["y"] + 40), (120, 30))


def select_waypoint(page: Any, index: int) -> None:
    page.get_by_test_id(f"timeline-waypoint-{index}").click()
    wait_until(page, f"window.__robobarista.model().selected === {index}")


def drag_with_gizmo(page: Any, index: int, pixels: float = 70) -> None:
    """Select waypoint ``index`` and drag the gizmo's x arrow; its position must change."""
    select_waypoint(page, index)
    before = waypoints(page)[index]
    drag(page, screen_of(page, "gizmo-x"), (pixels, 0))
    after = waypoints(page)[index]
    assert after["translation"] != before["translation"], "the gizmo drag moved nothing"
    assert after["gripper"] == before["gripper"]
    turned = [abs(a - b) for a, b in zip(after["rotation"], before["rotation"], strict=True)]
    assert max(turned) < 1e-6, "a translate drag turned the gripper"  # renormalised only


class Arrow(NamedTuple):
    """A gizmo arrow on the screen: its axis, tip, unit direction (tip from centre), length."""

    axis: str
    tip: tuple[float, float]
    unit: tuple[float, float]
    length: float

    def room(self, page: Any, sign: int) -> float:
        """Pixels from the tip to the window's edge along ``sign`` × the arrow."""
        view = page.viewport_size
        limits = []
        for c, u, size in zip(self.tip, self.unit, (view["width"], view["height"]), strict=True):
            if abs(u) > 1e-6:
                limits.append(((size - 2 - c) if u * sign > 0 else (c - 2)) / abs(u))
        return min(limits)

    def roomier(self, page: Any) -> int:
        """The way along the arrow (+1 or -1) with more room to drag."""
        return 1 if self.room(page, 1) >= self.room(page, -1) else -1


def longest_arrow(page: Any, index: int) -> Arrow:
    """The gizmo arrow of (selected) waypoint ``index`` that is longest on the screen (an
    arrow that points at the camera is hidden)."""
    centre = screen_of(page, "waypoint", index)
    arrows = {a: page.evaluate(f"window.__robobarista.screenOf('gizmo-{a}')") for a in "xyz"}
    shown = {a: (float(p["x"]), float(p["y"])) for a, p in arrows.items() if p is not None}
    axis = max(shown, key=lambda a: math.dist(shown[a], centre))
    tip = shown[axis]
    length = math.dist(tip, centre)
    unit = ((tip[0] - centre[0]) / length, (tip[1] - centre[1]) / length)
    return Arrow(axis, tip, unit, length)


def add_and_remove(page: Any) -> None:
    count = len(waypoints(page))
    samples = page.locator("[data-testid^='timeline-sample-']")
    assert samples.count() > 0, "no interpolated points on the timeline"
    samples.nth(samples.count() // 2).click()
    page.get_by_test_id("add-waypoint").click()
    assert len(waypoints(page)) == count + 1
    added = selected(page)
    assert added is not None
    page.get_by_test_id("remove-waypoint").click()
    assert len(waypoints(page)) == count


def set_gripper(page: Any, index: int, state: str | None = None) -> str:
    """Select waypoint ``index`` and set its gripper to ``state`` (default: another one)
    with the edit bar's control; the timeline shows the new state. The state set."""
    select_waypoint(page, index)
    before = waypoints(page)[index]["gripper"]
    state = state or next(s for s in GRIPPER_STATES if s != before)
    page.get_by_test_id(f"gripper-{state}").click()
    assert waypoints(page)[index]["gripper"] == state
    assert page.get_by_test_id(f"timeline-waypoint-{index}").get_attribute("data-gripper") == state
    assert page.get_by_test_id(f"gripper-{state}").get_attribute("aria-pressed") == "true"
    return state


def play(page: Any) -> None:
    page.evaluate("window.__robobarista.model().setPlayhead(0)")
    frames = int(page.evaluate("window.__robobarista.framesRendered"))
    page.get_by_test_id("play").click()
    assert page.get_by_test_id("play").get_attribute("aria-pressed") == "true"
    wait_until(page, "window.__robobarista.model().playhead > 0.2", timeout_ms=TIMEOUT_MS)
    assert int(page.evaluate("window.__robobarista.framesRendered")) > frames
    # pause, unless the playback already reached the end by itself (a click would restart it)
    if page.get_by_test_id("play").get_attribute("aria-pressed") == "true":
        page.get_by_test_id("play").click()
        if page.get_by_test_id("play").get_attribute("aria-pressed") == "true":
            page.get_by_test_id("play").click()  # it ended just before the click and restarted
    assert page.get_by_test_id("play").get_attribute("aria-pressed") == "false"


def do_the_tutorial(page: Any) -> None:
    """Every basic move once; the checklist must tick each and allow submitting."""
    orbit(page)
    drag_with_gizmo(page, 1)
    add_and_remove(page)
    set_gripper(page, 1)
    play(page)
    for move in ("orbit", "select", "drag", "add", "remove", "toggle", "play"):
        item = page.get_by_test_id(f"tutorial-item-{move}")
        assert item.get_attribute("data-done") == "true", f"the tutorial did not see {move!r}"
    assert page.get_by_test_id("submit").is_enabled()


def submit_and_wait(page: Any, assignment: int, *, override: bool = True) -> None:
    """Submit; if the checks warn, submit anyway (``override``); wait for the next task
    (or the completion page)."""
    page.get_by_test_id("submit").click()
    moved_on = (
        f"window.__robobarista.assignmentId() !== {assignment} || "
        "document.querySelector('[data-testid=completion]') !== null"
    )
    wait_until(
        page,
        f"({moved_on}) || document.querySelector('[data-testid=submit-warnings]') !== null",
        timeout_ms=TIMEOUT_MS,
    )
    if page.get_by_test_id("submit-warnings").count() > 0:
        assert override, "the checks before submitting warned"
        page.get_by_test_id("submit-anyway").click()
    wait_until(page, moved_on, timeout_ms=TIMEOUT_MS)


# -- reading what was stored -----------------------------------------------------------------
def stored(platform: LocalPlatform, assignment: int) -> list[dict[str, Any]]:
    """Every crowd demonstration of an assignment: key, waypoint rows, edits and checks."""
    rows = platform.query(
        "SELECT idempotency_key, waypoints, edit_count, checks FROM crowd_demonstrations "
        "WHERE assignment_id = :a",
        a=assignment,
    )

    def parsed(value: Any) -> Any:
        return json.loads(value) if isinstance(value, str) else value

    return [
        {"key": key, "rows": parsed(rows), "edit_count": edits, "checks": parsed(checks)}
        for key, rows, edits, checks in rows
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
