"""Scene segmentation of a 640×480 Kinect-like frame: reading, support plane, supervoxels.

    python benchmarks/segmentation.py [--input SCENE] [--repeats 3] [--out build/benchmarks]

Builds (or reads with ``--input``: a PLY, PCD or x,y,z[,r,g,b] file) an appliance scene:
an espresso machine, a toaster and a mug on a kitchen counter in front of a wall, seen by
a simulated Kinect (640×480, depth noise growing with the square of the range, dropped
pixels as NaN; ``tests/core/segmentation/scenes.py``), ~300k valid points. Then:

1. saves it as an organized binary_compressed PCD (PCL's default for Kinect frames) and
   times :func:`read_cloud` on it, against open3d's reader of the same file;
2. times the whole segmentation — :func:`estimate_support_plane` (with the sensor's up
   as the hint for an organized frame: the wall is the larger plane), the transform to the
   z-up world frame, :func:`supervoxels` (voxels, normals, adjacency, growth,
   connectivity) — against a baseline in the same process on the same cloud: open3d's
   ``voxel_down_sample`` + ``estimate_normals`` at the same voxel size and radius (the
   least any supervoxel method must do);
3. draws the supervoxels (random colours) and the plane's inliers as a PNG.

numba's compile (or cache load) is timed apart and excluded. The last line of the
output is one JSON object with the figures (``points``, ``supervoxels``, ``seconds``...).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from anywhere: import tests.core.*
    sys.path.insert(0, str(ROOT))

from robobarista_core.pointcloud_io import (  # noqa: E402
    CloudFormat,
    ScannedCloud,
    encode_cloud,
    read_cloud,
)
from robobarista_core.segmentation import (  # noqa: E402
    SENSOR_FRAME_UP,
    SupervoxelConfig,
    Supervoxels,
    SupportPlane,
    estimate_support_plane,
    supervoxels,
)
from tests.core.segmentation.scenes import kinect_frame  # noqa: E402

TARGET_SECONDS = 5.0


def _median_time(run: object, repeats: int, label: str) -> tuple[float, object]:
    """Median wall time of ``run()`` over ``repeats`` calls (a progress bar), and its result."""
    assert callable(run)
    times, result = [], None
    for _ in tqdm(range(repeats), desc=label, unit="run", file=sys.stderr):
        start = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def segment(
    points: np.ndarray,
    colours: np.ndarray | None,
    config: SupervoxelConfig,
    up_hint: tuple[float, float, float] | None,
) -> tuple[SupportPlane, Supervoxels]:
    """The benchmarked pipeline: plane, world frame, supervoxels."""
    plane = estimate_support_plane(points, up_hint=up_hint)
    return plane, supervoxels(plane.to_world(points), colours, config=config)


def baseline(points: np.ndarray, config: SupervoxelConfig) -> int:
    """open3d's voxel grid and normals on the same cloud (voxel count)."""
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    voxels = cloud.voxel_down_sample(config.voxel_size)
    voxels.estimate_normals(
        o3d.geometry.KDTreeSearchParamHybrid(radius=config.effective_normal_radius, max_nn=30)
    )
    return len(voxels.points)


def plot(
    path: Path,
    cloud: ScannedCloud,
    world: np.ndarray,
    plane: SupportPlane,
    segments: Supervoxels,
    title: str,
) -> None:
    """The colour image, the supervoxels (random colours) and the plane's inliers: as
    images from the sensor for an organized frame, else seen from the front and above."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(0)
    palette = rng.uniform(0.15, 1.0, (len(segments), 3))
    inlier = np.zeros(len(world), dtype=bool)
    inlier[plane.inliers] = True
    plane_colours = np.where(inlier[:, None], [0.75, 0.75, 0.75], [0.85, 0.15, 0.15])
    colours = np.full((len(world), 3), 0.5) if cloud.colours is None else cloud.colours / 255.0
    layers = [
        ("the scene's colours, supervoxel borders in black", colours),
        (f"{len(segments)} supervoxels", palette[segments.labels]),
        (f"support plane: {plane.inlier_count} inliers (grey)", plane_colours),
    ]
    figure, axes = plt.subplots(1, 3, figsize=(18, 5.2), dpi=80)
    for index, (axis, (name, values)) in enumerate(zip(axes, layers, strict=True)):
        if cloud.organized_shape is not None and cloud.pixel_indices is not None:
            width, height = cloud.organized_shape
            pixels = np.ones((height * width, 3))
            pixels[cloud.pixel_indices] = values
            image = pixels.reshape(height, width, 3)
            if index == 0:
                labels = np.full(height * width, -1)
                labels[cloud.pixel_indices] = segments.labels
                grid = labels.reshape(height, width)
                border = np.zeros((height, width), dtype=bool)
                border[:, 1:] |= (grid[:, 1:] != grid[:, :-1]) & (grid[:, :-1] >= 0)
                border[1:, :] |= (grid[1:, :] != grid[:-1, :]) & (grid[:-1, :] >= 0)
                image[border & (grid >= 0)] = 0.0
            axis.imshow(image, interpolation="nearest")
            axis.set_axis_off()
        else:
            order = np.argsort(world[:, 1])[::-1]
            axis.scatter(world[order, 0], world[order, 2], c=values[order], s=0.3)
            axis.set_xlabel("x (m)")
            axis.set_ylabel("z (m), up")
            axis.set_aspect("equal")
        axis.set_title(name)
    figure.suptitle(title)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path)
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--input", type=Path, default=None, help="a scene file to read instead")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs (the median counts)")
    parser.add_argument("--voxel-size", type=float, default=SupervoxelConfig.voxel_size)
    parser.add_argument("--seed-size", type=float, default=SupervoxelConfig.seed_size)
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "benchmarks")
    args = parser.parse_args(argv)
    config = SupervoxelConfig(voxel_size=args.voxel_size, seed_size=args.seed_size)
    figures: dict[str, object] = {}

    if args.input is None:
        print("building the 640×480 Kinect-like kitchen frame ...", flush=True)
        frame = kinect_frame()
        frame_bytes = encode_cloud(
            frame.points,
            frame.colours,
            format=CloudFormat.PCD_BINARY_COMPRESSED,
            organized_shape=(frame.width, frame.height),
        )
        source = "a simulated 640×480 Kinect frame (binary_compressed PCD)"
    else:
        frame_bytes = args.input.read_bytes()
        source = str(args.input)
    print(f"source: {source}, {len(frame_bytes) / 1e6:.1f} MB")

    # 1. reading
    read_seconds, cloud = _median_time(lambda: read_cloud(frame_bytes), 5, "read_cloud")
    with tempfile.TemporaryDirectory() as scratch:
        import open3d as o3d

        path = Path(scratch) / "frame.pcd"
        path.write_bytes(frame_bytes)
        open3d_read_seconds, _ = _median_time(
            lambda: o3d.io.read_point_cloud(path, remove_nan_points=True), 5, "open3d read"
        )
    assert isinstance(cloud, ScannedCloud)
    print(
        f"read {cloud.format}: {len(cloud)} valid points, {cloud.dropped} invalid dropped, "
        f"shape {cloud.organized_shape}: {read_seconds * 1000:.1f} ms "
        f"(open3d {open3d_read_seconds * 1000:.1f} ms, "
        f"ratio {read_seconds / open3d_read_seconds:.2f})"
    )
    figures.update(
        read_format=str(cloud.format),
        read_seconds=round(read_seconds, 4),
        open3d_read_seconds=round(open3d_read_seconds, 4),
        read_ratio=round(read_seconds / open3d_read_seconds, 3),
        dropped=cloud.dropped,
    )

    # 2. segmentation, after the compile / cache load
    # an organized frame is in its sensor's frame: up is roughly the image's up
    up_hint = SENSOR_FRAME_UP if cloud.organized_shape is not None else None
    start = time.perf_counter()
    few = None if cloud.colours is None else cloud.colours[:5000]
    segment(cloud.points[:5000], few, config, None)
    compile_seconds = time.perf_counter() - start
    seconds, result = _median_time(
        lambda: segment(cloud.points, cloud.colours, config, up_hint), args.repeats, "segmentation"
    )
    assert isinstance(result, tuple)
    plane, segments = result
    plane_seconds, _ = _median_time(
        lambda: estimate_support_plane(cloud.points, up_hint=up_hint),
        args.repeats,
        "  of it: plane",
    )
    writable = cloud.points.copy()  # open3d takes no read-only array
    baseline_seconds, voxel_count = _median_time(
        lambda: baseline(writable, config), args.repeats, "baseline (open3d voxels+normals)"
    )
    ratio = seconds / baseline_seconds
    sizes = segments.sizes
    print(
        f"support plane: normal {np.round(plane.normal, 4).tolist()}, {plane.inlier_count} "
        f"inliers ({plane.orientation}); {plane_seconds:.2f} s"
    )
    print(
        f"supervoxels: {len(segments)} (voxel {config.voxel_size * 1000:g} mm, seed "
        f"{config.seed_size * 100:g} cm), points per supervoxel median {int(np.median(sizes))}, "
        f"{len(segments.edges)} adjacent pairs"
    )
    print(
        f"segmentation of {len(cloud)} points: {seconds:.2f} s median of {args.repeats} "
        f"(target < {TARGET_SECONDS:g} s; compile/cache load {compile_seconds:.2f} s excluded); "
        f"baseline open3d voxels + normals {baseline_seconds:.2f} s ({voxel_count} voxels): "
        f"ratio {ratio:.2f}"
    )
    png = args.out / "segmentation.png"
    world = plane.to_world(cloud.points)
    plot(png, cloud, world, plane, segments, f"{source}: {len(cloud)} points")
    print(f"plot: {png}")
    figures.update(
        points=len(cloud),
        supervoxels=len(segments),
        seconds=round(seconds, 3),
        plane_seconds=round(plane_seconds, 3),
        baseline_seconds=round(baseline_seconds, 3),
        ratio=round(ratio, 2),
        compile_seconds=round(compile_seconds, 2),
        target_seconds=TARGET_SECONDS,
        under_target=seconds < TARGET_SECONDS,
        voxel_size=config.voxel_size,
        seed_size=config.seed_size,
        plot=str(png),
    )
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
