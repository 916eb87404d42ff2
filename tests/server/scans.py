"""Scene files for the upload tests: a simulated Kinect frame of an appliance on a counter.

``kinect_frame`` (tests/core/segmentation/scenes.py) ray-casts the kitchen scene with the
Kinect's noise and dropped pixels (NaN in the organized frame). ``small_frame`` is the
same scene at 160×120 (fast enough for every test); ``full_frame`` is 640×480.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from sqlalchemy.orm import Session

from robobarista_core.pointcloud_io import CloudFormat, encode_cloud
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.services import scenes
from tests.core.segmentation.scenes import KinectFrame, kinect_frame


@lru_cache(maxsize=1)
def small_frame() -> KinectFrame:
    return kinect_frame(width=160, height=120, seed=3)


@lru_cache(maxsize=1)
def full_frame() -> KinectFrame:
    return kinect_frame(seed=4)


def valid(frame: KinectFrame) -> np.ndarray:
    """(H·W,) which pixels have a point."""
    return np.all(np.isfinite(frame.points), axis=1)


def scan_bytes(
    fmt: CloudFormat, frame: KinectFrame | None = None, *, organized: bool = False
) -> bytes:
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
    )
    scenes.segment_scene(db=db, blobs=blobs, scene_id=obj.scene_id)
    return obj
