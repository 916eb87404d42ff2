"""Whole appliances in their surroundings, and how they are scanned.

Each object is an appliance body of its kind's shape, built from boxes, cylinders
and spheres in the object frame of :mod:`robobarista_core.synth.catalog` (x right,
y into the object, z up; front face y = 0, top face z = height), with its parts
mounted where the catalog puts them. The body keeps inside the object's box (so
the parts on its front and top faces stay free); optional details (a drip grate, a
porthole, a cup warmer) are left out wherever they would touch a part or the space
it moves through. The appliance stands on (or hangs from) a support — a counter with
a backsplash, the floor before a wall, a wall, or a table — with a little clutter-free
room around it.

:func:`scan_appliance` then scans it with the simulated Kinect
(:mod:`robobarista_core.synth.sensor`) from one to three viewpoints, the first at
the world origin, stitches the views and thins the result to the scene's budget.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robobarista_core.dataset.appliance import SupportType
from robobarista_core.synth.catalog import _RED, COLOURS, GLOSSY, Kind, PartSpec
from robobarista_core.synth.geometry import (
    Box,
    Cylinder,
    F,
    Primitive,
    Sphere,
    axis_rotation,
    bounds,
    sample_surface,
)
from robobarista_core.synth.sensor import (
    BODY,
    SUPPORT,
    DropPatch,
    Material,
    Misalignment,
    OrganizedFrame,
    SensorPose,
    Solid,
    SolidScene,
    Stitched,
    misalignment,
    scan_view,
    stitch,
    thin,
)

#: Colours of bodies and surroundings, beside the parts' :data:`COLOURS`.
SURFACE_COLOURS: dict[str, tuple[int, int, int]] = {
    **COLOURS,
    "steel": (165, 168, 172),
    "cream": (232, 222, 196),
    "wood": (146, 100, 62),
    "oak": (192, 152, 104),
    "ceramic": (240, 240, 235),
    "glass": (160, 185, 200),
    "dark": (34, 34, 37),
    "granite": (92, 92, 98),
    "laminate": (214, 208, 196),
    "slate": (62, 64, 68),
    "plaster": (234, 231, 224),
    "beige": (214, 198, 168),
    "tile": (200, 204, 208),
    "concrete": (150, 149, 144),
    "linoleum": (122, 118, 110),
}
_METALLIC = {"silver", "chrome", "steel"}

_ROLE_COLOURS: dict[str, tuple[str, ...]] = {
    "trim": ("black", "grey", "silver"),
    "dark": ("dark",),
    "metal": ("steel", "chrome"),
    "light": ("white", "cream", "beige"),
    "glass": ("glass",),
    "ceramic": ("ceramic",),
    "accent": _RED,
    "counter": ("granite", "laminate", "wood", "slate", "white"),
    "cabinet": ("white", "wood", "oak", "grey"),
    "wall": ("plaster", "beige", "tile", "white"),
    "floor": ("tile", "concrete", "linoleum", "oak"),
    "skirting": ("white", "wood"),
    "table": ("wood", "oak", "white", "laminate"),
    "casing": ("white", "wood"),
}
#: The scan keeps at least this many points of every part where it can.
MIN_PART_POINTS = 40
#: The finest voxel (m) the scene is thinned to: about a Kinect pixel at 0.9 m.
MIN_CELL_M = 0.0015
#: Extra room (m) kept free of optional details around a part and its motion.
_CLEARANCE_M = 0.015


def material(name: str) -> Material:
    """How the sensor sees a body or surrounding surface of colour ``name``."""
    colour = SURFACE_COLOURS[name]
    if name in _METALLIC:
        return Material(colour, specular=0.03, dropout=1.0, highlight=True)
    if name in ("black", "dark"):
        return Material(colour, specular=0.012, dropout=1.0, highlight=True)
    if name == "ceramic":
        return Material(colour, specular=0.015, dropout=1.0, highlight=True)
    if name == "glass":
        return Material(colour, specular=0.05, dropout=0.9, absorb=0.55, highlight=True)
    return Material(colour)


def part_material(spec: PartSpec, colour: str) -> Material:
    """A part's material: glossy parts lose their highlights (as the part scans always did)."""
    rgb = COLOURS[colour]
    highlight = colour in GLOSSY
    if spec.glossy:
        return Material(rgb, specular=0.07, dropout=0.85, highlight=highlight)
    return Material(rgb, highlight=highlight)


# -- building -----------------------------------------------------------------------------
@dataclass
class _Builder:
    """Collects primitives (object frame) with a role; optional ones keep clear of parts."""

    size: tuple[float, float, float]
    rng: np.random.Generator
    keepout: list[tuple[F, F]]
    prims: list[tuple[Primitive, str]] = field(default_factory=list)

    @property
    def W(self) -> float:  # noqa: N802 - the catalog's width, height, depth
        return self.size[0]

    @property
    def H(self) -> float:  # noqa: N802
        return self.size[1]

    @property
    def D(self) -> float:  # noqa: N802
        return self.size[2]

    def u(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def _add(self, prim: Primitive, role: str, optional: bool) -> bool:
        if optional:
            lo, hi = bounds(prim)
            for k_lo, k_hi in self.keepout:
                if np.all(lo < k_hi) and np.all(k_lo < hi):
                    return False
        self.prims.append((prim, role))
        return True

    def box(
        self,
        x: tuple[float, float],
        y: tuple[float, float],
        z: tuple[float, float],
        role: str = "shell",
        *,
        optional: bool = False,
    ) -> bool:
        lo = np.array([x[0], y[0], z[0]])
        hi = np.array([x[1], y[1], z[1]])
        if np.any(hi - lo <= 1e-4):
            return False
        return self._add(Box((lo + hi) / 2, np.eye(3), (hi - lo) / 2), role, optional)

    def cylinder(
        self, a: F | list[float], b: F | list[float], r: float, role: str = "shell", *,
        optional: bool = False,
    ) -> bool:  # fmt: skip
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        length = float(np.linalg.norm(b - a))
        if length <= 1e-4 or r <= 1e-4:
            return False
        return self._add(Cylinder((a + b) / 2, (b - a) / length, r, length), role, optional)

    def sphere(
        self, c: F | list[float], r: float, role: str = "shell", *, optional: bool = False
    ) -> bool:
        return self._add(Sphere(np.asarray(c, dtype=np.float64), r), role, optional)


Body = Callable[[_Builder], None]


def _espresso(b: _Builder) -> None:
    W, H, D = b.size
    top = b.u(0.4, 0.5) * H
    b.box((-W / 2, W / 2), (0, D), (top, H))
    b.box((-W / 2, W / 2), (0.45 * D, D), (0.04 * H, top))
    b.box((-W / 2, W / 2), (0, D), (0, 0.04 * H), "trim")
    b.box((-0.38 * W, 0.38 * W), (0.03, 0.45 * D), (0.04 * H, 0.04 * H + 0.012), "dark")
    b.cylinder([0, 0.2 * D, top - 0.035], [0, 0.2 * D, top], 0.035, "metal", optional=True)
    b.box((-0.45 * W, 0.45 * W), (0.08 * D, 0.92 * D), (H, H + 0.006), "metal", optional=True)


def _coffee_dispenser(b: _Builder) -> None:
    W, H, D = b.size
    base = b.u(0.08, 0.14) * H
    b.box((-0.46 * W, 0.46 * W), (0.04 * D, 0.96 * D), (0, base), "trim")
    b.box((-W / 2, W / 2), (0, D), (base, H))
    r = min(0.2 * D, 0.3 * W)
    b.cylinder([0, 0.78 * D, H], [0, 0.78 * D, H + b.u(0.05, 0.12)], r, "metal", optional=True)
    b.box((-0.3 * W, 0.3 * W), (-0.09, 0.0), (base, base + 0.01), "dark", optional=True)


def _soda_dispenser(b: _Builder) -> None:
    W, H, D = b.size
    recess = b.u(0.2, 0.3) * H
    b.box((-W / 2, W / 2), (0, D), (recess, H))
    b.box((-W / 2, W / 2), (0.45 * D, D), (0, recess))
    b.box((-W / 2, W / 2), (0.0, 0.45 * D), (0, 0.025), "dark")
    b.box((-W / 2, W / 2), (0, 0.05), (H, H + b.u(0.08, 0.15)), "accent", optional=True)


def _cereal_dispenser(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0, 0.08 * H), "trim")
    b.box((-W / 2, W / 2), (0, D), (0.08 * H, 0.58 * H))
    r = 0.49 * D
    b.cylinder([0, D / 2, 0.58 * H], [0, D / 2, 0.97 * H], r, "glass")
    b.cylinder([0, D / 2, 0.97 * H], [0, D / 2, H], r, "trim")


def _toaster(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.015, 0.85 * H))
    b.cylinder([-W / 2, D / 2, 0.85 * H], [W / 2, D / 2, 0.85 * H], D / 2)
    for x in (-0.4 * W, 0.4 * W):
        for y in (0.2 * D, 0.8 * D):
            b.cylinder([x, y, 0], [x, y, 0.015], 0.008, "dark", optional=True)
    crown = 0.85 * H + D / 2
    for y in (0.3 * D, 0.7 * D):
        b.box((-0.35 * W, 0.35 * W), (y - 0.008, y + 0.008), (crown - 0.004, crown + 0.002), "dark")


def _rice_cooker(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.02, H))
    b.box((-0.45 * W, 0.45 * W), (0.05 * D, 0.95 * D), (0, 0.02), "trim")
    for s in (-1.0, 1.0):
        x = s * (W / 2 + 0.015)
        b.cylinder([x, 0.35 * D, 0.75 * H], [x, 0.65 * D, 0.75 * H], 0.01, "trim", optional=True)
    b.cylinder([0.3 * W, 0.85 * D, H], [0.3 * W, 0.85 * D, H + 0.012], 0.012, "trim", optional=True)


def _stove(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0, H))
    r = b.u(0.06, 0.09)
    for x in (-W / 4, W / 4):
        for y in (D / 3, 2 * D / 3):
            if b.cylinder([x, y, H], [x, y, H + 0.012], r, "dark", optional=True):
                b.box((x - r, x + r), (y - 0.006, y + 0.006), (H + 0.012, H + 0.024), "dark")
    b.box((-W / 2, W / 2), (D - 0.03, D), (H, H + 0.08), "trim", optional=True)


def _sink(b: _Builder) -> None:
    W, H, D = b.size
    deck = 0.32 * D + 0.04
    b.box((-W / 2, W / 2), (0, deck), (H - 0.03, H), "metal")
    b.box((-W / 2, W / 2), (0, 0.02), (0, H - 0.03))
    bottom = max(0.01, H - b.u(0.11, 0.16))
    inner = 0.42 * W
    b.box((-inner, inner), (deck, 0.93 * D), (bottom - 0.01, bottom), "metal")
    b.box((-inner, inner), (deck - 0.01, deck), (bottom, H - 0.03), "metal")
    b.box((-W / 2, -inner), (deck, D), (bottom - 0.01, H), "metal")
    b.box((inner, W / 2), (deck, D), (bottom - 0.01, H), "metal")
    b.box((-inner, inner), (0.93 * D, D), (bottom - 0.01, H), "metal")
    drain = (deck + 0.93 * D) / 2
    b.cylinder([0, drain, bottom], [0, drain, bottom + 0.002], 0.03, "dark", optional=True)


def _urinal(b: _Builder) -> None:
    W, H, D = b.size
    top = b.u(0.27, 0.32) * H
    b.box((-W / 2, W / 2), (0, D), (H - top, H), "ceramic")
    b.cylinder([0, 0.55 * D, 0.12 * H], [0, 0.55 * D, H - top], 0.45 * W, "ceramic")
    b.box((-W / 2, W / 2), (0.55 * D, D), (0.05 * H, H - top), "ceramic")
    b.cylinder([0, 0.55 * D, 0.05 * H], [0, 0.55 * D, 0.12 * H], 0.3 * W, "ceramic")
    b.cylinder([0, 0.7 * D, H], [0, 0.7 * D, H + b.u(0.2, 0.35)], 0.012, "metal", optional=True)


def _soap_dispenser(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.01, H))
    b.box((-0.45 * W, 0.45 * W), (0.05 * D, D), (0, 0.01), "trim")


def _lamp(b: _Builder) -> None:
    W, H, D = b.size
    base = b.u(0.36, 0.4) * H
    b.box((-W / 2, W / 2), (0, D), (0, base))
    b.cylinder([0, D / 2, base], [0, D / 2, 0.72 * H], b.u(0.008, 0.014), "metal")
    b.cylinder([0, D / 2, 0.72 * H], [0, D / 2, H], b.u(0.5, 0.65) * max(W, D), "light")


def _power_supply(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.012, H))
    for x in (-0.42 * W, 0.42 * W):
        for y in (0.1 * D, 0.9 * D):
            b.box((x - 0.012, x + 0.012), (y - 0.012, y + 0.012), (0, 0.012), "dark")
    b.box((-0.3 * W, -0.03 * W), (-0.002, 0.0), (0.65 * H, 0.92 * H), "dark", optional=True)
    for k, x in enumerate((0.3 * W, 0.37 * W, 0.44 * W)):
        role = "accent" if k == 0 else "dark"
        b.cylinder([x, 0, 0.8 * H], [x, -0.018, 0.8 * H], 0.006, role, optional=True)
    if b.cylinder(
        [-0.3 * W, 0.2 * D, H + 0.03], [0.3 * W, 0.2 * D, H + 0.03], 0.008, "trim", optional=True
    ):
        for x in (-0.3 * W, 0.3 * W):
            b.cylinder([x, 0.2 * D, H], [x, 0.2 * D, H + 0.03], 0.007, "trim")


def _kettle(b: _Builder) -> None:
    _, H, D = b.size
    r = D / 2
    b.cylinder([0, r, 0], [0, r, 0.025], r, "trim")
    b.cylinder([0, r, 0.025], [0, r, H], r)
    b.cylinder([0.8 * r, r, 0.7 * H], [r + 0.05, r, 0.85 * H], 0.012, optional=True)
    if b.cylinder([0, D + 0.035, 0.3 * H], [0, D + 0.035, 0.85 * H], 0.012, "trim", optional=True):
        for z in (0.35 * H, 0.8 * H):
            b.cylinder([0, D - 0.01, z], [0, D + 0.035, z], 0.01, "trim")


def _microwave(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.01, H))
    for x in (-0.42 * W, 0.42 * W):
        for y in (0.1 * D, 0.9 * D):
            b.cylinder([x, y, 0], [x, y, 0.01], 0.012, "dark")
    b.box((-0.45 * W, 0.12 * W), (-0.002, 0.0), (0.18 * H, 0.82 * H), "dark", optional=True)


def _blender(b: _Builder) -> None:
    W, H, D = b.size
    base = b.u(0.28, 0.34) * H
    b.box((-W / 2, W / 2), (0, D), (0, base))
    r = 0.4 * min(W, D)
    b.cylinder([0, D / 2, base], [0, D / 2, 0.9 * H], r, "glass")
    b.cylinder([0, D / 2, 0.9 * H], [0, D / 2, H], 1.05 * r, "dark")
    b.box(
        (r * 0.9, r * 0.9 + 0.02),
        (D / 2 - 0.01, D / 2 + 0.01),
        (base + 0.3 * (H - base), 0.8 * H),
        "dark",
        optional=True,
    )


def _water_cooler(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0, H))
    b.box((-0.4 * W, 0.4 * W), (-0.06, 0.0), (0.55 * H, 0.57 * H), "dark", optional=True)
    r = 0.42 * min(W, D)
    tall = b.u(0.3, 0.4)
    b.cylinder([0, D / 2, H], [0, D / 2, H + tall], r, "glass", optional=True)


def _fridge(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.03, H))
    b.box((-0.48 * W, 0.48 * W), (0.03, D), (0, 0.03), "dark")
    b.box((-W / 2, W / 2), (-0.001, 0.0), (0.3 * H - 0.002, 0.3 * H + 0.002), "dark", optional=True)


def _cabinet(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.05 * H, H))
    b.box((-W / 2 + 0.01, W / 2 - 0.01), (0.03, D), (0, 0.05 * H), "dark")
    b.box((-W / 2 - 0.01, W / 2 + 0.01), (-0.012, D), (H, H + 0.02), optional=True)
    for z in (0.52 * H, 0.7 * H):
        b.box((-W / 2, W / 2), (-0.001, 0.0), (z - 0.002, z + 0.002), "dark", optional=True)


def _dishwasher(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.04, H))
    b.box((-0.48 * W, 0.48 * W), (0.03, D), (0, 0.04), "dark")


def _washing_machine(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.03, H))
    b.box((-0.48 * W, 0.48 * W), (0.03, D), (0, 0.03), "dark")
    r = b.u(0.075, 0.085)
    centre = [-0.05 * W, 0.0, 0.5 * H]
    if b.cylinder(centre, [-0.05 * W, -0.025, 0.5 * H], r + 0.025, "trim", optional=True):
        b.cylinder([-0.05 * W, -0.025, 0.5 * H], [-0.05 * W, -0.03, 0.5 * H], r, "glass")


def _door(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.005, H))
    for s in (-1.0, 1.0):
        edge = s * W / 2
        b.box(
            (min(edge, edge + s * 0.06), max(edge, edge + s * 0.06)),
            (-0.012, D + 0.02),
            (0, H + 0.06),
            "casing",
        )
    b.box((-W / 2, W / 2), (-0.012, D + 0.02), (H, H + 0.06), "casing")


def _hand_dryer(b: _Builder) -> None:
    W, H, D = b.size
    b.box((-W / 2, W / 2), (0, D), (0.02, 0.8 * H))
    b.cylinder([-W / 2, D / 2, 0.8 * H], [W / 2, D / 2, 0.8 * H], D / 2)
    b.box((-0.3 * W, 0.3 * W), (0.2 * D, 0.7 * D), (0, 0.02), "dark", optional=True)


@dataclass(frozen=True)
class KindScene:
    """How an appliance of a kind is built and where it stands."""

    body: Body
    supports: tuple[SupportType, ...]
    #: The body's colours (one is drawn per object).
    shells: tuple[str, ...]
    #: The counter's top is level with the body's top (a sink set into the counter).
    inset: bool = False
    #: A counter runs over the body's top (an under-counter dishwasher).
    under_counter: bool = False


KIND_SCENES: dict[str, KindScene] = {
    "espresso machine": KindScene(_espresso, ("counter",), ("silver", "black", "red", "white")),
    "coffee dispenser": KindScene(_coffee_dispenser, ("counter",), ("steel", "black", "silver")),
    "soda dispenser": KindScene(_soda_dispenser, ("counter",), ("black", "steel", "red", "white")),
    "cereal dispenser": KindScene(_cereal_dispenser, ("counter",), ("black", "white", "grey")),
    "toaster": KindScene(_toaster, ("counter",), ("chrome", "white", "black", "red", "cream")),
    "rice cooker": KindScene(_rice_cooker, ("counter",), ("white", "cream", "silver", "black")),
    "stove": KindScene(_stove, ("counter",), ("white", "steel", "black")),
    "sink": KindScene(_sink, ("counter",), ("white", "wood", "grey"), inset=True),
    "urinal": KindScene(_urinal, ("wall",), ("ceramic",)),
    "soap dispenser": KindScene(
        _soap_dispenser, ("wall", "counter"), ("white", "grey", "black", "chrome")
    ),
    "lamp": KindScene(_lamp, ("table",), ("black", "white", "wood", "silver")),
    "power supply": KindScene(_power_supply, ("table",), ("grey", "black", "blue")),
    "kettle": KindScene(_kettle, ("counter",), ("white", "steel", "black", "red")),
    "microwave": KindScene(_microwave, ("counter",), ("white", "black", "steel")),
    "blender": KindScene(_blender, ("counter",), ("black", "white", "silver", "red")),
    "water cooler": KindScene(_water_cooler, ("floor",), ("white", "grey", "black")),
    "fridge door": KindScene(_fridge, ("floor",), ("white", "steel", "black")),
    "cabinet": KindScene(_cabinet, ("floor",), ("wood", "oak", "white", "grey")),
    "dishwasher": KindScene(
        _dishwasher, ("floor",), ("white", "steel", "black"), under_counter=True
    ),
    "washing machine": KindScene(_washing_machine, ("floor",), ("white", "grey", "silver")),
    "door": KindScene(_door, ("wall",), ("wood", "oak", "white", "grey")),
    "hand dryer": KindScene(_hand_dryer, ("wall",), ("white", "steel", "black")),
}


def _support(
    b: _Builder, support: SupportType, kind_scene: KindScene, door: bool
) -> None:  # fmt: skip
    """The support and surroundings, in the object frame, into ``b`` (roles: counter, ...)."""
    W, H, D = b.size
    # A small appliance stands in a wider stretch of its surroundings (the view is ~1 m).
    wider, taller = max(0.0, 0.4 - W / 2), max(0.0, 0.3 - H / 2)
    left, right = b.u(0.1, 0.25) + wider, b.u(0.1, 0.25) + wider
    x0, x1 = -W / 2 - left, W / 2 + right
    if support == "counter":
        gap = b.u(0.0, 0.06)
        back = D + gap
        thick = 0.04
        if kind_scene.inset:
            b.box((x0, -W / 2), (0, back), (H - thick, H), "counter")
            b.box((W / 2, x1), (0, back), (H - thick, H), "counter")
            b.box((-W / 2, W / 2), (D, back), (H - thick, H), "counter")
            b.box((-W / 2, W / 2), (0.0, 0.02), (H - 0.9, 0.0), "cabinet")
            b.box((x0, -W / 2), (0.0, 0.02), (H - 0.9, H - thick), "cabinet")
            b.box((W / 2, x1), (0.0, 0.02), (H - 0.9, H - thick), "cabinet")
            top = H
        else:
            front = b.u(0.05, 0.15)
            b.box((x0, x1), (-front, back), (-thick, 0.0), "counter")
            b.box((x0, x1), (-front + 0.02, -front + 0.04), (-0.9, -thick), "cabinet")
            top = 0.0
        high = max(top, H) + b.u(0.12, 0.3) + taller
        b.box((x0, x1), (back, back + 0.02), (top - thick, high), "wall")
    elif support == "floor":
        gap = b.u(0.0, 0.08)
        back = D + gap
        b.box((x0, x1), (-b.u(0.15, 0.35), back), (-0.03, 0.0), "floor")
        tall = H + b.u(0.12, 0.3)
        if kind_scene.under_counter:
            b.box((x0, x1), (-0.015, back), (H + 0.005, H + 0.045), "counter")
            tall = H + 0.045 + b.u(0.12, 0.3)
        b.box((x0, x1), (back, back + 0.02), (0.0, tall), "wall")
        b.box((x0, x1), (back - 0.012, back), (0.0, 0.07), "skirting")
    elif support == "wall":
        if door:
            casing = 0.06
            top = H + b.u(0.2, 0.4)
            b.box((x0 - casing, -W / 2 - casing), (0.0, 0.15), (0.0, top), "wall")
            b.box((W / 2 + casing, x1 + casing), (0.0, 0.15), (0.0, top), "wall")
            b.box((-W / 2 - casing, W / 2 + casing), (0.0, 0.15), (H + casing, top), "wall")
            b.box((x0 - casing, x1 + casing), (-b.u(0.3, 0.6), 0.15), (-0.02, 0.0), "floor")
        else:
            low, high = -b.u(0.2, 0.4) - taller, H + b.u(0.15, 0.3) + taller
            b.box((x0, x1), (D, D + 0.03), (low, high), "wall")
    else:  # table
        front, behind = b.u(0.08, 0.2), b.u(0.08, 0.25)
        b.box((x0, x1), (-front, D + behind), (-0.03, 0.0), "table")
        for x in (x0 + 0.05, x1 - 0.05):
            for y in (-front + 0.05, D + behind - 0.05):
                b.box((x - 0.02, x + 0.02), (y - 0.02, y + 0.02), (-0.72, -0.03), "leg")
        # Against a wall, or a little way in front of one.
        back = D + behind + (b.u(0.0, 0.1) if b.rng.uniform() < 0.6 else b.u(0.3, 0.6))
        high = H + b.u(0.15, 0.3) + taller
        b.box((x0 - 0.3, x1 + 0.3), (back, back + 0.02), (-0.75, high), "wall")
        b.box((x0 - 0.3, x1 + 0.3), (-front - 0.5, back), (-0.75, -0.72), "floor")


@dataclass
class ApplianceScene:
    """An appliance on its support, in the world frame (z up, first sensor at the origin).

    ``body`` and ``surroundings`` are world-frame primitives; ``parts`` each part's
    primitives at rest (world); ``solids`` all of them with owner and material.
    """

    support: SupportType
    body: list[Primitive]
    surroundings: list[Primitive]
    parts: list[list[Primitive]]
    solids: list[Solid]
    patches: list[DropPatch]
    target: F
    centre: F


def swept_bounds(spec: PartSpec) -> tuple[F, F]:
    """Bounds (object frame) of a part at rest, half-way and at its target, plus clearance."""
    lows, highs = [], []
    for fraction in (0.0, 0.5, 1.0):
        q = spec.target * fraction
        if spec.joint == "revolute":
            rot = axis_rotation(spec.axis, q)
            shift = spec.origin - rot @ spec.origin
        else:
            rot, shift = np.eye(3), spec.axis * q
        for prim in spec.prims:
            lo, hi = bounds(prim.moved(rot, shift))
            lows.append(lo)
            highs.append(hi)
    return np.min(lows, axis=0) - _CLEARANCE_M, np.max(highs, axis=0) + _CLEARANCE_M


def build_scene(
    kind: Kind,
    size: tuple[float, float, float],
    specs: list[PartSpec],
    colours: list[str],
    R: F,
    t: F,
    rng: np.random.Generator,
) -> ApplianceScene:
    """The appliance of ``kind`` with its parts ``specs`` (object frame), placed by (R, t)."""
    kind_scene = KIND_SCENES[kind.name]
    keepout = [swept_bounds(spec) for spec in specs]
    body = _Builder(size, rng, keepout)
    kind_scene.body(body)
    support: SupportType = kind_scene.supports[int(rng.integers(len(kind_scene.supports)))]
    around = _Builder(size, rng, keepout)
    _support(around, support, kind_scene, door=kind.name == "door")
    shell = kind_scene.shells
    palette = {"shell": shell[int(rng.integers(len(shell)))]}
    for role, names in _ROLE_COLOURS.items():
        palette[role] = names[int(rng.integers(len(names)))]
    palette["leg"] = palette["table"]

    def world(prim: Primitive) -> Primitive:
        return prim.moved(R, t)

    solids: list[Solid] = []
    body_prims, around_prims = [], []
    for prim, role in body.prims:
        body_prims.append(world(prim))
        solids.append(Solid(body_prims[-1], BODY, material(palette[role])))
    for prim, role in around.prims:
        around_prims.append(world(prim))
        solids.append(Solid(around_prims[-1], SUPPORT, material(palette[role])))
    parts: list[list[Primitive]] = []
    patches: list[DropPatch] = []
    for k, (spec, colour) in enumerate(zip(specs, colours, strict=True)):
        parts.append([world(p) for p in spec.prims])
        part_mat = part_material(spec, colour)
        solids += [Solid(p, k, part_mat) for p in parts[-1]]
        count = int(rng.integers(0, 3)) if spec.glossy else int(rng.integers(0, 2))
        areas = np.array([p.area() for p in parts[-1]])
        for _ in range(count):
            prim = parts[-1][int(rng.choice(len(areas), p=areas / areas.sum()))]
            centre, _ = sample_surface(prim, 1, rng)
            patches.append(DropPatch(centre[0], float(rng.uniform(0.004, 0.015)), k))
    mounts = np.array([spec.mount for spec in specs])
    _, H, D = size
    middle = np.array([0.0, D / 2, H / 2])
    target_local = 0.7 * mounts.mean(axis=0) + 0.3 * middle
    return ApplianceScene(
        support=support,
        body=body_prims,
        surroundings=around_prims,
        parts=parts,
        solids=solids,
        patches=patches,
        target=R @ target_local + t,
        centre=R @ middle + t,
    )


# -- scanning -----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ApplianceScan:
    """The views of a scan, their stitching errors, and the kept points.

    ``points`` (N, 3) world, ``rgb`` (N, 3) uint8 and ``owner`` (N,) (SUPPORT, BODY or
    a part index) of the kept points, in random order: every part point, and the rest
    thinned; ``stitched`` holds every point of every view before thinning.
    """

    frames: list[OrganizedFrame]
    misalignments: list[Misalignment]
    stitched: Stitched
    kept: NDArray[np.int64]

    @property
    def points(self) -> F:
        return self.stitched.xyz[self.kept]

    @property
    def rgb(self) -> NDArray[np.uint8]:
        return self.stitched.rgb[self.kept]

    @property
    def owner(self) -> NDArray[np.int16]:
        return self.stitched.owner[self.kept]


def _views(rng: np.random.Generator, scene: ApplianceScene, count: int) -> list[SensorPose]:
    """The first sensor at the origin; others orbit the appliance, a little higher."""
    poses = [SensorPose.looking_at(np.zeros(3), scene.target)]
    sides = [1.0, -1.0] if rng.uniform() < 0.5 else [-1.0, 1.0]
    for k in range(count - 1):
        angle = sides[k % 2] * rng.uniform(math.radians(15), math.radians(40))
        poses.append(_orbit(scene, angle, rng.uniform(-0.05, 0.35), rng.uniform(0.9, 1.1), rng))
    return poses


def _orbit(
    scene: ApplianceScene, angle: float, lift: float, scale: float, rng: np.random.Generator,
    target: F | None = None,
) -> SensorPose:  # fmt: skip
    """A sensor turned by ``angle`` about the vertical through the appliance's centre."""
    pivot = scene.centre * np.array([1.0, 1.0, 0.0])
    rot = axis_rotation(np.array([0.0, 0.0, 1.0]), angle)
    position = pivot + scale * (rot @ -pivot) + np.array([0.0, 0.0, lift])
    aim = scene.target if target is None else target
    return SensorPose.looking_at(position, aim + rng.normal(scale=0.02, size=3))


def scan_appliance(
    scene: ApplianceScene,
    rng: np.random.Generator,
    colour_rng: np.random.Generator,
    *,
    cell: float,
    budget: int,
    minimum: int,
) -> ApplianceScan:
    """Scan ``scene`` from 1–3 views, stitch, and thin all but the parts.

    The parts keep every point the views gave (as a person segmenting a scan keeps the
    part whole); the body and the surroundings keep one point per ``cell`` voxel (a
    finer one, down to :data:`MIN_CELL_M`, where that leaves fewer than ``minimum``),
    and at most ``budget`` of them (a random subset, where the scanned area is large).
    A part left with fewer than :data:`MIN_PART_POINTS` points gets a view of its own
    (as a person scanning would add one), replacing the last view once there are three;
    a part that no view sees at all (one buried in another part) is scanned once more
    with the other parts left out, so that it has a cloud.
    """
    count = int(rng.choice([1, 2, 3], p=[0.2, 0.4, 0.4]))
    poses = _views(rng, scene, count)
    solids = SolidScene(scene.solids)

    def view(pose: SensorPose, among: SolidScene = solids) -> OrganizedFrame:
        return scan_view(among, pose, rng, colour_rng, patches=scene.patches, foveated=True)

    frames = [view(p) for p in poses]
    errors = [Misalignment(np.eye(3), np.zeros(3), scene.centre)]
    errors += [misalignment(rng, scene.centre) for _ in poses[1:]]
    for attempt in range(3):
        counts = _part_counts(frames, len(scene.parts))
        weakest = int(np.argmin(counts))
        if counts[weakest] >= MIN_PART_POINTS or attempt == 2:
            break
        centre = np.mean([p.centre for p in scene.parts[weakest]], axis=0)
        pose = _orbit(scene, rng.uniform(-0.5, 0.5), rng.uniform(0.3, 0.6), 0.8, rng, centre)
        if len(frames) == 3:
            frames[-1], errors[-1] = view(pose), misalignment(rng, scene.centre)
        else:
            frames.append(view(pose))
            errors.append(misalignment(rng, scene.centre))
    for k in np.flatnonzero(_part_counts(frames, len(scene.parts)) == 0).tolist():
        alone = SolidScene([s for s in scene.solids if s.owner < 0 or s.owner == k])
        centre = np.mean([p.centre for p in scene.parts[k]], axis=0)
        frames.append(view(_orbit(scene, 0.0, 0.3, 0.7, rng, centre), alone))
        errors.append(misalignment(rng, scene.centre))
    stitched = stitch(frames, errors)
    rest = np.flatnonzero(stitched.owner < 0)
    survivors = thin(stitched.xyz[rest], cell, rng)
    if len(survivors) < minimum:
        finer = max(MIN_CELL_M, cell * math.sqrt(len(survivors) / minimum))
        survivors = thin(stitched.xyz[rest], finer, rng)
    kept = np.concatenate([rest[survivors][:budget], np.flatnonzero(stitched.owner >= 0)])
    return ApplianceScan(frames, errors, stitched, kept[rng.permutation(len(kept))])


def _part_counts(frames: list[OrganizedFrame], parts: int) -> NDArray[np.int64]:
    owners = np.concatenate([f.owner[f.owner >= 0] for f in frames])
    return np.bincount(owners, minlength=parts)
