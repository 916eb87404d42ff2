"""A recorded execution as an MP4 video, rendered offscreen (no display, no GPU).

MuJoCo renders offscreen through EGL or OSMesa (``MUJOCO_GL=egl`` or ``osmesa``; with
neither set, EGL is tried first); frames are encoded with the ffmpeg that the
``imageio-ffmpeg`` wheel ships. Where no offscreen OpenGL is present,
:class:`VideoUnavailableError` says so and what to install.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from robobarista_core.errors import RobobaristaError
from robobarista_core.sim.execution import ApplianceSimulator, SimResult

#: The video's size (pixels) and how far (m) the camera stands from the part.
VIDEO_SIZE = (640, 480)
CAMERA_DISTANCE_M = 0.75


class VideoUnavailableError(RobobaristaError):
    """This machine cannot render offscreen (no EGL or OSMesa), or cannot encode MP4."""


def use_offscreen_rendering() -> str:
    """Choose the offscreen OpenGL backend (``MUJOCO_GL``, default EGL); MuJoCo reads it
    when first imported, so call this before anything imports ``mujoco``."""
    import sys

    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        return chosen
    if "mujoco" in sys.modules:
        return "(unset: mujoco was imported first)"
    os.environ["MUJOCO_GL"] = "egl"
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    return "egl"


def render_video(
    simulator: ApplianceSimulator, result: SimResult, out: str | Path, part_id: str
) -> Path:
    """Write the frames of ``result`` (executed with ``record=True``) to an MP4 at ``out``,
    the camera on ``part_id`` from the sensor's side. Returns the path written."""
    if not result.frames:
        raise RobobaristaError("the execution has no recorded frames: run it with record=True")
    backend = use_offscreen_rendering()
    try:
        import imageio_ffmpeg
    except ImportError as error:
        raise VideoUnavailableError(f"cannot encode MP4: {error}; install imageio-ffmpeg") from None
    import mujoco

    model, data = simulator.model, simulator.data
    width, height = VIDEO_SIZE
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as error:  # the GL libraries raise several kinds
        raise VideoUnavailableError(
            f"cannot render offscreen with MUJOCO_GL={backend}: {error}. Install EGL "
            "(Debian: libegl1 libegl-mesa0) or OSMesa (libosmesa6) and set MUJOCO_GL=egl "
            "or MUJOCO_GL=osmesa"
        ) from None
    camera = mujoco.MjvCamera()
    target = simulator.appliance.part_frames[part_id].origin_array
    # MuJoCo's camera looks along (azimuth, elevation): from the sensor's side, down a little.
    camera.lookat[:] = target
    camera.distance = CAMERA_DISTANCE_M
    camera.azimuth = math.degrees(math.atan2(target[1], target[0]))
    camera.elevation = -25.0
    fps = simulator.config.record_fps
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = imageio_ffmpeg.write_frames(
        str(path), (width, height), fps=fps, macro_block_size=8, output_params=["-an"]
    )
    writer.send(None)
    try:
        for frame in result.frames:
            simulator.pose(frame)
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera)
            writer.send(np.ascontiguousarray(renderer.render()))
    finally:
        writer.close()
        renderer.close()
    return path
