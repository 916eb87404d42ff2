"""Synthetic scenes with ground truth for the segmentation tests and benchmark.

Two kinds:

- :func:`sampled_scene`: surfaces of boxes and cylinders sampled uniformly (with
  Gaussian noise), each point labelled with its primitive and its face (a box has six,
  a cylinder three: side, top, bottom), for boundary tests.
- :func:`kinect_frame`: an appliance on a kitchen counter in front of a wall, seen by a
  simulated Kinect (640×480 pinhole, fx = fy = 525, ray-cast with open3d): depth noise
  growing with the square of the range, dropped pixels at grazing angles and at random
  (NaN, as a saved organized frame stores them), Lambertian shading of each part's
  colour. Points are in the sensor frame (x right, y down, z forward).

Both are deterministic for a given seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

F = NDArray[np.float64]


@dataclass(frozen=True)
class Box:
    low: tuple[float, float, float]
    high: tuple[float, float, float]
    colour: tuple[int, int, int]


@dataclass(frozen=True)
class Cylinder:
    """An upright (z-axis) cylinder: centre of its base, radius, height."""

    base: tuple[float, float, float]
    radius: float
    height: float
    colour: tuple[int, int, int]


Primitive = Box | Cylinder


@dataclass(frozen=True)
class LabelledCloud:
    points: F  # (N, 3) metres
    colours: NDArray[np.uint8]  # (N, 3)
    objects: NDArray[np.int64]  # (N,) primitive index
    faces: NDArray[np.int64]  # (N,) unique face index over the scene


def sampled_scene(
    primitives: Sequence[Primitive],
    *,
    density: float = 40_000.0,
    noise: float = 0.0,
    colour_noise: float = 0.0,
    seed: int = 0,
    skip_bottoms: bool = True,
) -> LabelledCloud:
    """Every primitive's visible surface sampled at ``density`` points per m² (bottom
    faces left out when ``skip_bottoms``: they stand on something; surface inside or on
    another primitive left out: two boxes that touch share no hidden face), plus
    N(0, ``noise``) metres."""
    rng = np.random.default_rng(seed)
    points, colours, objects, faces = [], [], [], []
    face_id = 0
    for index, prim in enumerate(primitives):
        for sampled in _faces(prim, density, rng, skip_bottoms):
            hidden = np.zeros(len(sampled), dtype=bool)
            for other_index, other in enumerate(primitives):
                if other_index != index:
                    hidden |= _inside(sampled, other, 1e-6)
            face_points = sampled[~hidden]
            if len(face_points):
                points.append(face_points)
                colours.append(np.tile(prim.colour, (len(face_points), 1)))
                objects.append(np.full(len(face_points), index))
                faces.append(np.full(len(face_points), face_id))
            face_id += 1
    xyz = np.concatenate(points)
    xyz = xyz + rng.normal(0.0, noise, xyz.shape) if noise else xyz
    rgb = np.concatenate(colours).astype(np.float64)
    if colour_noise:
        rgb += rng.normal(0.0, colour_noise, rgb.shape)
    return LabelledCloud(
        xyz,
        np.clip(np.rint(rgb), 0, 255).astype(np.uint8),
        np.concatenate(objects).astype(np.int64),
        np.concatenate(faces).astype(np.int64),
    )


def _inside(points: F, prim: Primitive, margin: float) -> NDArray[np.bool_]:
    """Points inside ``prim`` or within ``margin`` of its surface."""
    if isinstance(prim, Box):
        low, high = np.array(prim.low) - margin, np.array(prim.high) + margin
        return np.asarray(((points >= low) & (points <= high)).all(axis=1))
    base = np.array(prim.base)
    radial = np.linalg.norm(points[:, :2] - base[:2], axis=1)
    height = points[:, 2] - base[2]
    return np.asarray(
        (radial <= prim.radius + margin) & (height >= -margin) & (height <= prim.height + margin)
    )


def _faces(
    prim: Primitive, density: float, rng: np.random.Generator, skip_bottoms: bool
) -> list[F]:
    out: list[F] = []
    if isinstance(prim, Box):
        low, high = np.array(prim.low), np.array(prim.high)
        size = high - low
        for axis in range(3):
            for side in (0, 1):
                if skip_bottoms and axis == 2 and side == 0:
                    out.append(np.empty((0, 3)))
                    continue
                u, v = [a for a in range(3) if a != axis]
                n = rng.poisson(density * size[u] * size[v])
                p = low + rng.random((n, 3)) * size
                p[:, axis] = high[axis] if side else low[axis]
                out.append(p)
        return out
    base, r, h = np.array(prim.base), prim.radius, prim.height
    n = rng.poisson(density * 2 * np.pi * r * h)
    angle, z = rng.random(n) * 2 * np.pi, rng.random(n) * h
    out.append(base + np.stack([r * np.cos(angle), r * np.sin(angle), z], axis=1))
    for top in (True, False):
        if skip_bottoms and not top:
            out.append(np.empty((0, 3)))
            continue
        n = rng.poisson(density * np.pi * r * r)
        rho, angle = r * np.sqrt(rng.random(n)), rng.random(n) * 2 * np.pi
        zs = np.full(n, h if top else 0.0)
        out.append(base + np.stack([rho * np.cos(angle), rho * np.sin(angle), zs], axis=1))
    return out


# --------------------------------------------------------------------------- the Kinect frame

#: The appliance scene, world frame z up (metres): a counter (top at z = 0.9) against
#: a wall, an espresso machine with its parts, a mug and a toaster.
KITCHEN: list[Primitive] = [
    Box((-1.2, -0.6, 0.0), (1.2, 0.4, 0.9), (200, 190, 170)),  # counter
    Box((-1.6, 0.4, 0.0), (1.6, 0.45, 2.2), (228, 226, 232)),  # wall
    Box((-0.15, 0.05, 0.9), (0.15, 0.35, 1.28), (150, 20, 25)),  # machine body
    Box((-0.12, 0.15, 1.28), (0.12, 0.33, 1.40), (175, 185, 200)),  # water tank
    Box((-0.13, -0.08, 0.9), (0.13, 0.05, 0.93), (115, 115, 120)),  # drip tray
    Box((-0.15, -0.03, 1.15), (0.15, 0.05, 1.25), (150, 20, 25)),  # brew head housing
    Cylinder((0.0, 0.0, 1.09), 0.035, 0.06, (175, 175, 180)),  # group head
    Cylinder((0.12, -0.01, 0.98), 0.006, 0.17, (190, 190, 195)),  # steam wand
    Box((-0.01, -0.16, 1.07), (0.014, 0.0, 1.095), (25, 25, 25)),  # portafilter handle
    Box((-0.11, -0.05, 1.18), (-0.07, -0.03, 1.22), (20, 20, 20)),  # knob
    Cylinder((-0.4, -0.15, 0.9), 0.045, 0.1, (30, 60, 160)),  # mug
    Box((0.35, -0.05, 0.9), (0.62, 0.12, 1.08), (235, 225, 200)),  # toaster
    Box((0.42, 0.0, 1.08), (0.55, 0.07, 1.081), (60, 60, 60)),  # toaster slot plate
]


@dataclass(frozen=True)
class KinectFrame:
    """An organized frame: rows of ``points`` (H·W, 3) in the sensor frame, NaN where no
    depth; ``colours`` (H·W, 3) uint8; ``objects`` (H·W,) primitive index, −1 invalid;
    ``camera_to_world`` (4, 4); ``up`` (3,) world z in the sensor frame."""

    points: F
    colours: NDArray[np.uint8]
    objects: NDArray[np.int64]
    width: int
    height: int
    camera_to_world: F

    @property
    def up(self) -> F:
        return self.camera_to_world[:3, :3].T @ np.array([0.0, 0.0, 1.0])

    @property
    def valid(self) -> NDArray[np.bool_]:
        return np.asarray(np.isfinite(self.points).all(axis=1), dtype=np.bool_)


def _mesh(prim: Primitive) -> Any:
    import open3d as o3d

    if isinstance(prim, Box):
        low, high = np.array(prim.low), np.array(prim.high)
        mesh = o3d.geometry.TriangleMesh.create_box(*(high - low))
        mesh.translate(low)
    else:
        mesh = o3d.geometry.TriangleMesh.create_cylinder(prim.radius, prim.height, resolution=48)
        mesh.translate(np.array(prim.base) + np.array([0.0, 0.0, prim.height / 2]))
    return o3d.t.geometry.TriangleMesh.from_legacy(mesh)


def look_at(eye: F, target: F) -> F:
    """(4, 4) camera-to-world pose of a camera at ``eye`` looking at ``target`` (x right,
    y down, z forward; world z up)."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, np.array([0.0, 0.0, 1.0]))
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([right, down, forward], axis=1)
    pose[:3, 3] = eye
    return pose


def kinect_frame(
    *,
    width: int = 640,
    height: int = 480,
    seed: int = 0,
    eye: tuple[float, float, float] = (0.12, -0.7, 1.5),
    target: tuple[float, float, float] = (0.0, 0.15, 1.05),
    scene: Sequence[Primitive] | None = None,
) -> KinectFrame:
    """The kitchen scene (:data:`KITCHEN`) as a simulated Kinect sees it (see the module)."""
    import open3d as o3d

    primitives = KITCHEN if scene is None else scene
    rng = np.random.default_rng(seed)
    raycaster = o3d.t.geometry.RaycastingScene()
    for prim in primitives:
        raycaster.add_triangles(_mesh(prim))
    focal = 525.0 * width / 640
    u, v = np.meshgrid(np.arange(width), np.arange(height))
    directions = np.stack(
        [(u - (width - 1) / 2) / focal, (v - (height - 1) / 2) / focal, np.ones_like(u, float)],
        axis=-1,
    ).reshape(-1, 3)
    pose = look_at(np.array(eye), np.array(target))
    rays = np.hstack([np.tile(pose[:3, 3], (len(directions), 1)), directions @ pose[:3, :3].T])
    hits = raycaster.cast_rays(o3d.core.Tensor.from_numpy(rays.astype(np.float32)))
    t = hits["t_hit"].numpy().astype(np.float64)  # along the ray; its z in the camera is t
    ids = hits["geometry_ids"].numpy().astype(np.int64)
    normals = hits["primitive_normals"].numpy().astype(np.float64)
    hit = np.isfinite(t) & (t < 4.0)
    ids[~hit] = -1

    # Kinect v1 axial noise (Nguyen et al. 2012): 1.2 mm + 1.9 mm·(z − 0.4 m)²
    sigma = 0.0012 + 0.0019 * (np.where(hit, t, 1.0) - 0.4) ** 2
    depth = t + rng.normal(0.0, 1.0, len(t)) * sigma
    camera_points = directions * depth[:, None]
    world_dirs = directions @ pose[:3, :3].T
    world_dirs /= np.linalg.norm(world_dirs, axis=1, keepdims=True)
    cosine = np.abs(np.einsum("ij,ij->i", normals, world_dirs))
    dropped = (cosine < 0.12) | (rng.random(len(t)) < 0.01)
    valid = hit & ~dropped
    camera_points[~valid] = np.nan

    base = np.array([p.colour for p in primitives], dtype=np.float64)
    shade = 0.55 + 0.45 * cosine
    rgb = base[np.maximum(ids, 0)] * shade[:, None] + rng.normal(0.0, 3.0, (len(t), 3))
    rgb[~valid] = 0
    objects = np.where(valid, ids, -1)
    return KinectFrame(
        points=camera_points,
        colours=np.clip(np.rint(rgb), 0, 255).astype(np.uint8),
        objects=objects.astype(np.int64),
        width=width,
        height=height,
        camera_to_world=pose,
    )
