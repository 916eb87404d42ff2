"""The admin dashboard in real headless Chromium against the real app under uvicorn.

An owner signs in; every page renders (a screenshot of each under test-artifacts/e2e/);
a labeller invited from the accounts page sees no owner page. Then issue 11's scenario,
end to end: the owner drops in a raw scan (a 640×480 Kinect frame of an espresso machine
on its counter, made with the synthetic generator's sensor model, as a binary PLY); the
segmentation job runs in a real ``robobarista worker`` beside the server, with
progress; the owner picks
supervoxels into two parts, labels them, writes a two-step manual, puts the object in a
fold, creates a study of its two tasks with an invite link; two workers open the link
and demonstrate the new tasks in the editor; pausing the study refuses a third (a page
that says so), resuming lets it in, a revoked link refuses it again; the owner sees the
demonstrations in the quality view with their DTW-MT, rejects one, records an expert
demonstration in the editor's expert mode, and exports the study. The exported zip is
read back with ``read_dataset``: the new object's parts (points in the part frame),
manual, crowd demonstrations without the rejected one, and the expert demonstration;
the JSON export carries each demonstration's instruction, seed and study. Every write
the owner made is in the audit log.
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sqlalchemy as sa
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import read_dataset
from server import models
from server.harness import LocalPlatform, pass_intro, wait_until
from server.pointcloud import decode_array
from tests.e2e.admin_driver import (
    BUTTON,
    LEVER,
    PASSWORD,
    REFUSAL,
    SKIP_REASON,
    TIMEOUT_MS,
    audit_actions,
    create_part,
    database,
    open_route,
    part_points,
    scene_labels,
    seed_learning_rows,
    sign_in,
    upload_frame,
    wait_page,
    write_manual,
)
from tests.e2e.conftest import VIEWPORT, shot
from tests.e2e.driver import do_the_tutorial, drag_with_gizmo, submit_and_wait, wait_ready
from tests.server.scans import full_frame, valid

OBJECT = "obj950"
STUDY = "e2e-espresso"


@pytest.fixture(scope="module")
def admin_platform(
    tmp_path_factory: pytest.TempPathFactory, dataset: Path
) -> Iterator[LocalPlatform]:
    # The worker here segments scans; an automatic retrain of the imported data (a
    # minute or more of one worker's time) is the learning loop's tests' business.
    settings = {"ROBOBARISTA_FIRST_ADMIN_PASSWORD": PASSWORD, "ROBOBARISTA_RETRAIN_EVERY": "100000"}
    data = tmp_path_factory.mktemp("data-admin")
    with LocalPlatform(
        dataset=dataset, data_dir=data, settings=settings, workers=("segmenter",)
    ) as running:
        yield running


def segmentation_job(platform: LocalPlatform, object_name: str) -> tuple[str, Any, Any]:
    """The status, result and progress of an object's ``scene.segment`` job (the
    worker's), read from the database."""
    status, result, progress = platform.query(
        "SELECT jobs.status, jobs.result, jobs.progress FROM jobs"
        " JOIN scenes ON scenes.segmentation_job_id = jobs.id"
        " JOIN objects ON objects.scene_id = scenes.id WHERE objects.name = :name",
        name=object_name,
    )[0]
    return status, _json(result), _json(progress)


def _json(value: Any) -> Any:
    return json.loads(value) if isinstance(value, str) else value  # SQLite answers text


# -- every page -----------------------------------------------------------------------------------
PAGES = [
    ("objects", "objects"),
    ("objects/1", "object"),
    ("quality", "quality"),
    ("workers", "workers"),
    ("folds", "folds"),
    ("studies", "studies"),
    ("export", "export"),
    ("accounts", "accounts"),
    ("audit", "audit"),
]


def test_every_page_renders_and_a_labeller_sees_no_owner_page(
    page: Any, admin_platform: LocalPlatform
) -> None:
    page.goto(f"{admin_platform.base_url}/admin/")
    page.get_by_test_id("login").wait_for(timeout=TIMEOUT_MS)
    shot(page, "admin-01-login")
    page.get_by_test_id("login-username").fill("admin")
    page.get_by_test_id("login-password").fill("not the password")
    page.get_by_test_id("login-submit").click()
    page.get_by_test_id("login-error").filter(has_text="Wrong name or password").wait_for()
    sign_in(page, admin_platform)
    assert page.locator("[data-testid^='objects-row-']").count() == 8
    for k, (route, name) in enumerate(PAGES):
        open_route(page, route, name)
        shot(page, f"admin-{k + 2:02d}-{route.replace('/', '-')}")
    open_route(page, "quality", "quality")
    page.locator("[data-testid^='tasks-row-']").first.click()
    wait_page(page, "task")
    page.get_by_test_id("play").click()
    wait_until(page, "window.__admin.framesRendered() > 5", timeout_ms=TIMEOUT_MS)
    shot(page, "admin-11-task")
    # invite a labeller from the accounts page; the password is shown once
    open_route(page, "accounts", "accounts")
    page.get_by_test_id("invite-username").fill("lab")
    page.get_by_test_id("invite").click()
    password = page.get_by_test_id("invite-password-shown").inner_text(timeout=TIMEOUT_MS)
    assert len(password) >= 12
    page.get_by_test_id("sign-out").click()
    page.get_by_test_id("login").wait_for()
    sign_in(page, admin_platform, "lab", password)
    nav = [
        page.locator("[data-testid^='nav-']").nth(i).get_attribute("data-testid")
        for i in range(page.locator("[data-testid^='nav-']").count())
    ]
    assert nav == [
        "nav-objects",
        "nav-quality",
        "nav-workers",
        "nav-folds",
        "nav-jobs",
        "nav-models",
    ]
    page.evaluate("location.hash = '#/export'")
    wait_page(page, "objects")  # sent back: exports are the owner's
    open_route(page, "objects/1", "object")
    assert page.get_by_test_id("object-fold").evaluate("e => e.tagName") == "SPAN"  # not a select


# -- issue 11's scenario, end to end --------------------------------------------------------------
#: What each successful write of the dashboard must leave in the audit log.
WRITE_ACTIONS = [
    (r"POST /admin/scenes$", "scene.upload"),
    (r"POST /admin/objects/\d+/parts$", "part.create"),
    (r"POST /admin/objects/\d+/manuals$", "manual.create"),
    (r"PUT /admin/objects/\d+/fold$", "object.fold"),
    (r"POST /admin/studies$", "study.create"),
    (r"POST /admin/studies/\d+/links$", "study.link.create"),
    (r"DELETE /admin/studies/\d+/links/\d+$", "study.link.revoke"),
    (r"PUT /admin/studies/\d+/status$", "study.pause|study.resume"),
    (r"PATCH /admin/studies/\d+$", "study.update"),
    (r"POST /admin/demonstrations/\d+/review$", "demonstration.review"),
    (r"POST /admin/expert/tasks/\d+/demonstrations$", "expert.create"),
]


def record_writes(page: Any) -> list[str]:
    """The dashboard's successful admin writes from now on, as ``METHOD /admin/...``."""
    writes: list[str] = []

    def seen(response: Any) -> None:
        request = response.request
        path = request.url.split("/api/v1", 1)[-1].split("?", 1)[0]
        admin_write = request.method != "GET" and path.startswith("/admin/")
        if admin_write and path != "/admin/login" and 200 <= response.status < 300:
            writes.append(f"{request.method} {path}")

    page.on("response", seen)
    return writes


def new_worker_page(browser: Any) -> Any:
    return browser.new_context(viewport=VIEWPORT).new_page()


def demonstrate(page: Any, url: str, tasks: int, moves: int) -> list[int]:
    """A worker opens the study's link, does the tutorial and ``tasks`` tasks (each waypoint
    1 dragged ``moves`` times with the gizmo), then sees the completion code; the ids of
    the task assignments."""
    page.goto(url)
    pass_intro(page)
    tutorial = wait_ready(page)
    do_the_tutorial(page)
    submit_and_wait(page, tutorial)
    done = []
    for _ in range(tasks):
        task = wait_ready(page)
        for _ in range(moves):
            drag_with_gizmo(page, 1)
        submit_and_wait(page, task)
        done.append(task)
    page.get_by_test_id("completion").wait_for(timeout=TIMEOUT_MS)
    return done


def sessions_of(platform: LocalPlatform, study_id: int) -> int:
    ((count,),) = platform.query("SELECT count(*) FROM sessions WHERE study_id = :s", s=study_id)
    return int(count)


def test_a_new_appliance_from_scan_to_export(
    page: Any, browser: Any, admin_platform: LocalPlatform, tmp_path: Path
) -> None:
    platform = admin_platform
    sign_in(page, platform)
    writes = record_writes(page)
    # -- a broken file is refused with the reason, nothing stored; then the scan ---------------
    page.evaluate(
        """() => {
          const data = new DataTransfer();
          data.items.add(new File(["0.1,0.2\\n"], "broken.csv"));
          const drop = document.querySelector("[data-testid=upload-drop]");
          drop.dispatchEvent(new DragEvent("drop", { dataTransfer: data, bubbles: true }));
        }"""
    )
    page.get_by_test_id("upload-name").fill(OBJECT)
    page.get_by_test_id("upload-start").click()
    page.get_by_test_id("upload-error").wait_for(timeout=TIMEOUT_MS)
    assert "broken.csv: line 1: 2 values" in page.get_by_test_id("upload-error").inner_text()
    status = upload_frame(page, tmp_path, OBJECT)
    assert f"{int(valid(full_frame()).sum()):,} points" in status
    assert "support plane found" in status
    shot(page, "admin-12-upload")
    page.get_by_test_id("upload-open").click()
    wait_page(page, "object")
    assert page.get_by_test_id("segmentation-status").inner_text() in (
        "queued",
        "running",
        "succeeded",
    )
    page.get_by_test_id("segmentation-status").filter(has_text="succeeded").wait_for(
        timeout=TIMEOUT_MS
    )
    status, result, progress = segmentation_job(platform, OBJECT)
    assert status == "succeeded" and progress["percent"] == 100.0, (status, progress)
    wait_until(page, "window.__admin.supervoxels().length > 1000", timeout_ms=TIMEOUT_MS)
    labels = scene_labels(platform, OBJECT)
    assert len(np.unique(labels)) == result["supervoxels"]
    shown = {sv["id"] for sv in page.evaluate("window.__admin.supervoxels()")}
    assert np.isin(labels, list(shown)).mean() > 0.95  # all but specks are drawn
    # -- two parts from supervoxels, a two-step manual, a fold ----------------------------------
    for name, target, label in (("part_1", LEVER, "lever"), ("part_2", BUTTON, "button")):
        create_part(page, platform, labels, object_name=OBJECT, name=name, target=target,
                    label=label, revolute=name == "part_1")  # fmt: skip
    part_1 = part_points(platform, OBJECT, "part_1")[1]
    assert part_1.joint is not None and part_1.joint["range"] == pytest.approx([0.0, np.pi / 4])
    shot(page, "admin-13-parts")
    lever_text = "Pull the lever down to brew a shot."
    button_text = "Press the button to start the pump."
    write_manual(page, [("part_1 (lever)", lever_text), ("part_2 (button)", button_text)])
    page.get_by_test_id("object-fold").select_option("2")
    wait_until(page, "document.querySelector('[data-testid=object-fold]').value === '2'")
    shot(page, "admin-14-manual")
    steps = dict(
        platform.query(
            "SELECT s.instruction, s.id FROM manual_steps s JOIN manuals m ON m.id = s.manual_id"
            " JOIN objects o ON o.id = m.object_id WHERE o.name = :o",
            o=OBJECT,
        )
    )
    assert set(steps) == {lever_text, button_text}

    # -- a study of the two new tasks, with an invite link --------------------------------------
    open_route(page, "studies", "studies")
    page.get_by_test_id("study-name").fill(STUDY)
    page.get_by_test_id("study-title").fill("New espresso machine")
    page.get_by_test_id("study-target").fill("3")
    page.get_by_test_id("study-session-size").fill("2")
    page.get_by_test_id("study-task-filter").fill(OBJECT)
    page.get_by_test_id("study-choose-shown").click()
    assert page.get_by_test_id("study-task-count").inner_text() == "2 task(s) chosen"
    shot(page, "admin-15-new-study")
    page.get_by_test_id("study-create").click()
    wait_page(page, "study")
    page.get_by_test_id("link-kind").select_option("invite")
    page.get_by_test_id("link-label").fill("first wave")
    page.get_by_test_id("link-create").click()
    link = page.locator("[data-testid^='link-url-']").first
    link.wait_for(timeout=TIMEOUT_MS)
    url = link.input_value()
    assert url.startswith(f"{platform.base_url}/?invite=")
    ((study_id,),) = platform.query("SELECT id FROM studies WHERE name = :n", n=STUDY)

    # -- two workers demonstrate the new tasks in the editor ------------------------------------
    served: list[int] = []
    for moves in (1, 3):
        worker = new_worker_page(browser)
        served += demonstrate(worker, url, tasks=2, moves=moves)
        worker.context.close()
    stored = platform.query(
        "SELECT a.step_id, d.id FROM crowd_demonstrations d JOIN assignments a"
        " ON a.id = d.assignment_id WHERE a.id IN (" + ",".join(map(str, served)) + ")"
    )
    assert sorted(step for step, _ in stored) == sorted(list(steps.values()) * 2)

    # -- pause: the link refuses a new worker with a page that says so; resume lets one in ------
    page.get_by_test_id("study-toggle").click()
    page.get_by_test_id("study-status").filter(has_text="paused").wait_for(timeout=TIMEOUT_MS)
    before = sessions_of(platform, study_id)
    refused = new_worker_page(browser)
    refused.goto(url)
    refused.locator("text=is paused").first.wait_for(timeout=TIMEOUT_MS)
    shot(refused, "admin-16-paused-link")
    assert sessions_of(platform, study_id) == before
    page.get_by_test_id("study-toggle").click()
    page.get_by_test_id("study-status").filter(has_text="active").wait_for(timeout=TIMEOUT_MS)
    refused.goto(url)  # resumed: the link opens a session again
    pass_intro(refused)
    wait_ready(refused)
    assert sessions_of(platform, study_id) == before + 1
    refused.context.close()
    page.locator("[data-testid^='link-revoke-']").first.click()
    page.locator("[data-testid^='link-revoke-']").first.click()  # the confirming click
    page.locator("text=revoked").first.wait_for(timeout=TIMEOUT_MS)
    late = new_worker_page(browser)
    late.goto(url)
    late.locator("text=withdrawn").first.wait_for(timeout=TIMEOUT_MS)
    late.context.close()
    open_route(page, f"studies/{study_id}", "study")
    done = page.get_by_test_id("study-figures").inner_text()
    assert "4 of 6 demonstrations" in done and "3 session(s) started, 2 completed" in done
    page.evaluate("document.querySelector('.admin-main').scrollTo(0, 0)")
    shot(page, "admin-17-study")
    # the completion rule (issue 24.5): shown, and edited as a percentage
    rule = page.get_by_test_id("study-completion-rule")
    assert "at least 2 of its 2 tasks" in rule.inner_text()
    page.get_by_test_id("study-edit-share").fill("50")
    page.get_by_test_id("study-save").click()
    rule.filter(has_text="at least 1 of its 2 tasks").wait_for(timeout=TIMEOUT_MS)
    ((share,),) = platform.query(
        "SELECT min_demonstrated_share FROM studies WHERE id = :i", i=study_id
    )
    assert share == 0.5

    # -- quality: the DTW-MT of each demonstration; reject one ----------------------------------
    lever_step = steps[lever_text]
    open_route(page, f"quality/tasks/{lever_step}", "task")
    distances = [
        float(v)
        for v in page.locator("[data-testid^='demonstrations-row-'] .dtw").evaluate_all(
            "cells => cells.map(c => c.dataset.dtw)"
        )
    ]
    assert len(distances) == 1 and distances[0] > 0  # the other one is τ*
    far = page.locator("[data-testid^='demonstrations-row-']").filter(has=page.locator(".dtw"))
    far_id = int(far.first.get_attribute("data-testid").rsplit("-", 1)[1])
    page.get_by_test_id(f"reason-{far_id}").fill("pushed instead of pulling")
    page.get_by_test_id(f"reject-{far_id}").click()
    page.get_by_test_id(f"accept-{far_id}").wait_for(timeout=TIMEOUT_MS)
    shot(page, "admin-18-quality")

    # -- an expert demonstration in the editor's expert mode ------------------------------------
    page.get_by_test_id("record-expert").click()
    wait_page(page, "expert")
    assert page.get_by_test_id("expert-instruction").inner_text() == lever_text
    page.get_by_test_id("timeline-waypoint-1").click()
    before_drag = page.evaluate("window.__admin.model().waypoints[1].translation.slice()")
    start = page.evaluate("window.__admin.screenOf('gizmo-x', 0)")
    assert start is not None, "the gizmo is not on the screen"
    page.mouse.move(start["x"], start["y"])
    page.mouse.down()
    page.mouse.move(start["x"] + 40, start["y"], steps=5)
    page.mouse.up()
    expert_waypoints = page.evaluate(
        "window.__admin.model().waypoints.map(w => ({gripper: w.gripper,"
        " translation: [...w.translation], rotation: [...w.rotation]}))"
    )
    assert expert_waypoints[1]["translation"] != before_drag
    shot(page, "admin-19-expert")
    page.get_by_test_id("submit").click()
    wait_page(page, "task")
    assert "admin" in page.get_by_test_id("task-experts").inner_text()

    # -- export the study: the zip and the JSON --------------------------------------------------
    open_route(page, "export", "export")
    page.get_by_test_id("export-study").select_option(str(study_id))
    with page.expect_download(timeout=TIMEOUT_MS) as download:
        page.get_by_test_id("export-download").click()
    with zipfile.ZipFile(io.BytesIO(Path(download.value.path()).read_bytes())) as archive:
        archive.extractall(tmp_path / "export")
    page.get_by_test_id("export-format").select_option("json")
    with page.expect_download(timeout=TIMEOUT_MS) as download:
        page.get_by_test_id("export-download").click()
    records = json.loads(Path(download.value.path()).read_text())["data"]
    shot(page, "admin-20-export")
    exported = read_dataset(tmp_path / "export" / "robobarista")
    assert set(exported.objects) == {OBJECT}  # by study: the study's object only
    obj = exported.objects[OBJECT]
    engine, blobs = database(platform)
    try:
        with Session(engine) as db:
            row = db.scalar(sa.select(models.Object).where(models.Object.name == OBJECT))
            assert row is not None
            world = np.asarray(decode_array(blobs.get(row.scene.points_hash)))
            for part in row.parts:  # the part's points are its scan points in its frame
                indices = np.asarray(decode_array(blobs.get(part.indices_hash)))
                origin, rotation = np.asarray(part.frame_origin), np.asarray(part.frame_rotation)
                in_frame = (world[indices] - origin) @ rotation
                got = obj.parts[part.name].points.xyz
                assert np.allclose(got, in_frame, atol=1e-6), part.name
                assert obj.parts[part.name].label == part.label
            rejected = db.get(models.CrowdDemonstration, far_id)
            assert rejected is not None and rejected.review == "rejected"
            object_id = row.id
    finally:
        engine.dispose()
    assert [(s.part_id, s.instruction) for s in obj.manuals[0].steps] == [
        ("part_1", lever_text),
        ("part_2", button_text),
    ]
    crowd = {d.uuid for d in obj.crowd}
    assert len(crowd) == 3 and rejected.uuid not in crowd  # 4 submitted, 1 rejected
    (expert,) = obj.expert
    assert (expert.part_id, expert.manual_id, expert.step) == ("part_1", "manual_001", 0)
    assert expert.worker_id == "admin"
    assert len(records) == 3
    for record in records:
        assert record["object_id"] == object_id and record["object"] == OBJECT
        assert record["study"] == STUDY and record["study_id"] == study_id
        assert record["instruction"] in {lever_text, button_text}
        assert record["seed"]["case"] in {"other_object_same_fold", "expert_same_object",
                                          "crowd_same_object", "default"}  # fmt: skip
        assert (record["seed"]["trajectory"] is None) == (record["seed"]["case"] == "default")

    # -- every write the owner made is in the audit log ------------------------------------------
    actions = Counter(audit_actions(platform))
    expected: Counter[str] = Counter()
    for write in writes:
        matches = [action for pattern, action in WRITE_ACTIONS if re.search(pattern, write)]
        assert matches, f"{write}: no audit action expected (add it to WRITE_ACTIONS)"
        expected[matches[0]] += 1
    for action, count in expected.items():
        logged = sum(actions[a] for a in action.split("|"))
        assert logged >= count, f"{count} × {action} made, {logged} in the audit log"
    assert actions["study.pause"] == 1 and actions["study.resume"] == 1
    assert actions["expert.create"] == 1 and actions["part.create"] >= 2


# -- issue 28: the jobs, models and API keys pages ----------------------------------------------
def _audit_after(platform: LocalPlatform, action: str) -> list[Any]:
    rows = platform.query("SELECT after FROM audit_log WHERE action = :a ORDER BY id", a=action)
    return [_json(row[0]) for row in rows]


def _confirm(page: Any, test_id: str) -> None:
    """A button that asks once more (``confirmButton``): click, then click again."""
    button = page.get_by_test_id(test_id)
    button.click()
    button.click()


def test_jobs_models_and_api_keys_pages(page: Any, admin_platform: LocalPlatform) -> None:
    ids = seed_learning_rows(admin_platform)
    sign_in(page, admin_platform)
    # Jobs: every job with its state, progress, holder; the failed one's skipped rows
    open_route(page, "jobs", "jobs")
    for key in ("failed", "running", "cancelled"):
        page.get_by_test_id(f"jobs-row-{ids[key]}").wait_for(timeout=TIMEOUT_MS)
    running = ids["running"]
    assert page.get_by_test_id(f"job-status-{running}").inner_text() == "running"
    label = page.get_by_test_id(f"job-progress-{running}-label").inner_text()
    assert "42 %" in label and "train" in label and "fold 2" in label, label
    assert page.get_by_test_id(f"job-progress-{running}").get_attribute("aria-valuenow") == "42"
    row = page.get_by_test_id(f"jobs-row-{running}").inner_text()
    assert "e2e-host:4243, lease until" in row, row
    assert page.get_by_test_id(f"job-skipped-count-{ids['failed']}").inner_text() == "2 skipped"
    assert page.get_by_test_id("retrain-now").is_enabled()
    shot(page, "admin-20-jobs")
    open_route(page, f"jobs/{ids['failed']}", "job")
    assert "cannot train" in page.get_by_test_id("job-error").inner_text()
    assert page.locator("[data-testid^='skipped-row-']").count() == 2
    assert SKIP_REASON in page.get_by_test_id(f"skipped-row-{ids['demo']}").inner_text()
    link = page.get_by_test_id(f"skipped-link-{ids['demo']}")
    assert link.get_attribute("href") == f"#/quality/tasks/{ids['demo_step']}"
    shot(page, "admin-21-job")
    link.click()
    wait_page(page, "task")  # the skipped demonstration's review
    # retry the cancelled segmentation: a new queued job that names it
    open_route(page, "jobs", "jobs")
    page.get_by_test_id(f"job-retry-{ids['cancelled']}").click()
    page.get_by_text(f"(a retry of job {ids['cancelled']})").wait_for(timeout=TIMEOUT_MS)
    (retry,) = admin_platform.query(
        "SELECT id, payload FROM jobs WHERE kind = 'scene.segment' AND id > :i",
        i=ids["cancelled"],
    )
    assert _json(retry[1]) == {"scene_id": 999999, "retry_of": ids["cancelled"]}
    page.get_by_test_id(f"jobs-row-{retry[0]}").wait_for(timeout=TIMEOUT_MS)
    # Models: which serves, the metrics' spread, the guard's refusal and its reason
    open_route(page, "models", "models")
    refused, serving = ids["refused"], ids["serving"]
    assert page.get_by_test_id("serving-version").inner_text() == f"v{serving}"
    assert page.get_by_test_id(f"model-status-{serving}").inner_text() == "serving"
    assert REFUSAL in page.get_by_test_id(f"model-reason-{refused}").inner_text()
    assert "64.2 ± 7.9 %" in page.get_by_test_id(f"models-row-{refused}").inner_text()
    shot(page, "admin-22-models")
    open_route(page, f"models/{refused}", "model")
    assert page.get_by_test_id("model-decision-reason").inner_text() == REFUSAL
    figures = page.get_by_test_id("model-figures").inner_text()
    assert "64.2 ± 7.9 %" in figures and "67.2 ± 7.6 %" in figures, figures
    plot = page.get_by_test_id("model-plot-accuracy_curves.png")
    assert plot.evaluate("img => img.complete && img.naturalWidth") > 0
    shot(page, "admin-23-model")
    # promote it by hand with a reason, then roll back with another: both audited
    page.get_by_test_id("promote").click()  # no reason yet: refused by the page
    page.get_by_text("Give a reason first").wait_for(timeout=TIMEOUT_MS)
    page.get_by_test_id("promote-reason").fill("the refusal is within the fold spread")
    page.get_by_test_id("promote").click()
    page.get_by_test_id(f"model-status-{refused}").filter(has_text="serving").wait_for()
    assert _audit_after(admin_platform, "model.promote") == [
        {"serving": refused, "reason": "the refusal is within the fold spread"}
    ]
    page.get_by_test_id("rollback-reason").fill("robots drop cups with it")
    page.get_by_test_id("rollback").click()
    wait_until(page, f"location.hash === '#/models/{serving}'", timeout_ms=TIMEOUT_MS)
    wait_page(page, "model")
    assert _audit_after(admin_platform, "model.rollback") == [
        {"serving": serving, "reason": "robots drop cups with it"}
    ]
    # API keys: created and shown once, used by a robot, revoked
    open_route(page, "api-keys", "api-keys")
    page.get_by_test_id("api-key-name").fill("arm-1 kitchen")
    page.get_by_test_id("api-key-create").click()
    key = page.get_by_test_id("api-key-shown").inner_text(timeout=TIMEOUT_MS)
    assert key.startswith("rbk_") and len(key) > 40
    assert "will not be shown again" in page.get_by_test_id("api-key-warning").inner_text()
    assert page.get_by_test_id("api-key-copy").is_visible()
    (key_id,) = admin_platform.query("SELECT id FROM api_keys WHERE name = 'arm-1 kitchen'")[0]
    assert page.get_by_test_id(f"api-key-used-{key_id}").inner_text() == "never"
    shot(page, "admin-24-api-keys")
    body = {"points": [[0.0, 0.0, 0.01]] * 5, "instruction": "push the button"}
    answer = page.request.post(
        f"{admin_platform.base_url}/api/v1/predict", data=body, headers={"X-API-Key": key}
    )
    assert answer.status in (200, 503), answer.text()  # 503: the model is still loading
    open_route(page, "models", "models")
    open_route(page, "api-keys", "api-keys")
    assert page.get_by_test_id("api-key-shown").count() == 0  # shown once only
    assert key[:10] in page.get_by_test_id(f"api-keys-row-{key_id}").inner_text()
    assert page.get_by_test_id(f"api-key-used-{key_id}").inner_text() != "never"
    _confirm(page, f"api-key-revoke-{key_id}")
    page.get_by_test_id(f"api-key-state-{key_id}").filter(has_text="revoked").wait_for()
    refused_call = page.request.post(
        f"{admin_platform.base_url}/api/v1/predict", data=body, headers={"X-API-Key": key}
    )
    assert refused_call.status == 401
    # an unknown address is not another page
    open_route(page, "nowhere/at/all", "not-found")
    assert page.get_by_test_id("not-found-hash").inner_text() == "#/nowhere/at/all"
    shot(page, "admin-25-not-found")
    page.get_by_test_id("not-found-back").click()
    wait_page(page, "objects")
    # a labeller reads jobs and models; owners' actions are disabled, API keys not shown
    from server.services.admins import create_admin

    engine, _ = database(admin_platform)
    with Session(engine) as db:
        create_admin(db=db, username="reader", password="reader-password-1", role="labeller")
    engine.dispose()
    page.get_by_test_id("sign-out").click()
    page.get_by_test_id("login").wait_for()
    sign_in(page, admin_platform, "reader", "reader-password-1")
    assert (
        page.get_by_test_id("nav-jobs").is_visible()
        and page.get_by_test_id("nav-api-keys").count() == 0
    )
    open_route(page, "jobs", "jobs")
    assert page.get_by_test_id("retrain-now").is_disabled()
    assert page.get_by_test_id(f"job-retry-{ids['failed']}").is_disabled()
    open_route(page, f"models/{refused}", "model")
    assert page.get_by_test_id("promote").is_disabled()
    page.evaluate("location.hash = '#/api-keys'")
    wait_page(page, "objects")  # sent back: the keys are the owner's
