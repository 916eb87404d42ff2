"""Driving the admin dashboard in Chromium, shared by the admin end-to-end tests: sign in,
open pages, upload the synthetic Kinect frame, pick supervoxels into parts, write a
manual, and read what the platform stored."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import sqlalchemy as sa
from sqlalchemy.orm import Session

from robobarista_core.pointcloud_io import CloudFormat
from server import models
from server.blobstore import BlobStore
from server.db import make_engine
from server.harness import LocalPlatform, wait_until
from server.pointcloud import decode_array
from tests.server.scans import full_frame, scan_bytes, valid

PASSWORD = "owner-password-e2e"
TIMEOUT_MS = 60_000
LEVER = 0  # the espresso machine's parts in the synthetic scan: lever, steam wand, knob, button
BUTTON = 3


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


def upload_frame(page: Any, tmp_path: Path, object_name: str) -> str:
    """Upload the whole synthetic Kinect frame as a binary PLY on the objects page; the
    upload's status text."""
    scan = tmp_path / "espresso_machine_frame.ply"
    scan.write_bytes(scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN, full_frame()))
    page.get_by_test_id("upload-name").fill(object_name)
    page.get_by_test_id("upload-file").set_input_files(str(scan))
    page.get_by_test_id("upload-up").select_option("camera")  # one depth frame
    page.get_by_test_id("upload-start").click()
    page.get_by_test_id("upload-open").wait_for(timeout=TIMEOUT_MS)
    assert page.get_by_test_id("upload-progress").get_attribute("aria-valuenow") == "100"
    return str(page.get_by_test_id("upload-status").inner_text())


def scene_labels(platform: LocalPlatform, object_name: str) -> np.ndarray:
    """The supervoxel of each point of the object's scene, as the segmentation stored it."""
    engine, blobs = database(platform)
    try:
        with engine.connect() as c:
            labels_hash = c.execute(
                sa.select(models.Scene.supervoxels_hash)
                .join(models.Object, models.Object.scene_id == models.Scene.id)
                .where(models.Object.name == object_name)
            ).scalar_one()
    finally:
        engine.dispose()
    assert labels_hash is not None, "the segmentation stored no labels"
    return np.asarray(decode_array(blobs.get(labels_hash)))


def owners(indices: np.ndarray) -> np.ndarray:
    """The part (0, 1, ...; negative: body, support) each scene point of the upload shows."""
    frame = full_frame()
    return frame.owner[valid(frame)][indices]


def pick(page: Any, labels: np.ndarray, part: int) -> list[dict[str, Any]]:
    """Visible supervoxels that are mostly points of synthetic part ``part``, most first."""
    owner = owners(np.arange(len(labels)))
    found = []
    for sv in page.evaluate("window.__admin.supervoxels()"):
        if sv["screen"] is None:
            continue
        mine = owner[labels == sv["id"]]
        share = float(np.mean(mine == part)) if len(mine) else 0.0
        if share > 0.6:
            found.append((int(np.sum(mine == part)), sv))
    return [sv for _, sv in sorted(found, key=lambda x: -x[0])]


def part_points(platform: LocalPlatform, name: str, part: str) -> tuple[np.ndarray, models.Part]:
    """The scene indices of a stored part, and its row."""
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


def create_part(
    page: Any,
    platform: LocalPlatform,
    labels: np.ndarray,
    *,
    object_name: str,
    name: str,
    target: int,
    label: str,
    revolute: bool = False,
) -> None:
    """On the labelling page: click a supervoxel of synthetic part ``target``, grow the
    selection by its neighbours, Shift+click one out and back in, label it (a revolute
    joint of 45° about +z if asked) and create the part; most of its points must lie on
    the target."""
    targets = pick(page, labels, target)
    assert targets, f"no visible supervoxel on part {target} of the scan"
    first = targets[0]
    page.mouse.click(first["screen"]["x"], first["screen"]["y"])
    wait_until(page, "window.__admin.selection().length === 1")
    page.get_by_test_id("grow-selection").click()
    grown = page.evaluate("window.__admin.selection()")
    assert len(grown) > 1
    page.keyboard.down("Shift")  # Shift+click removes what it hits
    page.mouse.click(first["screen"]["x"], first["screen"]["y"])
    page.keyboard.up("Shift")
    wait_until(page, f"window.__admin.selection().length < {len(grown)}")
    page.mouse.click(first["screen"]["x"], first["screen"]["y"])
    page.get_by_test_id("new-part-label").fill(label)
    if revolute:
        page.get_by_test_id("joint-type").select_option("revolute")
        page.get_by_test_id("joint-axis").select_option("+z")
        page.get_by_test_id("joint-to").fill("45")
    page.get_by_test_id("create-part").click()
    page.get_by_test_id(f"part-row-{name}").wait_for(timeout=TIMEOUT_MS)
    indices, part = part_points(platform, object_name, name)
    on_target = float(np.mean(owners(indices) == target))
    assert on_target > 0.5, f"{name}: {on_target:.0%} of its points on the {label}"
    assert part.label == label
    page.get_by_test_id(f"part-row-{name}").click()  # deselect: back to a new part


def write_manual(page: Any, steps: list[tuple[str, str]]) -> None:
    """A new manual of the open object with ``steps`` (part option label, instruction)."""
    page.get_by_test_id("new-manual").click()
    for k, (part, text) in enumerate(steps):
        page.get_by_test_id("manual-add-step-0").click()
        page.get_by_test_id(f"manual-0-step-{k}-part").select_option(label=part)
        page.get_by_test_id(f"manual-0-step-{k}-text").fill(text)
    page.get_by_test_id("manual-save-0").click()
    page.get_by_test_id("manual-0").locator("text=manual_001").wait_for(timeout=TIMEOUT_MS)


def audit_actions(platform: LocalPlatform, actor: str = "admin") -> list[str]:
    engine, _ = database(platform)
    try:
        with engine.connect() as c:
            return list(
                c.execute(
                    sa.select(models.AuditEntry.action)
                    .where(models.AuditEntry.actor == actor)
                    .order_by(models.AuditEntry.id)
                ).scalars()
            )
    finally:
        engine.dispose()
