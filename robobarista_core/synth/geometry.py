"""Procedural part shapes and a simulated Kinect-like depth sensor.

Shapes are unions of primitives (cylinders, boxes, spheres) sampled on their
surface with normals. The sensor sits at the world origin; it sees a surface
point only if it is the nearest one along its pixel ray (self-occlusion and
occlusion by other parts) and faces the sensor; it adds depth noise that grows
with range, flying-pixel outliers, and drops patches of glossy surfaces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F = NDArray[np.float64]

#: Angular size of one Kinect pixel (≈ 1 / 580 rad).
PIXEL_RAD = 1.0 / 580.0


@dataclass(frozen=True)
class Cylinder:
    center: F
    axis: F  # unit
    radius: float
    length: float

    def area(self) -> float:
        return 2 * np.pi * self.radius * self.length + 2 * np.pi * self.radius**2


@dataclass(frozen=True)
class Box:
    center: F
    axes: F  # (3, 3), columns are the box axes
    half: F  # (3,)

    def area(self) -> float:
        hx, hy, hz = self.half
        return float(8 * (hx * hy + hy * hz + hx * hz))


@dataclass(frozen=True)
class Sphere:
    center: F
    radius: float

    def area(self) -> float:
        return 4 * np.pi * self.radius**2


Primitive = Cylinder | Box | Sphere


def _perpendicular(axis: F) -> tuple[F, F]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def sample_surface(prim: Primitive, n: int, rng: np.random.Generator) -> tuple[F, F]:
    """``n`` points uniformly on the surface of ``prim`` and their outward normals."""
    n = max(int(n), 1)
    if isinstance(prim, Sphere):
        normals = rng.normal(size=(n, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        return prim.center + prim.radius * normals, normals
    if isinstance(prim, Cylinder):
        u, v = _perpendicular(prim.axis)
        side = 2 * np.pi * prim.radius * prim.length
        cap = np.pi * prim.radius**2
        kind = rng.choice(3, size=n, p=np.array([side, cap, cap]) / (side + 2 * cap))
        phi = rng.uniform(0, 2 * np.pi, n)
        radial = np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v
        h = rng.uniform(-0.5, 0.5, n) * prim.length
        r = np.where(kind == 0, prim.radius, prim.radius * np.sqrt(rng.uniform(0, 1, n)))
        h = np.where(kind == 1, 0.5 * prim.length, np.where(kind == 2, -0.5 * prim.length, h))
        points = prim.center + r[:, None] * radial + h[:, None] * prim.axis
        normals = np.where(
            (kind == 0)[:, None], radial, np.where((kind == 1)[:, None], prim.axis, -prim.axis)
        )
        return points, normals
    hx, hy, hz = prim.half
    areas = np.array([hy * hz, hy * hz, hx * hz, hx * hz, hx * hy, hx * hy])
    face = rng.choice(6, size=n, p=areas / areas.sum())
    local = rng.uniform(-1, 1, (n, 3)) * prim.half
    axis_of_face = face // 2
    sign = np.where(face % 2 == 0, 1.0, -1.0)
    local[np.arange(n), axis_of_face] = sign * prim.half[axis_of_face]
    normals_local = np.zeros((n, 3))
    normals_local[np.arange(n), axis_of_face] = sign
    return prim.center + local @ prim.axes.T, normals_local @ prim.axes.T


def total_area(prims: list[Primitive]) -> float:
    return float(sum(p.area() for p in prims))


def sample_part(
    prims: list[Primitive], spacing: float, rng: np.random.Generator, cap: int = 60_000
) -> tuple[F, F]:
    """Surface samples of a union of primitives at about ``spacing`` metres apart."""
    area = total_area(prims)
    n_total = min(cap, max(200, int(area / spacing**2)))
    pts, nrm = [], []
    for prim in prims:
        k = max(20, int(n_total * prim.area() / area))
        p, nn = sample_surface(prim, k, rng)
        pts.append(p)
        nrm.append(nn)
    points = np.concatenate(pts)
    normals = np.concatenate(nrm)
    # Drop samples buried inside another primitive of the same part (joints of a union).
    inside = np.zeros(len(points), dtype=bool)
    offsets = np.cumsum([0] + [len(p) for p in pts])
    for k, prim in enumerate(prims):
        mine = np.zeros(len(points), dtype=bool)
        mine[offsets[k] : offsets[k + 1]] = True
        inside |= _inside(prim, points, 1e-4) & ~mine
    return points[~inside], normals[~inside]


def _inside(prim: Primitive, points: F, margin: float) -> NDArray[np.bool_]:
    if isinstance(prim, Sphere):
        return np.asarray(np.linalg.norm(points - prim.center, axis=1) < prim.radius - margin)
    if isinstance(prim, Cylinder):
        rel = points - prim.center
        h = rel @ prim.axis
        radial = np.linalg.norm(rel - h[:, None] * prim.axis, axis=1)
        return np.asarray(
            (np.abs(h) < 0.5 * prim.length - margin) & (radial < prim.radius - margin)
        )
    local = (points - prim.center) @ prim.axes
    return np.asarray(np.all(np.abs(local) < prim.half - margin, axis=1))


def depth_sigma(distance: F) -> F:
    """Kinect depth noise (m) at range ``distance`` (m): grows with the square of range."""
    return 0.0012 + 0.0019 * (distance - 0.4) ** 2


def observe(
    points: F,
    normals: F,
    owner: NDArray[np.int64],
    glossy: NDArray[np.bool_],
    pixel: float,
    rng: np.random.Generator,
) -> tuple[F, F, NDArray[np.int64]]:
    """What a depth sensor at the origin sees of world ``points`` owned by parts ``owner``.

    One point per pixel (the nearest along the ray), back faces culled, glossy
    highlights dropped, depth noise along the ray and flying-pixel outliers added.
    Returns the observed points, their true normals and owners.
    """
    distance = np.linalg.norm(points, axis=1)
    rays = points / distance[:, None]
    facing = -np.sum(rays * normals, axis=1)
    keep = facing > 0.05
    # Glossy surfaces: specular highlights saturate the sensor and go missing.
    keep &= ~(glossy[owner] & (facing > 0.93) & (rng.uniform(size=len(points)) < 0.85))
    points, normals, owner, distance, rays = (
        points[keep],
        normals[keep],
        owner[keep],
        distance[keep],
        rays[keep],
    )
    azimuth = np.arctan2(rays[:, 1], rays[:, 0])
    elevation = np.arcsin(np.clip(rays[:, 2], -1, 1))
    ia = np.floor(azimuth / pixel).astype(np.int64)
    ie = np.floor(elevation / pixel).astype(np.int64)
    key = (ia - ia.min()) * (ie.max() - ie.min() + 1) + (ie - ie.min())
    order = np.lexsort((distance, key))
    first = np.ones(len(order), dtype=bool)
    first[1:] = key[order][1:] != key[order][:-1]
    chosen = order[first]
    points, normals, owner, distance, rays = (
        points[chosen],
        normals[chosen],
        owner[chosen],
        distance[chosen],
        rays[chosen],
    )
    noisy = points + (rng.normal(size=len(points)) * depth_sigma(distance))[:, None] * rays
    noisy += rng.normal(scale=0.0004, size=noisy.shape)
    outliers = rng.uniform(size=len(points)) < rng.uniform(0.004, 0.025)
    shift = rng.choice([-1.0, 1.0], size=len(points)) * rng.uniform(0.01, 0.08, len(points))
    noisy[outliers] += (shift[:, None] * rays)[outliers]
    return noisy, normals, owner


def drop_patches(points: F, rng: np.random.Generator, count: int) -> NDArray[np.bool_]:
    """A mask that removes ``count`` roughly spherical patches (missing glossy/dark spots)."""
    keep = np.ones(len(points), dtype=bool)
    for _ in range(count):
        if keep.sum() < 150:
            break
        centre = points[rng.integers(len(points))]
        radius = rng.uniform(0.004, 0.015)
        keep &= np.linalg.norm(points - centre, axis=1) > radius
    return keep


def shade(
    base: NDArray[np.int64], normals: F, glossy: bool, rng: np.random.Generator
) -> NDArray[np.uint8]:
    """Colours: base colour lit by a light near the sensor, plus sensor noise."""
    light = np.array([0.3, 0.2, 0.93])
    light /= np.linalg.norm(light)
    lambert = np.abs(normals @ light)
    rgb = base[None, :] * (0.55 + 0.45 * lambert)[:, None]
    if glossy:
        rgb += (200.0 * lambert**12)[:, None]
    rgb += rng.normal(scale=7.0, size=rgb.shape)
    return np.clip(np.round(rgb), 0, 255).astype(np.uint8)


def frame_from(approach: F, finger: F) -> F:
    """Gripper orientation matrix: z along ``approach``, x along the finger closing axis."""
    z = approach / np.linalg.norm(approach)
    x = finger - (finger @ z) * z
    if np.linalg.norm(x) < 1e-6:
        x, _ = _perpendicular(z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def axis_rotation(axis: F, angle: float) -> F:
    """Rotation matrix about unit ``axis`` by ``angle`` radians (Rodrigues)."""
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)
