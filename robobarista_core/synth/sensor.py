"""A simulated Kinect (v1): organized 640×480 depth views of a scene of solids, stitched.

A view casts one ray per pixel from the sensor (open3d's Embree ray casting against
the solids' triangle meshes; normals are the primitives' exact ones) and degrades
the depth as a Kinect does:

- *self-occlusion*: only the nearest surface along a ray is seen, and only where the
  IR projector, 7.5 cm beside the camera, lights it too (the shadow bands beside
  foreground edges);
- no return at grazing incidence, outside the 0.45–4 m range, on the specular
  highlights of glossy surfaces, and on a few dark or shiny spots of the parts;
- depth noise along the ray that grows with the square of range, and a little
  lateral noise;
- *flying pixels*: at depth edges, pixels that mix the near and the far depth; and a
  small rate of outliers shifted along their ray;
- colours: the surface's colour lit from near the sensor, highlights on glossy
  surfaces, sensor noise.

Views are then *stitched* into the world frame of the first one, each other view
with a small registration error (a rigid misalignment of at most
:data:`MAX_STITCH_TRANSLATION_M` and :data:`MAX_STITCH_ROTATION_RAD` about the
scanned object), and thinned on a voxel grid to a point budget.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import NDArray

from robobarista_core.synth.geometry import F, Primitive, normals_at, rotate, tessellate

WIDTH, HEIGHT = 640, 480
#: Focal length of the Kinect's depth camera in pixels (one pixel ≈ 1 / 580 rad).
FOCAL_PX = 580.0
MIN_RANGE_M, MAX_RANGE_M = 0.45, 4.0
#: The IR projector sits this far from the depth camera, along the camera's −x.
PROJECTOR_BASELINE_M = 0.075
#: Bounds of the registration error of a stitched view (the first view has none).
MAX_STITCH_TRANSLATION_M = 0.005
MAX_STITCH_ROTATION_RAD = math.radians(0.5)
#: Owner of a pixel with no depth, of the support and of the appliance body; parts are 0, 1, ...
NO_RETURN, SUPPORT, BODY = -3, -2, -1
#: Below this cosine between the ray and the surface normal the sensor gets no return.
GRAZING_COSINE = 0.1
_LIGHT = np.array([0.3, 0.2, 0.93]) / np.linalg.norm([0.3, 0.2, 0.93])


@dataclass(frozen=True)
class Material:
    """A surface's colour (r, g, b 0..255) and how shiny it is.

    ``specular`` > 0 makes the sensor lose the surface where it faces the sensor
    within about ``acos(1 - specular)`` (a blob with ragged edges; each of its pixels
    lost with probability ``dropout``); ``absorb`` is the chance of no return anywhere
    (glass); ``highlight`` adds specular highlights to the colour.
    """

    colour: tuple[int, int, int]
    specular: float = 0.0
    dropout: float = 0.0
    absorb: float = 0.0
    highlight: bool = False


@dataclass(frozen=True)
class Solid:
    """A primitive in the world frame, its owner (SUPPORT, BODY or a part index), material."""

    primitive: Primitive
    owner: int
    material: Material


@dataclass(frozen=True)
class DropPatch:
    """A dark or shiny spot of a part that returns no depth in any view."""

    centre: F
    radius: float
    owner: int


@dataclass(frozen=True, eq=False)
class SensorPose:
    """``position`` (3,) and ``rotation`` (3, 3) of the camera in the world; the columns
    of ``rotation`` are the optical frame's x (right), y (down), z (viewing direction)."""

    position: F
    rotation: F

    @classmethod
    def looking_at(cls, position: F, target: F, up: F | None = None) -> SensorPose:
        """A level camera (no roll) at ``position`` looking at ``target``."""
        up = np.array([0.0, 0.0, 1.0]) if up is None else up
        z = np.asarray(target, dtype=np.float64) - position
        z /= np.linalg.norm(z)
        x = np.cross(z, up)
        x /= np.linalg.norm(x)
        return cls(np.asarray(position, dtype=np.float64), np.column_stack([x, np.cross(z, x), z]))

    def to_world(self, points: F) -> F:
        """Camera-frame points (N, 3) → world (N, 3)."""
        return rotate(np.asarray(points, dtype=np.float64), self.rotation) + self.position


@dataclass(frozen=True, eq=False)
class OrganizedFrame:
    """One view as the Kinect gives it: a :data:`HEIGHT` × :data:`WIDTH` grid of pixels.

    ``xyz`` (H, W, 3) float32, metres, in the camera's optical frame (x right, y down,
    z forward), NaN where there is no depth; ``rgb`` (H, W, 3) uint8, 0 there;
    ``owner`` (H, W) int16: :data:`NO_RETURN`, :data:`SUPPORT`, :data:`BODY` or the
    index of the part the pixel sees; ``pose`` maps the optical frame to the world.
    """

    xyz: NDArray[np.float32]
    rgb: NDArray[np.uint8]
    owner: NDArray[np.int16]
    pose: SensorPose

    @property
    def valid(self) -> NDArray[np.bool_]:
        """(H, W) True where the pixel has a depth."""
        return np.asarray(~np.isnan(self.xyz[..., 2]))

    def world_points(self) -> F:
        """(N, 3) the valid pixels' points in the world, in row-major pixel order."""
        return self.pose.to_world(self.xyz[self.valid].astype(np.float64))


@cache
def _pixel_rays() -> NDArray[np.float64]:
    """(H·W, 3) unit rays of the pixels in the optical frame, row-major."""
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH]
    cx, cy = (WIDTH - 1) / 2, (HEIGHT - 1) / 2
    rays = np.stack(
        [(u - cx) / FOCAL_PX, (v - cy) / FOCAL_PX, np.ones((HEIGHT, WIDTH))], axis=-1
    ).reshape(-1, 3)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    rays.setflags(write=False)
    return rays


def depth_sigma(distance: F) -> F:
    """Kinect depth noise (m) at range ``distance`` (m): grows with the square of range."""
    return np.asarray(0.0012 + 0.0019 * (distance - 0.4) ** 2)


def shade(
    base: NDArray[np.float64], normals: F, highlight: NDArray[np.bool_], rng: np.random.Generator
) -> NDArray[np.uint8]:
    """Colours (N, 3): base colours (N, 3) lit by a light near the sensor, plus noise."""
    lambert = np.abs(normals @ _LIGHT)
    rgb = base * (0.55 + 0.45 * lambert)[:, None]
    rgb += np.where(highlight, 200.0 * lambert**12, 0.0)[:, None]
    rgb += rng.normal(scale=7.0, size=rgb.shape)
    return np.clip(np.round(rgb), 0, 255).astype(np.uint8)


class SolidScene:
    """The solids of one scene, ready for ray casting."""

    def __init__(self, solids: Sequence[Solid]) -> None:
        import open3d as o3d  # imported here: the rest of the generator does not need it

        self.solids = list(solids)
        self._o3d = o3d
        self._scene = o3d.t.geometry.RaycastingScene()
        self._geometry_solid: list[int] = []
        for k, solid in enumerate(self.solids):
            vertices, triangles = tessellate(solid.primitive)
            self._scene.add_triangles(
                o3d.core.Tensor.from_numpy(vertices),
                o3d.core.Tensor.from_numpy(triangles.astype(np.uint32)),
            )
            self._geometry_solid.append(k)
        self.owner = np.array([s.owner for s in self.solids], dtype=np.int16)
        self.colour = np.array([s.material.colour for s in self.solids], dtype=np.float64)
        self.specular = np.array([s.material.specular for s in self.solids])
        self.dropout = np.array([s.material.dropout for s in self.solids])
        self.absorb = np.array([s.material.absorb for s in self.solids])
        self.highlight = np.array([s.material.highlight for s in self.solids])

    def cast(self, origins: F, directions: F) -> tuple[F, NDArray[np.int64]]:
        """Distance along each ray to the first hit (inf on a miss), and the solid hit (−1)."""
        rays = np.concatenate(
            [np.broadcast_to(origins, directions.shape), directions], axis=1
        ).astype(np.float32)
        answer = self._scene.cast_rays(self._o3d.core.Tensor.from_numpy(rays))
        t = answer["t_hit"].numpy().astype(np.float64)
        geometry = answer["geometry_ids"].numpy().astype(np.int64)
        hit = np.isfinite(t)
        solid = np.full(len(t), -1, dtype=np.int64)
        solid[hit] = np.asarray(self._geometry_solid)[geometry[hit]]
        return t, solid

    def normals(self, points: F, solid: NDArray[np.int64]) -> F:
        """Exact outward normals (N, 3) at ``points`` on the solids ``solid`` (N,)."""
        out = np.zeros_like(points)
        order = np.argsort(solid.astype(np.int16), kind="stable")
        ids = solid[order]
        cuts = np.flatnonzero(np.diff(ids)) + 1
        for group in np.split(order, cuts):
            if len(group):
                prim = self.solids[int(solid[group[0]])].primitive
                out[group] = normals_at(prim, points[group])
        return out


def _lattice() -> NDArray[np.int64]:
    """Pixel indices of every other pixel of every other row."""
    v, u = np.mgrid[0:HEIGHT:2, 0:WIDTH:2]
    return np.asarray((v * WIDTH + u).reshape(-1), dtype=np.int64)


def _blocks_around(lattice: NDArray[np.int64]) -> NDArray[np.int64]:
    """Every pixel of the 2×2 blocks of ``lattice`` pixels and of their 8 neighbours."""
    v, u = lattice // WIDTH, lattice % WIDTH
    dv, du = np.mgrid[-2:4, -2:4]
    vv = (v[:, None] + dv.reshape(-1)[None, :]).reshape(-1)
    uu = (u[:, None] + du.reshape(-1)[None, :]).reshape(-1)
    inside = (vv >= 0) & (vv < HEIGHT) & (uu >= 0) & (uu < WIDTH)
    return np.unique(vv[inside] * WIDTH + uu[inside])


def scan_view(
    scene: SolidScene | Sequence[Solid],
    pose: SensorPose,
    rng: np.random.Generator,
    colour_rng: np.random.Generator | None = None,
    *,
    patches: Sequence[DropPatch] = (),
    foveated: bool = False,
) -> OrganizedFrame:
    """One organized 640×480 Kinect view of ``scene`` from ``pose`` (see the module doc).

    ``rng`` draws the depth errors, ``colour_rng`` (``rng`` when None) the colour noise.
    ``foveated`` casts every pixel only around the parts and every other pixel of every
    other row elsewhere (the skipped pixels have no depth): the generator's economy, as
    it thins all but the parts to a voxel about that coarse.
    """
    solids = scene if isinstance(scene, SolidScene) else SolidScene(scene)
    colour_rng = rng if colour_rng is None else colour_rng
    all_rays = _pixel_rays()
    if foveated:
        pixels = _lattice()
        t, solid = solids.cast(pose.position, rotate(all_rays[pixels], pose.rotation))
        on_part = pixels[(solid >= 0) & (solids.owner[np.maximum(solid, 0)] >= 0)]
        fine = np.setdiff1d(_blocks_around(on_part), pixels, assume_unique=True)
        t_fine, solid_fine = solids.cast(pose.position, rotate(all_rays[fine], pose.rotation))
        pixels = np.concatenate([pixels, fine])
        t, solid = np.concatenate([t, t_fine]), np.concatenate([solid, solid_fine])
    else:
        pixels = np.arange(HEIGHT * WIDTH)
        t, solid = solids.cast(pose.position, rotate(all_rays, pose.rotation))
    hit = solid >= 0
    pixels, t_hit, s_hit = pixels[hit], t[hit], solid[hit]
    rays_cam = all_rays[pixels]
    d_hit = rotate(rays_cam, pose.rotation)
    points = pose.position + t_hit[:, None] * d_hit
    normals = solids.normals(points, s_hit)
    facing = -np.einsum("ij,ij->i", normals, d_hit)
    depth = t_hit * rays_cam[:, 2]
    keep = (facing > GRAZING_COSINE) & (depth >= MIN_RANGE_M) & (depth <= MAX_RANGE_M)
    # The projector's shadow: the spot must be lit by the projector beside the camera.
    # Shadows fall only beside depth edges, so only pixels near one are tested.
    image = np.full(HEIGHT * WIDTH, np.nan)
    image[pixels] = t_hit
    near_edge = _near_depth_edges(image.reshape(HEIGHT, WIDTH)).reshape(-1)[pixels]
    test = np.flatnonzero(near_edge & keep)
    projector = pose.position - PROJECTOR_BASELINE_M * pose.rotation[:, 0]
    to_spot = points[test] - projector
    reach = np.linalg.norm(to_spot, axis=1)
    t_lit, _ = solids.cast(projector, to_spot / reach[:, None])
    keep[test[t_lit < reach - 0.004]] = False
    # Specular highlights saturate the sensor; glass and dark plastic absorb.
    specular = solids.specular[s_hit]
    ragged = facing + rng.normal(size=len(pixels)) * specular / 4
    shiny = (specular > 0) & (ragged > 1 - specular)
    chance = rng.uniform(size=len(pixels))
    keep &= ~(shiny & (chance < solids.dropout[s_hit]))
    keep &= ~(~shiny & (chance < solids.absorb[s_hit]))
    owner = solids.owner[s_hit]
    for patch in patches:
        near = np.linalg.norm(points - patch.centre, axis=1) < patch.radius
        keep &= ~(near & (owner == patch.owner))
    image[:] = np.nan
    image[pixels[keep]] = t_hit[keep]
    mixed = _flying_pixels(image.reshape(HEIGHT, WIDTH), rng)
    if foveated:  # the lattice's neighbours are two pixels apart
        mixed[::2, ::2] = _flying_pixels(mixed[::2, ::2], rng)
    kept = pixels[keep]
    r = mixed.reshape(-1)[kept]
    r = r + rng.normal(size=len(r)) * depth_sigma(r)
    outliers = rng.uniform(size=len(r)) < rng.uniform(0.004, 0.02)
    n_out = int(outliers.sum())
    r[outliers] += rng.choice([-1.0, 1.0], size=n_out) * rng.uniform(0.01, 0.08, n_out)
    cam = rays_cam[keep] * r[:, None] + rng.normal(scale=0.0004, size=(len(r), 3))
    xyz = np.full((HEIGHT * WIDTH, 3), np.nan, dtype=np.float32)
    xyz[kept] = cam
    rgb = np.zeros((HEIGHT * WIDTH, 3), dtype=np.uint8)
    s_kept = s_hit[keep]
    rgb[kept] = shade(solids.colour[s_kept], normals[keep], solids.highlight[s_kept], colour_rng)
    own = np.full(HEIGHT * WIDTH, NO_RETURN, dtype=np.int16)
    own[kept] = owner[keep]
    return OrganizedFrame(
        xyz.reshape(HEIGHT, WIDTH, 3),
        rgb.reshape(HEIGHT, WIDTH, 3),
        own.reshape(HEIGHT, WIDTH),
        pose,
    )


#: Pixels this far beside a depth edge are tested for the projector's shadow (its
#: width is baseline × focal × (1/near − 1/far): 15 px for 0.5 m behind 1 m).
_SHADOW_PX = 24


def _near_depth_edges(ranges: F) -> NDArray[np.bool_]:
    """(H, W) pixels within :data:`_SHADOW_PX` columns of a depth edge or a silhouette."""
    valid = ~np.isnan(ranges)
    jump = np.abs(np.diff(ranges, axis=1)) > 0.01
    jump |= valid[:, 1:] != valid[:, :-1]
    edge = np.zeros_like(valid)
    edge[:, 1:] |= jump
    edge[:, :-1] |= jump
    counts = np.cumsum(
        np.pad(edge, ((0, 0), (_SHADOW_PX + 1, _SHADOW_PX))).astype(np.int32), axis=1
    )
    window = counts[:, 2 * _SHADOW_PX + 1 :] - counts[:, : -2 * _SHADOW_PX - 1]
    return np.asarray(window > 0)


def _flying_pixels(ranges: F, rng: np.random.Generator) -> F:
    """Mix the depth of some pixels at depth edges with their nearer neighbour's.

    A Kinect pixel that straddles an edge reports a depth between the two surfaces.
    ``ranges`` (H, W), NaN where there is no depth.
    """
    out = ranges.copy()
    rate = rng.uniform(0.15, 0.4)
    for transpose in (False, True):
        a = ranges.T if transpose else ranges
        o = out.T if transpose else out
        near, far = a[:, :-1], a[:, 1:]
        jump = far - near  # > 0: the right (lower) pixel is farther
        rows, cols = np.nonzero(np.abs(jump) > 0.02 + 0.02 * np.fmin(near, far))
        chosen = rng.uniform(size=len(rows)) < rate
        rows, cols = rows[chosen], cols[chosen]
        step = jump[rows, cols]
        mix = rng.uniform(0.15, 0.85, size=len(rows)) * step
        farther = step > 0
        o[rows[farther], cols[farther] + 1] = near[rows[farther], cols[farther]] + mix[farther]
        o[rows[~farther], cols[~farther]] = far[rows[~farther], cols[~farther]] - mix[~farther]
    return out


# -- stitching ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Misalignment:
    """A stitched view's registration error: ``rotation`` (3, 3) about ``pivot`` (3,), then
    ``translation`` (3,). The identity for the first view."""

    rotation: F
    translation: F
    pivot: F

    @property
    def angle(self) -> float:
        return float(np.arccos(np.clip((np.trace(self.rotation) - 1) / 2, -1.0, 1.0)))

    def apply(self, points: F) -> F:
        return rotate(points - self.pivot, self.rotation) + self.pivot + self.translation


def misalignment(rng: np.random.Generator, pivot: F) -> Misalignment:
    """A random registration error within the stitching bounds."""
    from robobarista_core.synth.geometry import axis_rotation

    axis = rng.normal(size=3)
    angle = rng.uniform(0.15, 1.0) * MAX_STITCH_ROTATION_RAD
    direction = rng.normal(size=3)
    shift = rng.uniform(0.2, 1.0) * MAX_STITCH_TRANSLATION_M
    return Misalignment(
        axis_rotation(axis / np.linalg.norm(axis), angle),
        shift * direction / np.linalg.norm(direction),
        np.asarray(pivot, dtype=np.float64),
    )


@dataclass(frozen=True, eq=False)
class Stitched:
    """Views in one world frame: ``xyz`` (N, 3), ``rgb`` (N, 3) uint8, ``owner`` (N,)
    int16 and ``view`` (N,) int16 per point; each view's ``misalignments``."""

    xyz: F
    rgb: NDArray[np.uint8]
    owner: NDArray[np.int16]
    view: NDArray[np.int16]
    misalignments: list[Misalignment]


def stitch(frames: Sequence[OrganizedFrame], misalignments: Sequence[Misalignment]) -> Stitched:
    """The frames' valid points in the world frame, each view moved by its misalignment."""
    xyz, rgb, owner, view = [], [], [], []
    for k, (frame, error) in enumerate(zip(frames, misalignments, strict=True)):
        valid = frame.valid
        xyz.append(error.apply(frame.world_points()))
        rgb.append(frame.rgb[valid])
        owner.append(frame.owner[valid])
        view.append(np.full(int(valid.sum()), k, dtype=np.int16))
    return Stitched(
        np.concatenate(xyz),
        np.concatenate(rgb),
        np.concatenate(owner),
        np.concatenate(view),
        list(misalignments),
    )


def thin(xyz: F, cell: float, rng: np.random.Generator) -> NDArray[np.int64]:
    """Indices of one point of ``xyz`` (N, 3) per ``cell``-metre voxel, in random order.

    The survivor of a voxel is a random one of its points (not their mean), so the
    sensor's noise is kept. One sort of N packed keys, no hash table.
    """
    n = len(xyz)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    keys = np.floor((xyz - xyz.min(axis=0)) / cell).astype(np.int64)
    span = keys.max(axis=0) + 1
    packed = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    bits = max(1, int(n - 1).bit_length())
    if int(span.prod()) >= 1 << (63 - bits):
        raise ValueError(f"thin: {n} points over {span} voxels do not fit one key")
    order = rng.permutation(n)
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    ranked = np.sort((packed << bits) | rank)
    voxel = ranked >> bits
    first = np.ones(n, dtype=bool)
    first[1:] = voxel[1:] != voxel[:-1]
    survivors = order[ranked[first] & ((1 << bits) - 1)]
    return np.asarray(survivors[rng.permutation(len(survivors))], dtype=np.int64)
