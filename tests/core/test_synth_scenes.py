"""Whole appliances in their surroundings: scene geometry, the simulated Kinect, stitching."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from robobarista_core import rotations
from robobarista_core.dataset import Dataset
from robobarista_core.dataset.appliance import (
    JOINT_TYPES,
    Box,
    Sphere,
    object_appliance_model,
)
from robobarista_core.part_frame import PartFrame
from robobarista_core.synth import SynthConfig, generate
from robobarista_core.synth.catalog import KINDS, Kind, PartSpec, knob_front, lever_pull_down
from robobarista_core.synth.geometry import bounds, signed_distance, surface_distance, tessellate
from robobarista_core.synth.scenes import (
    KIND_SCENES,
    ApplianceScene,
    build_scene,
    scan_appliance,
    swept_bounds,
)
from robobarista_core.synth.sensor import (
    BODY,
    HEIGHT,
    MAX_STITCH_ROTATION_RAD,
    MAX_STITCH_TRANSLATION_M,
    NO_RETURN,
    SUPPORT,
    WIDTH,
    Material,
    SensorPose,
    Solid,
    scan_view,
)

MATTE = Material((200, 200, 200))


@pytest.fixture(scope="module")
def dataset() -> Dataset:
    """Parts exactly their own points, to test the scan's geometry (labelled parts, which
    keep patches of the body, are tested in test_synth_labelling.py)."""
    return generate(SynthConfig(objects=8, seed=3, labelled_supervoxel_m=0))


def _object_frame(yaw: float = 0.25, distance: float = 1.0, bottom: float = -0.45):
    y = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    return np.column_stack([np.cross(y, z), y, z]), np.array([distance, 0.05, bottom])


def _appliance(
    kind: Kind, seed: int = 0, *, spread: bool = False
) -> tuple[ApplianceScene, list[PartSpec], tuple]:
    """An appliance of ``kind`` with a part in each of its slots, in front of the sensor.

    Parts sit in the middle of their slots, or anywhere in them with ``spread``.
    """
    rng = np.random.default_rng(seed)
    size = tuple(float(np.mean(r)) for r in kind.size)
    specs = []
    for slot in kind.slots:
        fx, fz = (
            (rng.uniform(*slot.x), rng.uniform(*slot.z))
            if spread
            else map(np.mean, (slot.x, slot.z))
        )
        x = float(fx) * size[0] / 2
        if slot.face == "front":
            mount = np.array([x, 0.0, float(fz) * size[1]])
        else:
            mount = np.array([x, float(fz) * size[2], size[1]])
        style = slot.styles[int(rng.integers(len(slot.styles)))] if spread else slot.styles[0]
        spec = style(rng, mount)
        spec.mount = mount
        specs.append(spec)
    R, t = _object_frame(bottom=-1.2 if size[1] > 0.7 else -0.45)
    scene = build_scene(kind, size, specs, ["red"] * len(specs), R, t, rng)  # type: ignore[arg-type]
    return scene, specs, (R, t, size)


# -- scenes --------------------------------------------------------------------------------
def test_kind_scenes_cover_every_kind_of_the_catalog() -> None:
    assert {k.name for k in KINDS} == set(KIND_SCENES)


@pytest.mark.parametrize("kind", KINDS, ids=[k.name for k in KINDS])
def test_every_kind_has_a_body_and_stands_on_its_support(kind: Kind) -> None:
    scene, _, (R, t, size) = _appliance(kind)
    width, height, depth = size
    assert scene.body and scene.surroundings
    assert scene.support in KIND_SCENES[kind.name].supports
    frame = scan_view(
        scene.solids, SensorPose.looking_at(np.zeros(3), scene.target), np.random.default_rng(1)
    )
    owner = frame.owner[frame.valid]
    local = (frame.world_points() - t) @ R  # object frame: x right, y in, z up
    assert np.sum(owner == BODY) > 2000, "the appliance's body is seen"
    support = local[owner == SUPPORT]
    assert len(support) > 2000, "its support is seen"
    # The surface the appliance stands on or hangs from is where the support says.
    if scene.support == "wall":
        plane = 0.0 if kind.name == "door" else depth
        assert np.sum(np.abs(support[:, 1] - plane) < 0.01) > 500
    else:
        top = height if KIND_SCENES[kind.name].inset else 0.0
        on_top = np.abs(support[:, 2] - top) < 0.01
        beside = np.abs(support[:, 0]) < width / 2 + 0.4
        assert np.sum(on_top & beside) > 300


@pytest.mark.parametrize("kind", KINDS, ids=[k.name for k in KINDS])
def test_body_and_support_keep_clear_of_the_parts(kind: Kind) -> None:
    """No body or support primitive cuts into a part beyond its mounting (a part may sit
    up to 2.5 cm into the face it is mounted on, as the catalog builds it)."""
    for seed in range(8):
        scene, _, _ = _appliance(kind, seed, spread=True)
        for k, prims in enumerate(scene.parts):
            vertices = np.concatenate([tessellate(p)[0] for p in prims]).astype(np.float64)
            for other in scene.solids:
                if other.owner < 0:
                    depth = -signed_distance(other.primitive, vertices).min()
                    assert depth < 0.026, (kind.name, seed, k, other.primitive)


def test_optional_details_are_left_out_where_a_part_or_its_motion_is() -> None:
    kind = next(k for k in KINDS if k.name == "power supply")
    rng = np.random.default_rng(0)
    size = (0.25, 0.15, 0.28)
    # A knob right where the display would go (upper left of the front face).
    mount = np.array([-0.02, 0.0, 0.12])
    knob = knob_front(rng, mount)
    knob.mount = mount
    R, t = _object_frame()
    with_knob = build_scene(kind, size, [knob], ["black"], R, t, np.random.default_rng(1))
    mount = np.array([0.1, 0.0, 0.03])
    low = knob_front(rng, mount)
    low.mount = mount
    without = build_scene(kind, size, [low], ["black"], R, t, np.random.default_rng(1))
    assert len(with_knob.body) < len(without.body), "the display is left out"
    # The part's motion counts too: a lever pulled down sweeps the space below it.
    lever = lever_pull_down(rng, np.array([0.0, 0.0, 0.2]))
    lo, _ = swept_bounds(lever)
    rest = np.min([bounds(p)[0] for p in lever.prims], axis=0)
    assert lo[2] < rest[2] - 0.02


def test_parts_lie_on_their_primitives_and_are_part_of_the_scene(dataset: Dataset) -> None:
    for obj in dataset.objects.values():
        model = object_appliance_model(obj)
        assert obj.scene is not None
        for pid, part in obj.parts.items():
            distance = surface_distance(model.parts[pid], part.points.xyz)
            # Noise (1–4 mm), stitching (<= 5 mm) and a few flying pixels.
            assert np.mean(distance < 0.006) > 0.85, (obj.id, pid)
            assert np.median(distance) < 0.004, (obj.id, pid)
            world = model.part_frames[pid].points_to_world(part.points.xyz)
            assert np.abs(world - obj.scene.part_points(pid)).max() < 1e-4


def test_part_subsets_are_disjoint_and_rest_on_the_body(dataset: Dataset) -> None:
    for obj in dataset.objects.values():
        assert obj.scene is not None
        owners = np.concatenate(list(obj.scene.part_indices.values()))
        assert len(owners) == len(set(owners.tolist()))
        assert len(owners) < 0.2 * len(obj.scene.points), "most scene points are body or support"
        rest = np.ones(len(obj.scene.points), dtype=bool)
        rest[owners] = False
        others = obj.scene.points.xyz[rest]
        body = cKDTree(others)
        for pid in obj.parts:
            # Mounted, not floating: some of the part's points touch the body (a nozzle
            # hanging below a hand dryer has little body around its centre).
            gap, _ = body.query(obj.scene.part_points(pid))
            assert np.count_nonzero(gap < 0.01) >= 5, f"{obj.id}/{pid} floats in space"


def test_scene_sizes_and_frame(dataset: Dataset) -> None:
    for obj in dataset.objects.values():
        assert obj.scene is not None
        assert 30_000 <= len(obj.scene.points) <= 300_000
        xyz = obj.scene.points.xyz
        assert np.array_equal(xyz, xyz.astype(np.float32).astype(np.float64))
        # World frame, z up, the first sensor at the origin: the appliance is ~1 m away.
        assert 0.5 < np.linalg.norm(np.median(xyz, axis=0)) < 2.5


def test_without_scenes_the_parts_are_the_same() -> None:
    full = generate(SynthConfig(objects=5, seed=6))
    bare = generate(SynthConfig(objects=5, seed=6, with_scenes=False))
    for oid, obj in full.objects.items():
        assert bare.objects[oid].scene is None
        assert obj.parts == bare.objects[oid].parts
        assert obj.info == bare.objects[oid].info


# -- the appliance model keys ---------------------------------------------------------------
def test_appliance_keys_describe_every_part_and_task(dataset: Dataset) -> None:
    for obj in dataset.objects.values():
        model = object_appliance_model(obj)
        assert model.body and model.surroundings
        assert set(model.parts) == set(obj.parts) == set(model.joints)
        assert {(o.manual_id, o.step) for o in model.operations} == {
            (key.manual_id, key.step) for key, _ in obj.tasks()
        }
        for op in model.operations:
            assert op.joint.type in JOINT_TYPES
            assert (
                op.joint.lower
                <= min(op.q_from, op.q_to)
                <= max(op.q_from, op.q_to)
                <= op.joint.upper
            )
            assert obj.manual(op.manual_id).steps[op.step].part_id == op.part_id
        # One source of truth: the joints written are the operations' joints.
        for pid, joint in model.joints.items():
            assert obj.info["joints"][pid]["type"] == joint.type


def test_operations_agree_with_the_expert_motion(dataset: Dataset) -> None:
    """The joint moves the way the instruction asks: the expert's motion says the same."""
    checked = 0
    for obj in dataset.objects.values():
        model = object_appliance_model(obj)
        experts = {(e.manual_id, e.step): e.trajectory for e in obj.expert}
        for op in model.operations:
            trajectory = experts[(op.manual_id, op.step)]
            axis = np.asarray(op.joint.axis)
            asked = abs(op.q_to - op.q_from)
            if op.joint.type == "revolute":
                turn = rotations.multiply(
                    trajectory.rotations[-2], rotations.conjugate(trajectory.rotations[1])
                )
                turn *= 1 if turn[3] >= 0 else -1
                moved = 2 * math.asin(min(1.0, float(np.linalg.norm(turn[:3]))))
                along = float(np.sign(turn[:3] @ axis))
            else:
                shift = trajectory.translations[-2] - trajectory.translations[1]
                moved, along = abs(float(shift @ axis)), float(np.sign(shift @ axis))
            assert along == op.direction, (obj.id, op)
            assert moved == pytest.approx(asked, rel=0.01)
            checked += 1
    assert checked == sum(len(m.steps) for o in dataset.objects.values() for m in o.manuals)


# -- the sensor ----------------------------------------------------------------------------
def _box_scene(distance: float = 1.0) -> list[Solid]:
    """A 40 cm cube 1 m ahead of the sensor (along world x), nothing else."""
    centre = np.array([distance, 0.0, 0.0])
    return [Solid(Box(centre, np.eye(3), np.full(3, 0.2)), BODY, MATTE)]


def test_organized_frame_has_nan_where_rays_miss() -> None:
    pose = SensorPose.looking_at(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    frame = scan_view(_box_scene(), pose, np.random.default_rng(0))
    assert frame.xyz.shape == (HEIGHT, WIDTH, 3) and frame.xyz.dtype == np.float32
    assert frame.rgb.shape == (HEIGHT, WIDTH, 3) and frame.owner.shape == (HEIGHT, WIDTH)
    # The cube's front face spans ±0.2 m at 0.8 m: ±145 px about the centre.
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH]
    cx, cy = (WIDTH - 1) / 2, (HEIGHT - 1) / 2
    outside = (np.abs(u - cx) > 160) | (np.abs(v - cy) > 160)
    inside = (np.abs(u - cx) < 130) & (np.abs(v - cy) < 130)
    assert not frame.valid[outside].any()
    assert np.all(np.isnan(frame.xyz[outside]))
    assert np.all(frame.rgb[outside] == 0) and np.all(frame.owner[outside] == NO_RETURN)
    assert frame.valid[inside].mean() > 0.97
    # Optical frame: z forward (the depth), x right, y down.
    centre = frame.xyz[int(cy), int(cx)]
    assert centre[2] == pytest.approx(0.8, abs=0.01)
    assert frame.xyz[int(cy), int(cx) + 100, 0] > 0 and frame.xyz[int(cy) + 100, int(cx), 1] > 0
    world = frame.world_points()
    assert np.abs(world[:, 0] - 0.8).max() < 0.09  # the front face, with noise and outliers


def test_frames_valid_counts_are_the_scans_points_of_each_view(dataset: Dataset) -> None:
    kind = next(k for k in KINDS if k.name == "microwave")
    scene, _, _ = _appliance(kind)
    scan = scan_appliance(
        scene, np.random.default_rng(4), np.random.default_rng(5), cell=0.003, budget=80_000,
        minimum=40_000,
    )  # fmt: skip
    for k, frame in enumerate(scan.frames):
        assert int(frame.valid.sum()) == int(np.sum(scan.stitched.view == k))
        moved = scan.misalignments[k].apply(frame.world_points())
        assert np.array_equal(scan.stitched.xyz[scan.stitched.view == k], moved)
    parts = scan.stitched.owner >= 0
    assert np.sum(scan.owner >= 0) == parts.sum(), "the scene keeps every part point"


def test_stitching_misalignment_is_small_but_real() -> None:
    kind = next(k for k in KINDS if k.name == "espresso machine")
    errors = []
    for seed in range(6):
        scene, _, _ = _appliance(kind, seed)
        scan = scan_appliance(
            scene, np.random.default_rng(seed), np.random.default_rng(9), cell=0.003,
            budget=80_000, minimum=40_000,
        )  # fmt: skip
        first = scan.misalignments[0]
        assert first.angle == 0 and not first.translation.any()
        errors += scan.misalignments[1:]
        # Within the appliance (0.5 m about the pivot), no point moves more than the bounds.
        for error in scan.misalignments[1:]:
            probe = error.pivot + np.random.default_rng(0).uniform(-0.5, 0.5, (200, 3))
            shift = np.linalg.norm(error.apply(probe) - probe, axis=1)
            assert shift.max() <= MAX_STITCH_TRANSLATION_M + 0.87 * MAX_STITCH_ROTATION_RAD
    assert errors, "some scans have several views"
    for error in errors:
        assert 0.0005 < np.linalg.norm(error.translation) <= MAX_STITCH_TRANSLATION_M
        assert math.radians(0.05) < error.angle <= MAX_STITCH_ROTATION_RAD + 1e-12


def test_depth_noise_grows_with_range() -> None:
    spreads = []
    for distance in (0.9, 2.5):
        pose = SensorPose.looking_at(np.zeros(3), np.array([1.0, 0.0, 0.0]))
        frame = scan_view(_box_scene(distance), pose, np.random.default_rng(0))
        depth = frame.xyz[..., 2][frame.valid]
        face = depth[np.abs(depth - (distance - 0.2)) < 0.03]  # drop flying pixels, outliers
        spreads.append(float(np.std(face)))
    assert spreads[1] > 2 * spreads[0]


def test_projector_shadow_and_flying_pixels_beside_a_foreground_edge() -> None:
    wall = Solid(
        Box(np.array([2.0, 0.0, 0.0]), np.eye(3), np.array([0.01, 1.5, 1.5])), SUPPORT, MATTE
    )
    post = Solid(
        Box(np.array([1.0, 0.0, 0.0]), np.eye(3), np.array([0.05, 0.05, 0.6])), BODY, MATTE
    )
    pose = SensorPose.looking_at(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    frame = scan_view([wall, post], pose, np.random.default_rng(0))
    row = frame.xyz[HEIGHT // 2, :, 2]
    lost = np.flatnonzero(np.isnan(row))
    assert 5 <= len(lost) <= 40, "a shadow band a few pixels wide"
    # The band lies on one side of the post only: the projector is 7.5 cm to the camera's left.
    post_cols = np.flatnonzero(np.abs(row - 0.95) < 0.05)
    assert lost.min() > post_cols.max() or lost.max() < post_cols.min()
    rows = frame.xyz[:, :, 2][frame.valid]
    between = (rows > 1.05) & (rows < 1.9)
    assert between.sum() > 20, "flying pixels between the post and the wall"


def test_glossy_surface_loses_its_highlight() -> None:
    chrome = Material((200, 202, 205), specular=0.03, dropout=1.0, highlight=True)
    ball = [Solid(Sphere(np.array([1.0, 0.0, 0.0]), 0.2), BODY, chrome)]
    pose = SensorPose.looking_at(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    frame = scan_view(ball, pose, np.random.default_rng(0))
    cx, cy = WIDTH // 2, HEIGHT // 2
    assert not frame.valid[cy - 5 : cy + 5, cx - 5 : cx + 5].any(), "no return facing the sensor"
    assert frame.valid[cy - 100 : cy + 100, cx - 100 : cx + 100].mean() > 0.6


def test_scan_is_deterministic() -> None:
    kind = next(k for k in KINDS if k.name == "toaster")
    a, _, _ = _appliance(kind, 3)
    b, _, _ = _appliance(kind, 3)
    pose = SensorPose.looking_at(np.zeros(3), a.target)
    one = scan_view(a.solids, pose, np.random.default_rng(2), patches=a.patches)
    two = scan_view(b.solids, pose, np.random.default_rng(2), patches=b.patches)
    assert np.array_equal(one.xyz, two.xyz, equal_nan=True) and np.array_equal(one.rgb, two.rgb)


def test_part_frames_are_computed_from_the_parts_points(dataset: Dataset) -> None:
    """As before the scenes: origin at the centroid, z up, x towards the first sensor."""
    from robobarista_core.part_frame import part_frame_from_points

    for obj in dataset.objects.values():
        assert obj.scene is not None
        model = object_appliance_model(obj)
        for pid in obj.parts:
            frame = part_frame_from_points(obj.scene.part_points(pid))
            pose: PartFrame = model.part_frames[pid]
            assert np.allclose(frame.origin_array, pose.origin_array, atol=1e-5)
            assert np.allclose(frame.matrix, pose.matrix, atol=1e-5)
