"""The admin dashboard in real headless Chromium against the real app under uvicorn.

An owner signs in; every page renders (a screenshot of each under test-artifacts/e2e/);
a labeller invited from the accounts page sees no owner page. A scan (a 640×480 Kinect
frame of an espresso machine on a counter, made with the synthetic generator's sensor
model) is dropped in with a progress bar, segmented by its job (run by a real
``robobarista worker`` beside the server), two parts are picked from supervoxels in 3D, a
two-step manual is written, the object is put in a fold — each write in the audit log.
In the quality view a demonstration is rejected and the export leaves it out unless asked.
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sqlalchemy as sa
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import read_dataset
from robobarista_core.pointcloud_io import CloudFormat
from server import models
from server.blobstore import BlobStore
from server.db import make_engine
from server.harness import LocalPlatform, wait_until
from server.pointcloud import decode_array
from tests.e2e.conftest import shot
from tests.server.scans import full_frame, scan_bytes, valid

PASSWORD = "owner-password-e2e"
TIMEOUT_MS = 60_000
LEVER = 0  # the espresso machine's parts in the synthetic scan: lever, steam wand, knob, button
BUTTON = 3


@pytest.fixture(scope="module")
def admin_platform(
    tmp_path_factory: pytest.TempPathFactory, dataset: Path
) -> Iterator[LocalPlatform]:
    settings = {"ROBOBARISTA_FIRST_ADMIN_PASSWORD": PASSWORD}
    data = tmp_path_factory.mktemp("data-admin")
    with LocalPlatform(
        dataset=dataset, data_dir=data, settings=settings, workers=("segmenter",)
    ) as running:
        yield running


def sign_in(
    page: Any, platform: LocalPlatform, username: str = "admin", password: str = PASSWORD
) -> None:
    page.goto(f"{platform.base_url}/admin/")
    page.get_by_test_id("login").wait_for(timeout=TIMEOUT_MS)
    page.get_by_test_id("login-username").fill(username)
    page.get_by_test_id("login-password").fill(password)
    page.get_by_test_id("login-submit").click()
    wait_page(page, "objects")


def wait_page(page: Any, name: str) -> None:
    wait_until(
        page,
        f"window.__admin && window.__admin.page === {json.dumps(name)} && window.__admin.ready",
        timeout_ms=TIMEOUT_MS,
    )


def open_route(page: Any, route: str, name: str) -> None:
    page.evaluate(f"location.hash = {json.dumps('#/' + route)}")
    wait_page(page, name)


def database(platform: LocalPlatform) -> tuple[sa.Engine, BlobStore]:
    return make_engine(platform.database_url), BlobStore(platform.data_dir / "blobs")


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
    shot(page, "admin-10-task")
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
    assert nav == ["nav-objects", "nav-quality", "nav-workers", "nav-folds"]
    page.evaluate("location.hash = '#/export'")
    wait_page(page, "objects")  # sent back: exports are the owner's
    open_route(page, "objects/1", "object")
    assert page.get_by_test_id("object-fold").evaluate("e => e.tagName") == "SPAN"  # not a select


# -- scenes in, parts and a manual ----------------------------------------------------------------
def _owners(indices: np.ndarray) -> np.ndarray:
    """The part (0, 1, ...; negative: body, support) each scene point of the upload shows."""
    frame = full_frame()
    return frame.owner[valid(frame)][indices]


def _pick(page: Any, labels: np.ndarray, part: int) -> list[dict[str, Any]]:
    """Visible supervoxels that are mostly points of synthetic part ``part``, most first."""
    owners = _owners(np.arange(len(labels)))
    found = []
    for sv in page.evaluate("window.__admin.supervoxels()"):
        if sv["screen"] is None:
            continue
        mine = owners[labels == sv["id"]]
        share = float(np.mean(mine == part)) if len(mine) else 0.0
        if share > 0.6:
            found.append((int(np.sum(mine == part)), sv))
    return [sv for _, sv in sorted(found, key=lambda x: -x[0])]


def _part_points(platform: LocalPlatform, name: str, part: str) -> tuple[np.ndarray, models.Part]:
    engine, blobs = database(platform)
    try:
        with Session(engine) as db:
            row = db.scalar(
                sa.select(models.Part)
                .join(models.Object, models.Part.object_id == models.Object.id)
                .where(models.Object.name == name, models.Part.name == part)
            )
            assert row is not None, f"{name}/{part} was not stored"
            db.expunge(row)
            return np.asarray(decode_array(blobs.get(row.indices_hash))), row
    finally:
        engine.dispose()


def test_a_scan_is_uploaded_segmented_and_labelled(
    page: Any, admin_platform: LocalPlatform, tmp_path: Path
) -> None:
    sign_in(page, admin_platform)
    # a broken file, dropped: refused with the reason, nothing stored
    page.evaluate(
        """() => {
          const data = new DataTransfer();
          data.items.add(new File(["0.1,0.2\\n"], "broken.csv"));
          const drop = document.querySelector("[data-testid=upload-drop]");
          drop.dispatchEvent(new DragEvent("drop", { dataTransfer: data, bubbles: true }));
        }"""
    )
    page.get_by_test_id("upload-name").fill("obj950")
    page.get_by_test_id("upload-start").click()
    error = page.get_by_test_id("upload-error")
    error.wait_for(timeout=TIMEOUT_MS)
    assert "broken.csv: line 1: 2 values" in error.inner_text()
    # the whole frame, as a binary PLY
    scan = tmp_path / "espresso_machine_frame.ply"
    scan.write_bytes(scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN, full_frame()))
    page.get_by_test_id("upload-file").set_input_files(str(scan))
    page.get_by_test_id("upload-up").select_option("camera")  # one depth frame
    page.get_by_test_id("upload-start").click()
    page.get_by_test_id("upload-open").wait_for(timeout=TIMEOUT_MS)
    assert page.get_by_test_id("upload-progress").get_attribute("aria-valuenow") == "100"
    status = page.get_by_test_id("upload-status").inner_text()
    assert (
        f"{int(valid(full_frame()).sum()):,} points" in status and "support plane found" in status
    )
    shot(page, "admin-11-upload")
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
    status, result, progress = segmentation_job(admin_platform, "obj950")
    assert status == "succeeded" and progress["percent"] == 100.0, (status, progress)
    wait_until(page, "window.__admin.supervoxels().length > 1000", timeout_ms=TIMEOUT_MS)
    shown = {sv["id"] for sv in page.evaluate("window.__admin.supervoxels()")}
    assert len(shown) <= result["supervoxels"]
    engine, blobs = database(admin_platform)
    with engine.connect() as c:
        scene_id, labels_hash = c.execute(
            sa.select(models.Object.scene_id, models.Scene.supervoxels_hash)
            .join(models.Scene, models.Object.scene_id == models.Scene.id)
            .where(models.Object.name == "obj950")
        ).one()
    engine.dispose()
    assert labels_hash is not None, "the segmentation stored no labels"
    labels = np.asarray(decode_array(blobs.get(labels_hash)))
    # the finest level of detail (64k of the frame's 247k points) shows every supervoxel
    # but specks: those it shows hold nearly all the points
    assert np.isin(labels, list(shown)).mean() > 0.95
    anonymous = page.evaluate(
        "async id => (await fetch('/api/v1/admin/scenes/' + id)).status", scene_id
    )
    assert anonymous == 401  # the token lives in the page's memory only

    for name, target, label in (("part_1", LEVER, "lever"), ("part_2", BUTTON, "button")):
        targets = _pick(page, labels, target)
        assert targets, f"no visible supervoxel on part {target} of the scan"
        first = targets[0]
        page.mouse.click(first["screen"]["x"], first["screen"]["y"])
        wait_until(page, "window.__admin.selection().length === 1")
        page.get_by_test_id("grow-selection").click()
        grown = page.evaluate("window.__admin.selection()")
        assert len(grown) > 1
        # Shift+click removes what it hits
        hit = page.evaluate("window.__admin.selection()")
        page.keyboard.down("Shift")
        page.mouse.click(first["screen"]["x"], first["screen"]["y"])
        page.keyboard.up("Shift")
        wait_until(page, f"window.__admin.selection().length < {len(hit)}")
        page.mouse.click(first["screen"]["x"], first["screen"]["y"])
        page.get_by_test_id("new-part-label").fill(label)
        if name == "part_1":
            page.get_by_test_id("joint-type").select_option("revolute")
            page.get_by_test_id("joint-axis").select_option("+z")
            page.get_by_test_id("joint-to").fill("45")
        page.get_by_test_id("create-part").click()
        page.get_by_test_id(f"part-row-{name}").wait_for(timeout=TIMEOUT_MS)
        indices, part = _part_points(admin_platform, "obj950", name)
        on_target = float(np.mean(_owners(indices) == target))
        assert on_target > 0.5, f"{name}: {on_target:.0%} of its points on the {label}"
        assert part.label == label
        page.get_by_test_id(f"part-row-{name}").click()  # deselect: back to a new part
    part_1 = _part_points(admin_platform, "obj950", "part_1")[1]
    assert part_1.joint is not None and part_1.joint["type"] == "revolute"
    assert part_1.joint["range"] == pytest.approx([0.0, np.pi / 4])
    shot(page, "admin-12-parts")

    # a two-step manual
    page.get_by_test_id("new-manual").click()
    page.get_by_test_id("manual-add-step-0").click()
    page.get_by_test_id("manual-0-step-0-part").select_option(label="part_1 (lever)")
    page.get_by_test_id("manual-0-step-0-text").fill("Pull the lever down to brew a shot.")
    page.get_by_test_id("manual-add-step-0").click()
    page.get_by_test_id("manual-0-step-1-part").select_option(label="part_2 (button)")
    page.get_by_test_id("manual-0-step-1-text").fill("Press the button to start the pump.")
    page.get_by_test_id("manual-save-0").click()
    page.get_by_test_id("manual-0").locator("text=manual_001").wait_for(timeout=TIMEOUT_MS)
    # the fold (an owner's select)
    page.get_by_test_id("object-fold").select_option("2")
    wait_until(
        page,
        "document.querySelector('[data-testid=object-fold]').value === '2'",
        timeout_ms=TIMEOUT_MS,
    )
    shot(page, "admin-13-manual")

    engine, _ = database(admin_platform)
    try:
        with Session(engine) as db:
            obj = db.scalar(sa.select(models.Object).where(models.Object.name == "obj950"))
            assert obj is not None and obj.fold_id == 2
            steps = [(s.part.name, s.instruction) for s in obj.manuals[0].steps]
            assert steps == [
                ("part_1", "Pull the lever down to brew a shot."),
                ("part_2", "Press the button to start the pump."),
            ]
            actions = db.scalars(
                sa.select(models.AuditEntry.action).where(models.AuditEntry.actor == "admin")
            ).all()
    finally:
        engine.dispose()
    for action in ("scene.upload", "scene.segment", "part.create", "manual.create", "object.fold"):
        assert action in actions, f"no {action} in the audit log: {actions}"
    assert actions.count("part.create") == 2


# -- quality and export ---------------------------------------------------------------------------
def test_a_rejected_demonstration_leaves_the_export(
    page: Any, admin_platform: LocalPlatform, tmp_path: Path
) -> None:
    sign_in(page, admin_platform)
    open_route(page, "quality", "quality")
    page.get_by_test_id("sort-median").click()  # the least agreement first
    page.locator("[data-testid^='tasks-row-']").first.click()
    wait_page(page, "task")
    rows = page.locator("[data-testid^='demonstrations-row-']")
    last = rows.nth(rows.count() - 1)  # sorted by DTW-MT to τ*: the farthest
    demo_id = int(last.get_attribute("data-testid").rsplit("-", 1)[1])
    page.get_by_test_id(f"reason-{demo_id}").fill("went for the wrong part")
    page.get_by_test_id(f"reject-{demo_id}").click()
    page.get_by_test_id(f"accept-{demo_id}").wait_for(timeout=TIMEOUT_MS)
    shot(page, "admin-14-rejected")
    engine, _ = database(admin_platform)
    with Session(engine) as db:
        demo = db.get(models.CrowdDemonstration, demo_id)
        assert demo is not None and demo.review == "rejected"
        assert demo.review_reason == "went for the wrong part"
        uuid = demo.uuid
    engine.dispose()

    open_route(page, "export", "export")
    for include in (False, True):
        if include:
            page.get_by_test_id("export-rejected").check()
        with page.expect_download(timeout=TIMEOUT_MS) as download:
            page.get_by_test_id("export-download").click()
        folder = tmp_path / f"export-{include}"
        with zipfile.ZipFile(io.BytesIO(Path(download.value.path()).read_bytes())) as archive:
            archive.extractall(folder)
        exported = read_dataset(folder / "robobarista")
        assert (uuid in {d.uuid for d in exported.demonstrations("crowd")}) is include
    shot(page, "admin-15-export")
