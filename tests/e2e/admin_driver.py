"""Driving the admin dashboard in Chromium, shared by the admin end-to-end tests: sign in,
open pages, upload the synthetic Kinect frame, pick supervoxels into parts, write a
manual, and read what the platform stored."""

from __future__ import annotations

import datetime as dt
import io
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


def _png() -> bytes:
    """A small plot, as the evaluation report's are (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(5, 3), dpi=80)
    axes.plot([0, 1, 2, 3, 4], [30, 48, 57, 62, 64], label="candidate")
    axes.plot([0, 1, 2, 3, 4], [31, 50, 60, 65, 67], label="serving")
    axes.set_xlabel("rank k")
    axes.set_ylabel("accuracy (%)")
    axes.legend()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    plt.close(figure)
    return buffer.getvalue()


def _figures(accuracy: tuple[float, float], dtw: tuple[float, float]) -> dict[str, Any]:
    return {
        "accuracy": {"mean": accuracy[0], "std": accuracy[1]},
        "per_instruction_dtw": {"mean": dtw[0], "std": dtw[1]},
        "per_manual_dtw": {"mean": dtw[0] + 2, "std": dtw[1]},
        "folds": [{"fold": k} for k in range(5)],
    }


#: The guard's refusal that issue 28 saw (its words, its numbers).
REFUSAL = (
    "not promoted: accuracy 64.2 % is 3.0 points below the serving model's 67.2 % (tolerance 1)"
)
SKIP_REASON = "waypoint 5: the gripper changes from open to holding while the pose moves"


def seed_learning_rows(platform: LocalPlatform) -> dict[str, int]:
    """What a few days of the learning loop leave, written straight into the platform's
    database: version 1 serving (similarity + weights fitted on today's data, so that
    the server can load it), version 2 a candidate the guard refused (figures of both,
    a plot, the table), a retrain job that failed having skipped two demonstrations, one
    running with progress, and a cancelled segmentation of a scene that does not exist
    (to retry: it fails at once). The jobs are inserted in their final states, so that
    the platform's worker claims none of them. Returns their ids."""
    from robobarista_core.learning import create, model_class
    from server.services import registry
    from server.services.sessions import utcnow
    from server.services.training_data import current_training_set

    engine, blobs = database(platform)
    try:
        with Session(engine, expire_on_commit=False) as db:
            name = "similarity-weights"
            training = current_training_set(db=db, blobs=blobs, model_name=name)
            model = create(name, model_class(name).config_class.quick()).fit(training.dataset)
            record = {**training.record, "model": name}
            first = registry.add_candidate(
                db=db, blobs=blobs, model=model, training=record, job_id=None, parent_id=None
            )
            first.metrics = _figures((67.2, 7.6), (14.1, 1.9))
            first.decision, first.decision_reason = "promoted", "nothing to compare with"
            db.commit()
            registry.promote(db=db, version_id=first.id)
            demos = db.scalars(
                sa.select(models.CrowdDemonstration).order_by(models.CrowdDemonstration.id).limit(2)
            ).all()
            now = utcnow()
            failed = models.Job(
                kind="retrain",
                status="failed",
                payload={"trigger": "20 new accepted demonstrations"},
                attempts=1,
                claimed_by="e2e-host:4242",
                claimed_at=now,
                finished_at=now,
                progress={"phase": "data", "percent": 5.0},
                error="the training data as a whole cannot train: 2 of 2 new rows skipped",
                result={"skipped": [{"demonstration": d.id, "reason": SKIP_REASON} for d in demos]},
            )
            running = models.Job(
                kind="retrain",
                status="running",
                payload={"trigger": "asked by admin"},
                attempts=1,
                claimed_by="e2e-host:4243",
                claimed_at=now,
                heartbeat_at=now,
                lease_until=now + dt.timedelta(hours=1),
                progress={"phase": "train", "percent": 42.0, "fold": 2, "message": "fitting"},
            )
            cancelled = models.Job(
                kind="scene.segment", status="cancelled", payload={"scene_id": 999999}
            )
            db.add_all([failed, running, cancelled])
            db.commit()
            second = registry.add_candidate(
                db=db,
                blobs=blobs,
                model=model,
                training=record,
                job_id=running.id,
                parent_id=first.id,
            )
            second.metrics = _figures((64.2, 7.9), (14.6, 2.1))
            second.evaluation = {
                "candidate": {"version": second.id, **second.metrics},
                "serving": {"version": first.id, **first.metrics},
            }
            second.decision, second.decision_reason = "refused", REFUSAL
            second.report = {
                "markdown": "| model | accuracy | DTW-MT |\n|---|---|---|\n"
                "| candidate | 64.2 ± 7.9 | 14.6 |\n| serving | 67.2 ± 7.6 | 14.1 |",
                "plots": {"accuracy_curves.png": blobs.put(_png())},
            }
            db.commit()
            return {
                "serving": first.id,
                "refused": second.id,
                "failed": failed.id,
                "running": running.id,
                "cancelled": cancelled.id,
                "demo": demos[0].id,
                "demo_step": int(demos[0].step_id or 0),
            }
    finally:
        engine.dispose()
