"""The scene PLY the editor loads: its bytes are pinned by golden files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robobarista_core.pointcloud_io import CloudFormat, read_cloud
from server.pointcloud import ply_bytes

#: Written by the server's own PLY writer from before it called robobarista_core's encoder
#: (server/pointcloud.py at commit 1b3ac9f); three.js's PLYLoader reads these bytes in the
#: editor (tests/e2e render them). Regenerate only for a deliberate change of what the
#: browser receives, with:  python -m tests.server.test_pointcloud
GOLDEN = Path(__file__).parent / "golden"


def _golden_scenes() -> dict[str, tuple[np.ndarray, np.ndarray | None]]:
    """File name -> (xyz, rgb): doubles (rounded to float32 on the wire) with colours;
    float32 values without colours."""
    xyz32 = np.array(
        [[0.5, -1.25, 2.0], [0.1, 0.2, 0.3], [-3.0, 0.0, 1e-3], [7.75, -0.0625, 4.5]],
        dtype=np.float32,
    ).astype(np.float64)
    xyz64 = np.array([[0.1, 0.2, 0.3], [1.0 / 3, 2.0, 1e-9], [-5.5, 0.0, 2.25]])
    rgb = np.array([[255, 0, 10], [1, 2, 3], [128, 64, 32]], dtype=np.uint8)
    return {"browser_scene_rgb.ply": (xyz64, rgb), "browser_scene_xyz.ply": (xyz32, None)}


def test_browser_scene_ply_bytes_equal_the_golden_files() -> None:
    """Binary little-endian; float x, y, z; uchar red, green, blue where there are colours;
    no comment and no other property."""
    for name, (xyz, rgb) in _golden_scenes().items():
        data = ply_bytes(xyz, rgb)
        assert data == (GOLDEN / name).read_bytes(), name
        cloud = read_cloud(data)
        assert cloud.format is CloudFormat.PLY_BINARY_LITTLE_ENDIAN
        assert np.array_equal(cloud.points, xyz.astype(np.float32).astype(np.float64)), name
        assert dict(cloud.properties) == {}, name
        if rgb is None:
            assert cloud.colours is None, name
        else:
            assert cloud.colours is not None and np.array_equal(cloud.colours, rgb), name


if __name__ == "__main__":  # regenerate the golden files (see GOLDEN)
    for golden_name, (golden_xyz, golden_rgb) in _golden_scenes().items():
        (GOLDEN / golden_name).write_bytes(ply_bytes(golden_xyz, golden_rgb))
        print(GOLDEN / golden_name)
