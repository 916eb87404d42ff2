"""The support plane: tilted floors, which way is up, flipping, the world transform."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robobarista_core.errors import ConfigError, SegmentationError
from robobarista_core.segmentation import (
    SENSOR_FRAME_UP,
    PlaneConfig,
    SupportPlane,
    estimate_support_plane,
    rotation_to_z,
)
from robobarista_core.segmentation.plane import rotation_to_z as plane_rotation_to_z
from tests.core.segmentation.scenes import Box, Cylinder, Primitive, kinect_frame, sampled_scene

APPLIANCE_ON_FLOOR: list[Primitive] = [
    Box((-1.0, -1.0, -0.01), (1.0, 1.0, 0.0), (150, 150, 150)),  # floor, top at z = 0
    Box((-0.2, -0.15, 0.0), (0.2, 0.15, 0.5), (180, 30, 30)),
    Cylinder((0.5, 0.3, 0.0), 0.08, 0.3, (30, 30, 180)),
]


def tilt(axis: np.ndarray, degrees: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    a = math.radians(degrees)
    return np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * (k @ k)


@pytest.fixture(scope="module")
def tilted_scene():
    """The scene rotated 25° about a skew axis and moved: (points, true up, rotation, shift)."""
    cloud = sampled_scene(APPLIANCE_ON_FLOOR, density=20_000, noise=0.003, seed=7)
    rotation = tilt(np.array([1.0, 2.0, 0.3]), 25.0)
    shift = np.array([0.3, -0.2, 1.4])
    points = cloud.points @ rotation.T + shift
    return points, rotation @ np.array([0.0, 0.0, 1.0]), cloud


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.acos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


def test_plane_recovers_a_tilted_floor_within_one_degree(tilted_scene):
    points, up, cloud = tilted_scene
    plane = estimate_support_plane(points)
    assert angle_deg(plane.normal, up) < 1.0
    assert plane.orientation == "points"  # the appliance is above the floor
    floor = cloud.objects == 0
    # the inliers are the floor's points (its top face), not the appliance's
    inlier = np.zeros(len(points), dtype=bool)
    inlier[plane.inliers] = True
    assert np.mean(inlier[floor & (cloud.points[:, 2] > -0.001)]) > 0.99
    assert np.mean(inlier[~floor & (cloud.points[:, 2] > 0.02)]) < 0.001
    assert plane.inlier_count == len(plane.inliers)


def test_world_frame_is_z_up_with_the_floor_at_zero(tilted_scene):
    points, _, cloud = tilted_scene
    plane = estimate_support_plane(points)
    rotation = plane.rotation
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    world = plane.to_world(points)
    assert np.abs(world[plane.inliers, 2]).max() <= plane.config.distance_threshold + 1e-9
    box_top = (cloud.objects == 1) & (cloud.points[:, 2] > 0.49)
    np.testing.assert_allclose(world[box_top, 2], 0.5, atol=0.015)  # 3 mm noise, 5σ
    np.testing.assert_allclose(plane.transform[:3, :3], rotation)
    np.testing.assert_allclose(plane.transform[3], [0, 0, 0, 1])
    homogeneous = np.hstack([points, np.ones((len(points), 1))]) @ plane.transform.T
    np.testing.assert_allclose(homogeneous[:, :3], world, atol=1e-12)
    np.testing.assert_allclose(plane.signed_distance(points), world[:, 2], atol=1e-9)
    # the input origin (a sensor's position) lies on the world's z axis
    origin = plane.to_world(np.zeros(3))[0]
    np.testing.assert_allclose(origin[:2], 0.0, atol=1e-12)


def test_flip_exchanges_up_and_down(tilted_scene):
    points, up, _ = tilted_scene
    plane = estimate_support_plane(points)
    flipped = plane.flipped()
    np.testing.assert_allclose(flipped.normal, -plane.normal)
    np.testing.assert_allclose(flipped.gravity, plane.normal)
    assert flipped.orientation == "flipped"
    assert np.array_equal(flipped.inliers, plane.inliers)
    np.testing.assert_allclose(
        flipped.to_world(points)[:, 2], -plane.to_world(points)[:, 2], atol=1e-9
    )
    back = flipped.flipped()
    np.testing.assert_allclose(back.coefficients, plane.coefficients)
    np.testing.assert_allclose(back.transform, plane.transform)
    assert angle_deg(flipped.normal, -up) < 1.0
    assert plane.tilt_deg(flipped) == pytest.approx(180.0)


def test_up_hint_picks_the_floor_over_a_larger_wall():
    scene = [
        Box((-0.6, -0.6, -0.01), (0.6, 0.6, 0.0), (150, 150, 150)),  # floor 1.2 × 1.2 m
        Box((-1.5, 0.6, 0.0), (1.5, 0.61, 2.0), (220, 220, 220)),  # wall 3 × 2 m, larger
        Box((-0.2, -0.15, 0.0), (0.2, 0.15, 0.5), (180, 30, 30)),
    ]
    cloud = sampled_scene(scene, density=10_000, noise=0.002, seed=8)
    unguided = estimate_support_plane(cloud.points)
    assert angle_deg(abs(unguided.normal), np.array([0.0, 1.0, 0.0])) < 2.0  # the wall
    guided = estimate_support_plane(cloud.points, up_hint=(0.2, 0.1, 1.0))
    assert guided.orientation == "hint"
    assert angle_deg(guided.normal, np.array([0.0, 0.0, 1.0])) < 1.0
    # a hint pointing down gives the same plane, normal down
    down = estimate_support_plane(cloud.points, up_hint=(0.0, 0.0, -1.0))
    assert angle_deg(down.normal, np.array([0.0, 0.0, -1.0])) < 1.0


def test_a_hint_that_no_plane_fits_is_an_error():
    cloud = sampled_scene(APPLIANCE_ON_FLOOR[:1], density=10_000, noise=0.001, seed=9)
    with pytest.raises(SegmentationError, match="within 45° of the up hint"):
        estimate_support_plane(cloud.points, up_hint=(1.0, 0.0, 0.0))


def test_a_plane_with_nothing_on_it_faces_the_sensor():
    rng = np.random.default_rng(10)
    points = np.column_stack(
        [rng.uniform(-1, 1, 5000), rng.uniform(-1, 1, 5000), np.full(5000, 2.0)]
    )
    plane = estimate_support_plane(points)  # the sensor at the origin, below the plane
    assert plane.orientation == "sensor"
    np.testing.assert_allclose(plane.normal, [0.0, 0.0, -1.0], atol=1e-9)
    elsewhere = estimate_support_plane(points, sensor_origin=(0.0, 0.0, 5.0))
    np.testing.assert_allclose(elsewhere.normal, [0.0, 0.0, 1.0], atol=1e-9)


def test_kinect_frame_gravity_within_one_degree_with_the_sensor_up_hint():
    frame = kinect_frame(width=320, height=240, seed=4)
    points = frame.points[frame.valid]
    plane = estimate_support_plane(points, up_hint=SENSOR_FRAME_UP)
    assert angle_deg(plane.normal, frame.up) < 1.0
    assert angle_deg(np.array(SENSOR_FRAME_UP), frame.up) > 15  # the sensor looks down
    # without the hint the wall behind the appliance, a larger plane, wins
    wall = estimate_support_plane(points)
    assert abs(float(wall.normal @ frame.up)) < 0.05
    world = plane.to_world(points)
    # the sensor (the origin of the frame's points) is above the counter
    assert plane.to_world(np.zeros(3))[0, 2] == pytest.approx(1.5 - 0.9, abs=0.02)
    assert np.mean(world[:, 2] > -0.02) > 0.7  # most of the scene stands on the counter


def test_plane_estimation_is_deterministic(tilted_scene):
    points, _, _ = tilted_scene
    first, second = estimate_support_plane(points), estimate_support_plane(points.copy())
    assert np.array_equal(first.coefficients, second.coefficients)
    assert np.array_equal(first.inliers, second.inliers)


def test_from_coefficients_normalises_and_validates():
    plane = SupportPlane.from_coefficients([0.0, 0.0, 2.0, -1.0])
    np.testing.assert_allclose(plane.coefficients, [0.0, 0.0, 1.0, -0.5])
    assert plane.orientation == "given" and plane.inlier_count == 0
    np.testing.assert_allclose(plane.to_world([[3.0, 4.0, 0.5]]), [[3.0, 4.0, 0.0]])
    for bad in ([0.0, 0.0, 0.0, 1.0], [1.0, 2.0, 3.0], [np.nan, 0.0, 1.0, 0.0]):
        with pytest.raises(SegmentationError):
            SupportPlane.from_coefficients(bad)


@pytest.mark.parametrize(
    "normal", [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0.3, -0.4, 0.5], [1e-9, 0, -1]]
)
def test_rotation_to_z_is_a_rotation_taking_the_normal_to_z(normal):
    rotation = rotation_to_z(normal)
    assert rotation_to_z is plane_rotation_to_z
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    np.testing.assert_allclose(rotation @ n, [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(rotation) == pytest.approx(1.0)


def test_plane_refuses_bad_input_and_config():
    with pytest.raises(SegmentationError, match="at least 3 points"):
        estimate_support_plane(np.zeros((2, 3)))
    with pytest.raises(SegmentationError, match="NaN"):
        estimate_support_plane(np.full((10, 3), np.nan))
    with pytest.raises(SegmentationError, match="up_hint"):
        estimate_support_plane(np.random.default_rng(0).random((10, 3)), up_hint=(0, 0, 0))
    with pytest.raises(ConfigError, match="distance_threshold"):
        PlaneConfig(distance_threshold=0.0)
    with pytest.raises(ConfigError, match="max_tilt_deg"):
        PlaneConfig(max_tilt_deg=120.0)
