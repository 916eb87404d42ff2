"""Scene files for the upload tests, made with the synthetic generator's sensor model.

``appliance_frame`` builds a whole appliance of the synthetic set on its support
(``robobarista_core.synth.scenes.build_scene``: an espresso machine on a counter before a
backsplash, its lever, steam wand, knob and button) and scans one organized 640×480
Kinect frame of it (``robobarista_core.synth.sensor.scan_view``): NaN where the sensor
sees nothing, colours, and the owner of every pixel (the support, the body, or part k).
``small_frame`` keeps every fourth pixel of every fourth row (a 160×120 frame, fast
enough for every test); ``full_frame`` is the whole frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from sqlalchemy.orm import Session

from robobarista_core.pointcloud_io import CloudFormat, encode_cloud
from robobarista_core.synth.catalog import KINDS
from robobarista_core.synth.scenes import build_scene
from robobarista_core.synth.sensor import SensorPose, SolidScene, scan_view
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.services import scenes

#: The synthetic appliance scanned (its slots: lever, steam wand, knob, button).
KIND = "espresso machine"


@dataclass(frozen=True)
class Frame:
    """An organized frame flattened row by row: ``points`` (H·W, 3) float64 in the
    camera's optical frame (x right, y down, z forward), NaN where there is no depth;
    ``colours`` (H·W, 3) uint8; ``owner`` (H·W,) the pixel's part index (0, 1, ...), or
    negative (support, body, no return); ``up`` (3,) the world's up in the camera frame."""

    points: NDArray[np.float64]
    colours: NDArray[np.uint8]
    owner: NDArray[np.int16]
    width: int
    height: int
    up: NDArray[np.float64]


@lru_cache(maxsize=1)
def _scan() -> tuple[
    NDArray[np.float32], NDArray[np.uint8], NDArray[np.int16], NDArray[np.float64]
]:
    kind = next(k for k in KINDS if k.name == KIND)
    rng = np.random.default_rng(7)
    size = tuple(float(np.mean(r)) for r in kind.size)
    specs, colours = [], []
    for slot in kind.slots:
        x = float(np.mean(slot.x)) * size[0] / 2
        z = float(np.mean(slot.z))
        mount = (
            np.array([x, 0.0, z * size[1]])
            if slot.face == "front"
            else np.array([x, z * size[2], size[1]])
        )
        spec = slot.styles[0](rng, mount)
        spec.mount = mount
        specs.append(spec)
        colours.append(str(slot.colours[0]))
    yaw = 0.2
    y = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    R = np.column_stack([np.cross(y, [0.0, 0.0, 1.0]), y, [0.0, 0.0, 1.0]])
    t = np.array([0.85, 0.05, -0.45])  # on a counter below and ahead of the sensor
    appliance = build_scene(kind, size, specs, colours, R, t, rng)  # type: ignore[arg-type]
    pose = SensorPose.looking_at(np.zeros(3), appliance.target)
    frame = scan_view(SolidScene(appliance.solids), pose, rng, patches=tuple(appliance.patches))
    up = pose.rotation.T @ np.array([0.0, 0.0, 1.0])
    return frame.xyz, frame.rgb, frame.owner, up


def _frame(step: int) -> Frame:
    xyz, rgb, owner, up = _scan()
    xyz, rgb, owner = xyz[::step, ::step], rgb[::step, ::step], owner[::step, ::step]
    height, width = owner.shape
    return Frame(
        np.asarray(xyz, dtype=np.float64).reshape(-1, 3),
        np.ascontiguousarray(rgb.reshape(-1, 3)),
        owner.reshape(-1),
        width,
        height,
        up,
    )


@lru_cache(maxsize=1)
def small_frame() -> Frame:
    return _frame(4)


@lru_cache(maxsize=1)
def full_frame() -> Frame:
    return _frame(1)


def valid(frame: Frame) -> NDArray[np.bool_]:
    """(H·W,) which pixels have a point."""
    return np.all(np.isfinite(frame.points), axis=1)


def scan_bytes(fmt: CloudFormat, frame: Frame | None = None, *, organized: bool = False) -> bytes:
    """The frame as a file of ``fmt``: organized (NaN pixels kept, PCD only) or only its
    valid points."""
    frame = frame or small_frame()
    if organized:
        return encode_cloud(
            frame.points, frame.colours, format=fmt, organized_shape=(frame.width, frame.height)
        )
    keep = valid(frame)
    return encode_cloud(frame.points[keep], frame.colours[keep], format=fmt)


def segmented_object(db: Session, blobs: BlobStore, settings: Settings, name: str) -> models.Object:
    """The small frame uploaded as object ``name`` (as an admin would) and segmented."""
    obj = scenes.add_scene(
        db=db,
        blobs=blobs,
        settings=settings,
        data=scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN),
        filename=f"{name}.ply",
        object_name=name,
        admin=None,
        segment=False,
        up="camera",
    )
    scenes.segment_scene(db=db, blobs=blobs, scene_id=obj.scene_id)
    return obj
