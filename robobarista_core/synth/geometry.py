"""Shapes as unions of primitives (boxes, cylinders, spheres): surface samples, distances.

The primitives themselves are the dataset's (:mod:`robobarista_core.dataset.appliance`),
so that what the generator builds is what ``info.yaml`` describes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robobarista_core.dataset.appliance import Box, Cylinder, Primitive, Sphere

F = NDArray[np.float64]

__all__ = ["Box", "Cylinder", "F", "Primitive", "Sphere"]


def rotate(points: F, rotation: F) -> F:
    """``points`` (N, 3) times ``rotation.T`` (3, 3): each point rotated.

    einsum rather than ``@``: for (N, 3) by (3, 3), BLAS threads cost more than they
    save (4× slower on a busy machine).
    """
    return np.einsum("ij,kj->ik", points, rotation)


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
        return prim.centre + prim.radius * normals, normals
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
        points = prim.centre + r[:, None] * radial + h[:, None] * prim.axis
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
    return prim.centre + local @ prim.axes.T, normals_local @ prim.axes.T


def signed_distance(prim: Primitive, points: F) -> F:
    """(N,) signed distance (m) of world ``points`` (N, 3) to ``prim``: < 0 inside."""
    rel = np.asarray(points, dtype=np.float64) - prim.centre
    if isinstance(prim, Sphere):
        return np.asarray(np.linalg.norm(rel, axis=1) - prim.radius)
    if isinstance(prim, Cylinder):
        h = np.einsum("ij,j->i", rel, prim.axis)
        radial = np.linalg.norm(rel - h[:, None] * prim.axis, axis=1)
        d = np.column_stack([radial - prim.radius, np.abs(h) - 0.5 * prim.length])
    else:
        d = np.abs(rotate(rel, prim.axes.T)) - prim.half
    outside = np.linalg.norm(np.maximum(d, 0.0), axis=1)
    return np.asarray(outside + np.minimum(d.max(axis=1), 0.0))


def surface_distance(prims: list[Primitive] | tuple[Primitive, ...], points: F) -> F:
    """(N,) distance (m) of ``points`` to the nearest surface of any of ``prims``."""
    return np.asarray(np.min([np.abs(signed_distance(p, points)) for p in prims], axis=0))


def bounds(prim: Primitive) -> tuple[F, F]:
    """The axis-aligned bounding box (lower (3,), upper (3,)) of a primitive."""
    if isinstance(prim, Sphere):
        extent = np.full(3, prim.radius)
    elif isinstance(prim, Cylinder):
        a = prim.axis
        extent = 0.5 * prim.length * np.abs(a) + prim.radius * np.sqrt(np.clip(1 - a**2, 0, 1))
    else:
        extent = np.abs(prim.axes) @ prim.half
    return prim.centre - extent, prim.centre + extent


def _segments(radius: float) -> int:
    """Facets around a circle: about 3 mm each, 24 to 96 (the chord sags < 0.1 mm)."""
    return int(np.clip(np.ceil(2 * np.pi * radius / 0.003), 24, 96))


def tessellate(prim: Primitive) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    """A closed triangle mesh of ``prim``: vertices (V, 3) and triangles (T, 3)."""
    if isinstance(prim, Box):
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        vertices = prim.centre + (corners * prim.half) @ prim.axes.T
        quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        box_faces = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
        return vertices.astype(np.float32), np.asarray(box_faces, dtype=np.int32)
    n = _segments(prim.radius)
    if isinstance(prim, Cylinder):
        u, v = _perpendicular(prim.axis)
        phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
        ring = prim.radius * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)
        half = 0.5 * prim.length * prim.axis
        vertices = np.concatenate(
            [prim.centre - half + ring, prim.centre + half + ring, [prim.centre - half],
             [prim.centre + half]]
        )  # fmt: skip
        k = np.arange(n)
        nxt = (k + 1) % n
        faces = np.concatenate(
            [
                np.column_stack([k, nxt, n + nxt]),
                np.column_stack([k, n + nxt, n + k]),
                np.column_stack([np.full(n, 2 * n), nxt, k]),
                np.column_stack([np.full(n, 2 * n + 1), n + k, n + nxt]),
            ]
        )
        return vertices.astype(np.float32), faces.astype(np.int32)
    rings = max(12, n // 2)
    theta = np.linspace(0, np.pi, rings + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    sphere = np.stack(
        [
            np.sin(theta)[:, None] * np.cos(phi)[None, :],
            np.sin(theta)[:, None] * np.sin(phi)[None, :],
            np.repeat(np.cos(theta)[:, None], n, axis=1),
        ],
        axis=-1,
    ).reshape(-1, 3)
    vertices = prim.centre + prim.radius * np.concatenate([[[0, 0, 1]], sphere, [[0, 0, -1]]])
    last = len(vertices) - 1
    faces_list = []
    k = np.arange(n)
    nxt = (k + 1) % n
    faces_list.append(np.column_stack([np.zeros(n, dtype=int), 1 + k, 1 + nxt]))
    for r in range(rings - 2):
        a, b = 1 + r * n, 1 + (r + 1) * n
        faces_list.append(np.column_stack([a + k, b + k, b + nxt]))
        faces_list.append(np.column_stack([a + k, b + nxt, a + nxt]))
    base = 1 + (rings - 2) * n
    faces_list.append(np.column_stack([base + k, np.full(n, last), base + nxt]))
    return vertices.astype(np.float32), np.concatenate(faces_list).astype(np.int32)


def normals_at(prim: Primitive, points: F) -> F:
    """(N, 3) outward unit normals of ``prim``'s surface at (or near) ``points``."""
    rel = np.asarray(points, dtype=np.float64) - prim.centre
    if isinstance(prim, Sphere):
        out = rel
    elif isinstance(prim, Cylinder):
        h = np.einsum("ij,j->i", rel, prim.axis)
        radial = rel - h[:, None] * prim.axis
        rho = np.linalg.norm(radial, axis=1)
        on_cap = (0.5 * prim.length - np.abs(h)) < (prim.radius - rho)
        out = np.where(on_cap[:, None], np.sign(h)[:, None] * prim.axis, radial)
    else:
        local = rotate(rel, prim.axes.T) / prim.half
        face = np.argmax(np.abs(local), axis=1)
        rows = np.arange(len(local))
        out = prim.axes[:, face].T * np.sign(local[rows, face])[:, None]
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return np.asarray(out / np.where(norm > 0, norm, 1.0))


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
