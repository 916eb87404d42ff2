"""Supervoxels: boundaries, connectivity, coverage, scale, determinism, adjacency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from robobarista_core.errors import ConfigError, SegmentationError
from robobarista_core.segmentation import SupervoxelConfig, Supervoxels, supervoxels
from tests.core.segmentation.scenes import (
    Box,
    Cylinder,
    LabelledCloud,
    Primitive,
    kinect_frame,
    sampled_scene,
)

#: Two boxes touching side by side (their fronts flush: only colour tells them apart),
#: a third across both on top, a cylinder, all on a grey floor.
TOUCHING: list[Primitive] = [
    Box((0.01, 0.013, 0.0), (0.31, 0.213, 0.3), (200, 30, 30)),
    Box((0.31, 0.013, 0.0), (0.51, 0.213, 0.3), (30, 30, 200)),
    Box((0.01, 0.013, 0.3), (0.51, 0.213, 0.45), (30, 180, 40)),
    Box((-0.5, -0.3, -0.002), (1.0, 0.6, 0.0), (180, 180, 170)),
    Cylinder((-0.2, 0.1, 0.0), 0.05, 0.2, (220, 200, 40)),
]


@pytest.fixture(scope="module")
def touching() -> LabelledCloud:
    return sampled_scene(TOUCHING, density=60_000, noise=0.002, colour_noise=4.0, seed=1)


@pytest.fixture(scope="module")
def touching_segments(touching: LabelledCloud) -> Supervoxels:
    return supervoxels(touching.points, touching.colours)


@pytest.fixture(scope="module")
def grey_box() -> LabelledCloud:
    """One grey box: only its creases (the faces' normals) separate its faces."""
    return sampled_scene(
        [Box((0.0, 0.0, 0.0), (0.3, 0.25, 0.2), (150, 150, 150))],
        density=80_000,
        noise=0.001,
        seed=2,
    )


def impurity(labels: np.ndarray, truth: np.ndarray) -> float:
    """Share of points outside their segment's majority truth label."""
    table = coo_matrix((np.ones(len(labels)), (labels, truth))).toarray()
    return 1.0 - table.max(axis=1).sum() / len(labels)


def purities(labels: np.ndarray, truth: np.ndarray) -> np.ndarray:
    table = coo_matrix((np.ones(len(labels)), (labels, truth))).toarray()
    return table.max(axis=1) / table.sum(axis=1)


def test_supervoxels_do_not_straddle_differently_coloured_boxes(touching, touching_segments):
    segments = touching_segments
    # a voxel on the boundary holds points of both boxes: that much impurity is the floor
    floor = impurity(segments.point_voxels, touching.objects)
    assert impurity(segments.labels, touching.objects) <= floor + 0.003
    assert impurity(segments.labels, touching.objects) <= 0.01
    assert np.mean(purities(segments.labels, touching.objects) < 0.75) <= 0.01


def test_supervoxels_do_not_straddle_a_sharp_crease(grey_box):
    cloud = grey_box
    segments = supervoxels(cloud.points, cloud.colours)
    floor = impurity(segments.point_voxels, cloud.faces)
    assert impurity(segments.labels, cloud.faces) <= floor + 0.015
    assert np.mean(purities(segments.labels, cloud.faces) < 0.75) <= 0.05


def test_supervoxels_keep_the_faces_of_the_touching_boxes(touching, touching_segments):
    floor = impurity(touching_segments.point_voxels, touching.faces)
    assert impurity(touching_segments.labels, touching.faces) <= floor + 0.012


def test_every_supervoxel_is_spatially_connected(touching, touching_segments):
    """Independently of the implementation's voxel graph: the points of one supervoxel
    are linked by steps no longer than two voxels can span (2·√3 voxel sizes)."""
    segments = touching_segments
    reach = 2 * math.sqrt(3) * segments.config.voxel_size
    order = np.argsort(segments.labels, kind="stable")
    bounds = np.searchsorted(segments.labels[order], np.arange(len(segments) + 1))
    for label in range(len(segments)):
        members = touching.points[order[bounds[label] : bounds[label + 1]]]
        if len(members) == 1:
            continue
        pairs = cKDTree(members).query_pairs(reach, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), (len(members),) * 2)
        count, _ = connected_components(graph, directed=False)
        assert count == 1, f"supervoxel {label} falls into {count} pieces"


def test_cut_off_pieces_are_reattached_so_each_label_is_one_piece():
    """A ring of voxels whose growth was cut (a thin bridge) must not leave a label in two
    pieces: checked on the implementation's own voxel graph, on a scene with thin parts."""
    scene: list[Primitive] = [
        Box((0.0, 0.0, 0.0), (0.4, 0.4, 0.01), (120, 120, 120)),
        Cylinder((0.2, 0.2, 0.01), 0.004, 0.15, (200, 200, 200)),  # a steam-wand-like rod
        Box((0.1, 0.1, 0.16), (0.3, 0.3, 0.17), (120, 120, 120)),
    ]
    cloud = sampled_scene(scene, density=90_000, noise=0.001, seed=4)
    segments = supervoxels(cloud.points, cloud.colours)
    voxels = np.floor(cloud.points / segments.config.voxel_size).astype(np.int64)
    for label in range(len(segments)):
        cells = np.unique(voxels[segments.labels == label], axis=0)
        tree = cKDTree(cells)
        pairs = tree.query_pairs(1.0, p=np.inf, output_type="ndarray")  # 26-neighbours
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), (len(cells),) * 2)
        assert connected_components(graph, directed=False)[0] == 1


def test_labels_cover_every_point_and_summaries_agree(touching, touching_segments):
    segments = touching_segments
    n = len(touching.points)
    assert segments.labels.shape == (n,) and segments.labels.dtype == np.int64
    assert segments.labels.min() == 0 and segments.labels.max() == len(segments) - 1
    assert np.array_equal(np.bincount(segments.labels), segments.sizes)
    assert (segments.sizes > 0).all() and segments.sizes.sum() == n
    for label in (0, len(segments) // 2, len(segments) - 1):
        members = segments.points_of(label)
        np.testing.assert_allclose(segments.centroids[label], touching.points[members].mean(axis=0))
        expected = np.rint(touching.colours[members].mean(axis=0))
        assert segments.colours is not None
        np.testing.assert_array_equal(segments.colours[label], expected)
    np.testing.assert_allclose(np.linalg.norm(segments.normals, axis=1), 1.0)
    assert not segments.labels.flags.writeable


def test_thousands_of_supervoxels_and_their_count_scales_with_the_seed_size(touching):
    counts = {}
    for seed_size in (0.02, 0.04):
        counts[seed_size] = len(
            supervoxels(
                touching.points, touching.colours, config=SupervoxelConfig(seed_size=seed_size)
            )
        )
    assert counts[0.02] > 3000
    # area / seed_size²: halving the spacing gives about four times as many
    assert 3.0 <= counts[0.02] / counts[0.04] <= 5.0


def test_supervoxels_are_deterministic(touching):
    first = supervoxels(touching.points, touching.colours)
    second = supervoxels(touching.points.copy(), touching.colours.copy())
    for name in (
        "labels",
        "centroids",
        "normals",
        "sizes",
        "adjacency_indptr",
        "adjacency_indices",
    ):
        assert np.array_equal(getattr(first, name), getattr(second, name)), name


def test_adjacency_graph_is_symmetric_and_exactly_the_touching_supervoxels(
    touching, touching_segments
):
    segments = touching_segments
    edges = segments.edges
    assert (edges[:, 0] < edges[:, 1]).all()
    for a, b in edges[:200]:
        assert a in segments.neighbours(int(b)) and b in segments.neighbours(int(a))
    # ground truth from the voxels: two labels are adjacent iff voxels of theirs are 26-neighbours
    voxel_cells = np.floor(touching.points / segments.config.voxel_size).astype(np.int64)
    cells, first = np.unique(voxel_cells, axis=0, return_index=True)
    cell_labels = segments.labels[first]
    pairs = cKDTree(cells).query_pairs(1.0, p=np.inf, output_type="ndarray")
    a, b = cell_labels[pairs[:, 0]], cell_labels[pairs[:, 1]]
    differ = a != b
    expected = np.unique(np.sort(np.stack([a[differ], b[differ]], axis=1), axis=1), axis=0)
    assert np.array_equal(edges, expected)
    assert len(edges) > 2 * len(segments)  # patches on a surface touch several others


def test_grow_by_neighbours_stays_on_the_part(touching, touching_segments):
    """The UI's "grow by neighbours": from a supervoxel in the middle of the red box's
    front, two rings of neighbours stay (almost) on the red box."""
    segments = touching_segments
    red_front = (touching.objects == 0) & (np.abs(touching.points[:, 1] - 0.013) < 0.003)
    centre = np.array([0.16, 0.013, 0.15])
    start = int(
        segments.labels[
            np.flatnonzero(red_front)[
                np.argmin(np.linalg.norm(touching.points[red_front] - centre, axis=1))
            ]
        ]
    )
    chosen = {start}
    for _ in range(2):
        chosen |= {int(n) for label in chosen for n in segments.neighbours(label)}
    members = np.isin(segments.labels, list(chosen))
    assert len(chosen) >= 10
    assert np.mean(touching.objects[members] == 0) >= 0.98


def test_supervoxels_without_colours_follow_geometry(grey_box):
    cloud = grey_box
    segments = supervoxels(cloud.points)
    assert segments.colours is None
    assert (
        impurity(segments.labels, cloud.faces)
        <= impurity(segments.point_voxels, cloud.faces) + 0.015
    )


def test_isolated_points_and_islands_get_labels_of_their_own():
    cloud = sampled_scene(
        [Box((0.0, 0.0, 0.0), (0.2, 0.2, 0.01), (100, 100, 100))], density=60_000, seed=5
    )
    stray = np.array([[1.0, 1.0, 1.0], [1.001, 1.0, 1.0], [-1.0, 0.0, 0.5]])
    points = np.vstack([cloud.points, stray])
    segments = supervoxels(points)
    labels = segments.labels[-3:]
    assert labels[0] == labels[1] != labels[2]
    assert not np.isin(labels, segments.labels[:-3]).any()
    assert len(segments.neighbours(int(labels[2]))) == 0


def test_viewpoint_orients_the_normals_towards_the_sensor(touching):
    sensor = np.array([0.2, -1.0, 0.8])
    segments = supervoxels(touching.points, touching.colours, viewpoint=sensor)
    towards = sensor - segments.centroids
    assert (np.einsum("ij,ij->i", segments.normals, towards) >= 0).all()


def test_progress_reports_each_stage_up_to_done(touching):
    seen: list[tuple[str, float]] = []
    supervoxels(
        touching.points[:20000], progress=lambda stage, fraction: seen.append((stage, fraction))
    )
    stages = [stage for stage, _ in seen]
    assert stages[0] == "voxels" and stages[-1] == "done"
    assert {"normals", "adjacency", "growth", "connectivity", "statistics"} <= set(stages)
    fractions = [fraction for _, fraction in seen]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0


def test_kinect_frame_gives_thousands_of_supervoxels_within_the_parts():
    frame = kinect_frame(width=320, height=240, seed=3)
    valid = frame.valid
    segments = supervoxels(frame.points[valid], frame.colours[valid])
    assert len(segments) > 1000
    objects = frame.objects[valid]
    assert impurity(segments.labels, objects) <= impurity(segments.point_voxels, objects) + 0.005


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("voxel_size", 0.0),
        ("voxel_size", float("nan")),
        ("seed_size", 0.01),  # under twice the 6 mm voxel
        ("colour_weight", -1.0),
        ("spatial_weight", 0.0),
        ("normal_radius", -0.01),
        ("iterations", 0),
        ("min_seed_fill", 1.5),
    ],
)
def test_supervoxel_config_refuses_out_of_range_values(field, value):
    with pytest.raises(ConfigError, match=field):
        SupervoxelConfig(**{field: value})


@pytest.mark.parametrize(
    ("points", "colours", "message"),
    [
        (np.empty((0, 3)), None, "no points"),
        (np.array([[0.0, 0.0, np.nan]]), None, "NaN"),
        (np.zeros((4, 3)), np.zeros((3, 3)), "colours must be"),
    ],
)
def test_supervoxels_refuse_bad_input(points, colours, message):
    with pytest.raises(SegmentationError, match=message):
        supervoxels(points, colours)


def test_transformed_supervoxels_follow_a_rigid_motion(touching, touching_segments):
    flip = np.diag([1.0, -1.0, -1.0, 1.0])
    flip[:3, 3] = (0.1, 0.2, 0.3)
    moved = touching_segments.transformed(flip)
    points = touching.points @ flip[:3, :3].T + flip[:3, 3]
    members = moved.points_of(5)
    np.testing.assert_allclose(moved.centroids[5], points[members].mean(axis=0))
    np.testing.assert_allclose(moved.normals, touching_segments.normals * [1, -1, -1])
    assert np.array_equal(moved.labels, touching_segments.labels)
    assert np.array_equal(moved.edges, touching_segments.edges)
    for bad in (np.diag([2.0, 1.0, 1.0, 1.0]), np.diag([-1.0, 1.0, 1.0, 1.0]), np.eye(3)):
        with pytest.raises(SegmentationError, match="rigid"):
            touching_segments.transformed(bad)


def test_neighbours_of_an_unknown_supervoxel_is_an_index_error(touching_segments):
    with pytest.raises(IndexError):
        touching_segments.neighbours(len(touching_segments))
