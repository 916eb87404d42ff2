"""Object kinds, part classes and the ways parts are operated.

Geometry is built in an *object frame*: x to the viewer's right, y into the
object (away from the viewer), z up; the front face is the plane y = 0 and the
top face z = height. A *style* builds one part: its primitives, its joint and
how a gripper takes it. Some classes have several styles (a faucet handle is
lifted on one sink and pushed sideways on another), so that the label alone
does not tell how to operate a part.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from robobarista_core.synth.geometry import Box, Cylinder, F, Primitive, Sphere

JointType = Literal["revolute", "prismatic", "press"]
Grasp = Literal["hold", "push"]
Describe = Literal["rotate", "move", "press"]

X = np.array([1.0, 0.0, 0.0])
Y = np.array([0.0, 1.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])


@dataclass
class PartSpec:
    """One part in the object frame, at rest (joint value 0)."""

    label: str
    nouns: list[str]
    prims: list[Primitive]
    joint: JointType
    axis: F  # unit: rotation axis or direction of travel
    origin: F  # a point on the rotation axis (revolute) or the rest contact (others)
    target: float  # joint value of the forward operation (rad or m, signed)
    contact: F  # where the gripper takes or pushes the part
    approach: F  # unit, direction the gripper moves in to reach the contact
    finger: F  # finger closing axis
    grasp: Grasp
    describe: Describe
    reversible: bool
    glossy: bool = False
    colour: str = "black"
    purpose: str = ""
    reverse_purpose: str = ""
    mount: F = field(default_factory=lambda: np.zeros(3))


Style = Callable[[np.random.Generator, F], PartSpec]

COLOURS: dict[str, tuple[int, int, int]] = {
    "black": (30, 30, 32),
    "white": (225, 225, 220),
    "silver": (175, 178, 182),
    "chrome": (200, 202, 205),
    "red": (190, 30, 35),
    "blue": (35, 70, 180),
    "grey": (110, 110, 112),
    "green": (40, 140, 60),
    "orange": (230, 120, 30),
    "yellow": (225, 200, 40),
}
GLOSSY = {"silver", "chrome", "black"}


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _deg(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.radians(rng.uniform(lo, hi)))


def _sign(rng: np.random.Generator) -> float:
    return float(rng.choice([-1.0, 1.0]))


def _cyl(a: F, b: F, r: float) -> Cylinder:
    axis = b - a
    length = float(np.linalg.norm(axis))
    return Cylinder((a + b) / 2, axis / length, r, length)


def _box(center: F, half: tuple[float, float, float]) -> Box:
    return Box(center, np.eye(3), np.asarray(half))


def _spec(label: str, nouns: list[str], prims: list[Primitive], **kw: object) -> PartSpec:
    return PartSpec(label=label, nouns=nouns, prims=prims, **kw)  # type: ignore[arg-type]


# -- levers -------------------------------------------------------------------------------
def lever_pull_down(rng: np.random.Generator, m: F) -> PartSpec:
    length, r, tilt = _u(rng, 0.06, 0.13), _u(rng, 0.006, 0.011), _deg(rng, 0, 20)
    pivot = m + np.array([0, -0.025, 0])
    tip = pivot + length * np.array([0, -np.cos(tilt), np.sin(tilt)])
    grip = _u(rng, 0.011, 0.02)
    prims: list[Primitive] = [
        _cyl(pivot, tip, r),
        Sphere(tip, grip),
        _box(pivot, (0.015, 0.012, 0.015)),
    ]
    return _spec(
        "lever", ["lever", "handle", "arm"], prims, joint="revolute", axis=X, origin=pivot,
        target=_deg(rng, 40, 70), contact=tip + np.array([0, 0, grip * 0.3]), approach=-Z,
        finger=X, grasp="hold", describe="move", reversible=False,
    )  # fmt: skip


def lever_push_back(rng: np.random.Generator, m: F, label: str = "lever") -> PartSpec:
    length, width = _u(rng, 0.05, 0.10), _u(rng, 0.012, 0.03)
    pivot = m + np.array([0, -0.03, 0])
    prims: list[Primitive] = [
        _box(pivot + np.array([0, 0, -length / 2]), (width, 0.004, length / 2)),
        _cyl(pivot - width * 1.1 * X, pivot + width * 1.1 * X, 0.006),
    ]
    nouns = ["lever", "paddle", "tab"] if label == "lever" else ["tap", "spigot", "paddle"]
    return _spec(
        label, nouns, prims, joint="revolute", axis=X, origin=pivot, target=_deg(rng, 15, 30),
        contact=pivot + np.array([0, -0.005, -0.8 * length]), approach=Y, finger=X,
        grasp="push", describe="move", reversible=False,
    )  # fmt: skip


def lever_slide_down(rng: np.random.Generator, m: F) -> PartSpec:
    half = (_u(rng, 0.012, 0.022), _u(rng, 0.015, 0.025), _u(rng, 0.006, 0.01))
    centre = m + np.array([0, -half[1], 0])
    return _spec(
        "lever", ["lever", "slider", "handle"], [_box(centre, half)], joint="prismatic",
        axis=-Z, origin=centre, target=_u(rng, 0.05, 0.08),
        contact=centre + np.array([0, -0.3 * half[1], half[2]]), approach=-Z, finger=X,
        grasp="push", describe="move", reversible=False,
    )  # fmt: skip


def lever_side_down(rng: np.random.Generator, m: F, label: str = "lever") -> PartSpec:
    side, length, r = _sign(rng), _u(rng, 0.06, 0.1), _u(rng, 0.006, 0.01)
    pivot = m + np.array([0, -0.03, 0])
    tip = pivot + side * length * X
    prims: list[Primitive] = [_cyl(pivot, tip, r), Cylinder(pivot, Y, 0.015, 0.03)]
    grasp: Grasp = "push" if label == "lever" else "hold"
    return _spec(
        label, ["lever", "handle", "flush lever"] if label == "lever" else ["handle", "lever"],
        prims, joint="revolute", axis=side * Y, origin=pivot, target=_deg(rng, 25, 45),
        contact=tip - side * 0.01 * X + np.array([0, 0, r]), approach=-Z,
        finger=Y if grasp == "hold" else X, grasp=grasp, describe="move", reversible=False,
    )  # fmt: skip


def urinal_lever(rng: np.random.Generator, m: F) -> PartSpec:
    return lever_side_down(rng, m, "lever")


def door_lever(rng: np.random.Generator, m: F) -> PartSpec:
    return lever_side_down(rng, m, "handle")


# -- faucet handles --------------------------------------------------------------------------
def _faucet_geometry(rng: np.random.Generator, m: F) -> tuple[list[Primitive], F, F, float]:
    length, r = _u(rng, 0.06, 0.12), _u(rng, 0.006, 0.01)
    base_h = _u(rng, 0.03, 0.05)
    pivot = m + np.array([0, 0, base_h])
    tip = pivot + length * np.array([0, -0.97, 0.24])
    prims: list[Primitive] = [
        Cylinder(m + Z * base_h / 2, Z, _u(rng, 0.015, 0.025), base_h),
        _cyl(pivot, tip, r),
    ]
    return prims, pivot, tip, r


def faucet_lift(rng: np.random.Generator, m: F) -> PartSpec:
    prims, pivot, tip, _ = _faucet_geometry(rng, m)
    return _spec(
        "faucet handle", ["faucet handle", "handle", "lever", "tap handle"], prims,
        joint="revolute", axis=X, origin=pivot, target=-_deg(rng, 20, 35), contact=tip,
        approach=Y, finger=Z, grasp="hold", describe="move", reversible=True, glossy=True,
    )  # fmt: skip


def faucet_sideways(rng: np.random.Generator, m: F) -> PartSpec:
    prims, pivot, tip, r = _faucet_geometry(rng, m)
    s = _sign(rng)
    return _spec(
        "faucet handle", ["faucet handle", "handle", "lever", "tap handle"], prims,
        joint="revolute", axis=Z, origin=pivot, target=s * _deg(rng, 30, 60),
        contact=tip - s * r * X, approach=s * X, finger=Z, grasp="push", describe="move",
        reversible=True, glossy=True,
    )  # fmt: skip


def faucet_cross(rng: np.random.Generator, m: F) -> PartSpec:
    stem, arm = _u(rng, 0.025, 0.04), _u(rng, 0.025, 0.04)
    top = m + stem * Z
    prims: list[Primitive] = [
        Cylinder(m + Z * stem / 2, Z, 0.008, stem),
        _cyl(top - arm * X, top + arm * X, 0.007),
        _cyl(top - arm * Y, top + arm * Y, 0.007),
    ]
    return _spec(
        "faucet handle", ["faucet handle", "handle", "tap", "valve"], prims, joint="revolute",
        axis=Z, origin=m, target=_sign(rng) * _deg(rng, 60, 100), contact=top + 0.007 * Z,
        approach=-Z, finger=X, grasp="hold", describe="rotate", reversible=True, glossy=True,
    )  # fmt: skip


# -- knobs, dials ----------------------------------------------------------------------------
def knob_front(rng: np.random.Generator, m: F, label: str = "knob") -> PartSpec:
    if label == "dial":
        r, depth = _u(rng, 0.025, 0.045), _u(rng, 0.008, 0.016)
    else:
        r, depth = _u(rng, 0.012, 0.028), _u(rng, 0.015, 0.03)
    prims: list[Primitive] = [Cylinder(m - Y * depth / 2, Y, r, depth)]
    if rng.uniform() < 0.6 or label == "dial":
        prims.append(_box(m - Y * (depth + 0.004), (0.8 * r, 0.005, 0.005)))
        front = m - Y * (depth + 0.008)
    else:
        prims.append(Cylinder(m - Y * 0.002, Y, 1.35 * r, 0.004))
        front = m - Y * depth
    nouns = ["knob", "dial", "control knob"] if label == "knob" else ["dial", "timer dial", "knob"]
    return _spec(
        label, nouns, prims, joint="revolute", axis=Y, origin=m,
        target=_sign(rng) * _deg(rng, 45, 100), contact=front, approach=Y, finger=Z,
        grasp="hold", describe="rotate", reversible=True,
    )  # fmt: skip


def dial_front(rng: np.random.Generator, m: F) -> PartSpec:
    return knob_front(rng, m, "dial")


def knob_top(rng: np.random.Generator, m: F) -> PartSpec:
    r, h = _u(rng, 0.01, 0.02), _u(rng, 0.012, 0.025)
    return _spec(
        "knob", ["knob", "switch knob", "dial"], [Cylinder(m + Z * h / 2, Z, r, h)],
        joint="revolute", axis=Z, origin=m, target=_sign(rng) * _deg(rng, 45, 90),
        contact=m + Z * h, approach=-Z, finger=X, grasp="hold", describe="rotate",
        reversible=True,
    )  # fmt: skip


def knob_pull(rng: np.random.Generator, m: F) -> PartSpec:
    r, stem = _u(rng, 0.012, 0.02), _u(rng, 0.015, 0.03)
    centre = m - Y * (stem + r)
    prims: list[Primitive] = [_cyl(m, m - Y * stem, 0.005), Sphere(centre, r)]
    return _spec(
        "knob", ["knob", "drawer knob", "pull"], prims, joint="prismatic", axis=-Y,
        origin=centre, target=_u(rng, 0.08, 0.15), contact=centre, approach=Y, finger=X,
        grasp="hold", describe="move", reversible=True,
    )  # fmt: skip


# -- buttons, pumps, switches -------------------------------------------------------------------
def button_front(rng: np.random.Generator, m: F) -> PartSpec:
    # A button travels at most 80 % of how far it stands out (a finger on a deeper press
    # would hit the face around it).
    depth = _u(rng, 0.005, 0.015)
    if rng.uniform() < 0.6:
        r = _u(rng, 0.009, 0.022)
        prims: list[Primitive] = [Cylinder(m - Y * depth / 2, Y, r, depth)]
    else:
        prims = [_box(m - Y * depth / 2, (_u(rng, 0.01, 0.025), depth / 2, _u(rng, 0.008, 0.02)))]
    return _spec(
        "button", ["button", "push button", "key"], prims, joint="press", axis=Y,
        origin=m - Y * depth, target=min(_u(rng, 0.005, 0.015), 0.8 * depth),
        contact=m - Y * depth, approach=Y,
        finger=X, grasp="push", describe="press", reversible=False,
    )  # fmt: skip


def button_top(rng: np.random.Generator, m: F) -> PartSpec:
    h, r = _u(rng, 0.005, 0.012), _u(rng, 0.01, 0.025)
    return _spec(
        "button", ["button", "push button"], [Cylinder(m + Z * h / 2, Z, r, h)], joint="press",
        axis=-Z, origin=m + Z * h, target=min(_u(rng, 0.006, 0.015), 0.8 * h), contact=m + Z * h,
        approach=-Z, finger=X, grasp="push", describe="press", reversible=False,
    )  # fmt: skip


def pump_top(rng: np.random.Generator, m: F) -> PartSpec:
    stem, head = _u(rng, 0.02, 0.04), (_u(rng, 0.012, 0.02), _u(rng, 0.015, 0.025), 0.008)
    top = m + Z * (stem + 2 * head[2])
    prims: list[Primitive] = [
        Cylinder(m + Z * stem / 2, Z, 0.008, stem),
        _box(m + Z * (stem + head[2]), head),
        _cyl(m + Z * (stem + head[2]) - Y * head[1], m + Z * (stem + 0.01) - Y * 0.05, 0.004),
    ]
    return _spec(
        "pump", ["pump", "pump head", "nozzle"], prims, joint="press", axis=-Z, origin=top,
        target=_u(rng, 0.015, 0.03), contact=top, approach=-Z, finger=X, grasp="push",
        describe="press", reversible=False,
    )  # fmt: skip


def switch_toggle(rng: np.random.Generator, m: F) -> PartSpec:
    length, r = _u(rng, 0.015, 0.03), _u(rng, 0.003, 0.006)
    rest_down = rng.uniform() < 0.5
    tilt = np.radians(25) * (-1 if rest_down else 1)
    tip = m + length * np.array([0, -np.cos(tilt), np.sin(tilt)])
    prims: list[Primitive] = [_box(m - Y * 0.003, (0.012, 0.003, 0.018)), _cyl(m, tip, r)]
    # Flip up from down (rotation about −x) or down from up (about +x).
    target = -np.radians(50) if rest_down else np.radians(50)
    # From below (or above) and in front: a gripper under a toggle on a front face would
    # run into the face, or into the counter below it.
    approach = (Z if rest_down else -Z) + 2 * Y
    approach /= np.linalg.norm(approach)
    return _spec(
        "switch", ["switch", "toggle switch", "toggle"], prims, joint="revolute", axis=X,
        origin=m, target=float(target), contact=tip - approach * r, approach=approach,
        finger=X, grasp="push", describe="move", reversible=True,
    )  # fmt: skip


def switch_slide(rng: np.random.Generator, m: F) -> PartSpec:
    half = (_u(rng, 0.006, 0.012), 0.006, _u(rng, 0.006, 0.01))
    s = _sign(rng)
    centre = m - Y * half[1]
    return _spec(
        "switch", ["switch", "slide switch", "slider"],
        [_box(centre, half), _box(m - Y * 0.001, (half[0] * 3, 0.001, half[2] * 1.5))],
        joint="prismatic", axis=s * X, origin=centre, target=_u(rng, 0.012, 0.025),
        contact=centre - s * half[0] * X, approach=(s * X + Y) / np.sqrt(2), finger=Z,
        grasp="push",
        describe="move", reversible=True,
    )  # fmt: skip


def switch_rocker(rng: np.random.Generator, m: F) -> PartSpec:
    half = (_u(rng, 0.008, 0.015), 0.005, _u(rng, 0.01, 0.018))
    centre = m - Y * half[1]
    contact = centre + np.array([0, -half[1], 0.6 * half[2]])
    return _spec(
        "switch", ["switch", "rocker switch", "power switch"], [_box(centre, half)],
        joint="press", axis=Y, origin=contact, target=_u(rng, 0.004, 0.008), contact=contact,
        approach=Y, finger=X, grasp="push", describe="press", reversible=False,
    )  # fmt: skip


# -- nozzles, spouts, taps -------------------------------------------------------------------
def nozzle_swivel(rng: np.random.Generator, m: F) -> PartSpec:
    arm, drop, r = _u(rng, 0.03, 0.06), _u(rng, 0.07, 0.13), _u(rng, 0.004, 0.008)
    pivot = m - Y * 0.01
    elbow = pivot - Y * arm
    end = elbow + np.array([0, -0.2 * drop, -drop])
    prims: list[Primitive] = [_cyl(pivot, elbow, r * 1.4), _cyl(elbow, end, r)]
    s = _sign(rng)
    return _spec(
        "nozzle", ["nozzle", "steam wand", "steam nozzle", "wand"], prims, joint="revolute",
        axis=Z, origin=pivot, target=s * _deg(rng, 30, 60), contact=elbow + 0.5 * (end - elbow),
        approach=Y, finger=X, grasp="hold", describe="move", reversible=True, glossy=True,
    )  # fmt: skip


def spout_swivel(rng: np.random.Generator, m: F) -> PartSpec:
    h, arm, r = _u(rng, 0.1, 0.18), _u(rng, 0.1, 0.16), _u(rng, 0.01, 0.018)
    top = m + Z * h
    end = top - Y * arm
    prims: list[Primitive] = [_cyl(m, top, r), _cyl(top, end, r * 0.8)]
    s = _sign(rng)
    return _spec(
        "spout", ["spout", "faucet", "tap spout"], prims, joint="revolute", axis=Z, origin=m,
        target=s * _deg(rng, 30, 55), contact=top - Y * 0.7 * arm + Z * r, approach=-Z, finger=X,
        grasp="hold", describe="move", reversible=True, glossy=True,
    )  # fmt: skip


def spout_pull_out(rng: np.random.Generator, m: F) -> PartSpec:
    length, r = _u(rng, 0.05, 0.08), _u(rng, 0.015, 0.024)
    top = m + Z * 0.02
    end = top + np.array([0, -0.4, -0.9]) * length
    direction = np.array([0, -1.0, -0.45])
    return _spec(
        "spout", ["spray head", "spout", "sprayer"], [_cyl(top, end, r)], joint="prismatic",
        axis=direction / np.linalg.norm(direction), origin=(top + end) / 2,
        target=_u(rng, 0.08, 0.12), contact=(top + end) / 2, approach=Y, finger=X,
        grasp="hold", describe="move", reversible=False, glossy=True,
    )  # fmt: skip


def tap_push_back(rng: np.random.Generator, m: F) -> PartSpec:
    return lever_push_back(rng, m, "tap")


def tap_press_down(rng: np.random.Generator, m: F) -> PartSpec:
    half = (_u(rng, 0.01, 0.018), _u(rng, 0.012, 0.02), 0.005)
    centre = m - Y * (half[1] + 0.02)
    prims: list[Primitive] = [_box(centre, half), _cyl(m, centre + Y * half[1], 0.008)]
    return _spec(
        "tap", ["tap", "spigot", "tab"], prims, joint="press", axis=-Z, origin=centre + Z * half[2],
        target=_u(rng, 0.01, 0.02), contact=centre + Z * half[2] - Y * 0.4 * half[1],
        approach=-Z, finger=X, grasp="push", describe="press", reversible=False,
    )  # fmt: skip


# -- handles, lids ------------------------------------------------------------------------------
def _bar_handle(
    rng: np.random.Generator, m: F, along: F
) -> tuple[list[Primitive], F, float, float]:
    length, r, standoff = _u(rng, 0.08, 0.18), _u(rng, 0.007, 0.013), _u(rng, 0.025, 0.04)
    centre = m - Y * standoff
    a, b = centre - along * length / 2, centre + along * length / 2
    prims: list[Primitive] = [
        _cyl(a, b, r),
        _cyl(a + Y * standoff, a, 0.005),
        _cyl(b + Y * standoff, b, 0.005),
    ]
    return prims, centre, r, length


def door_pull(rng: np.random.Generator, m: F, label: str = "handle") -> PartSpec:
    prims, centre, r, _ = _bar_handle(rng, m, Z)
    s, radius = _sign(rng), _u(rng, 0.25, 0.45)
    hinge = np.array([m[0] - s * radius, 0.0, m[2]])
    nouns = ["handle", "door handle", "grip"] if label == "handle" else ["pull handle", "handle"]
    return _spec(
        label, nouns, prims, joint="revolute", axis=Z, origin=hinge,
        target=-s * _deg(rng, 15, 25), contact=centre - Y * r, approach=Y, finger=X,
        grasp="hold", describe="move", reversible=True,
    )  # fmt: skip


def door_pull_handle(rng: np.random.Generator, m: F) -> PartSpec:
    return door_pull(rng, m, "pull handle")


def drawer_pull(rng: np.random.Generator, m: F) -> PartSpec:
    prims, centre, r, _ = _bar_handle(rng, m, X)
    return _spec(
        "pull handle", ["pull handle", "handle", "drawer handle", "bar"], prims,
        joint="prismatic", axis=-Y, origin=centre, target=_u(rng, 0.08, 0.15),
        contact=centre - Y * r, approach=Y, finger=Z, grasp="hold", describe="move",
        reversible=True,
    )  # fmt: skip


def flap_pull_handle(rng: np.random.Generator, m: F) -> PartSpec:
    prims, centre, r, _ = _bar_handle(rng, m, X)
    height = _u(rng, 0.3, 0.5)
    hinge = np.array([m[0], 0.0, m[2] - height])
    return _spec(
        "pull handle", ["pull handle", "handle", "door handle"], prims, joint="revolute",
        axis=X, origin=hinge, target=_deg(rng, 15, 25), contact=centre - Y * r, approach=Y,
        finger=Z, grasp="hold", describe="move", reversible=True,
    )  # fmt: skip


def crank_handle(rng: np.random.Generator, m: F) -> PartSpec:
    arm, grip = _u(rng, 0.04, 0.07), _u(rng, 0.012, 0.018)
    angle = rng.uniform(0, 2 * np.pi)
    radial = np.array([np.cos(angle), 0, np.sin(angle)])
    hub = m - Y * 0.01
    end = hub + arm * radial
    prims: list[Primitive] = [
        Cylinder(hub, Y, 0.018, 0.02),
        _cyl(hub, end, 0.008),
        _cyl(end, end - Y * 0.04, grip * 0.6),
    ]
    return _spec(
        "handle", ["handle", "crank", "turning handle"], prims, joint="revolute", axis=Y,
        origin=m, target=_sign(rng) * _deg(rng, 60, 110), contact=end - Y * 0.03, approach=Y,
        finger=np.cross(Y, radial), grasp="hold", describe="rotate", reversible=False,
    )  # fmt: skip


def lid_handle(rng: np.random.Generator, m: F, label: str = "handle") -> PartSpec:
    depth = _u(rng, 0.12, 0.2)
    if label == "lid":
        half = (_u(rng, 0.07, 0.11), depth / 2, _u(rng, 0.008, 0.015))
        centre = m + np.array([0, depth / 2, half[2]])
        prims: list[Primitive] = [_box(centre, half)]
        contact = m + np.array([0, 0.0, half[2]])
        finger = Z
        approach = Y
        nouns = ["lid", "cover", "top"]
    else:
        prims, bar, r, _ = _bar_handle(rng, m, X)
        contact = bar - Y * r
        finger = Z
        approach = Y
        nouns = ["handle", "lid handle", "grip"]
    hinge = m + Y * depth
    return _spec(
        label, nouns, prims, joint="revolute", axis=X, origin=hinge,
        target=-_deg(rng, 30, 50), contact=contact, approach=approach, finger=finger,
        grasp="hold", describe="move", reversible=True,
    )  # fmt: skip


def lid_lift(rng: np.random.Generator, m: F) -> PartSpec:
    return lid_handle(rng, m, "lid")


# -- object kinds ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Slot:
    """Where a part may sit on an object of a kind, and how it may be built."""

    styles: tuple[Style, ...]
    face: Literal["front", "top"]
    x: tuple[float, float]  # fraction of half width
    z: tuple[float, float]  # fraction of height (front) or depth (top)
    purposes: tuple[str, ...]
    reverse: tuple[str, ...] = ()
    count: int = 1
    colours: tuple[str, ...] = ("black", "silver", "grey", "white")

    @property
    def weight(self) -> float:
        """How often the slot is filled: buttons are common but should not dominate."""
        return 0.5 if self.styles[0] in (button_front, button_top) else 1.0


@dataclass(frozen=True)
class Kind:
    name: str
    names: tuple[str, ...]
    size: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]  # W, H, D
    slots: tuple[Slot, ...]


_RED = ("red", "green", "black", "blue", "orange", "white")


KINDS: tuple[Kind, ...] = (
    Kind("espresso machine", ("espresso machine", "coffee machine", "espresso maker"),
         ((0.25, 0.4), (0.3, 0.45), (0.25, 0.4)), (
        Slot((lever_pull_down,), "front", (-0.2, 0.2), (0.55, 0.7),
             ("brew a shot of espresso", "start the brewing", "pour the espresso")),
        Slot((nozzle_swivel,), "front", (0.55, 0.8), (0.55, 0.7),
             ("move the steam wand over the cup", "get the wand out of the way")),
        Slot((knob_front,), "front", (0.55, 0.8), (0.8, 0.9),
             ("start the steam", "open the steam valve"), ("stop the steam",)),
        Slot((button_front,), "front", (-0.8, -0.5), (0.8, 0.9),
             ("turn the machine on", "start the pump"), (), 1, _RED),
    )),
    Kind("coffee dispenser", ("coffee dispenser", "coffee urn", "coffee maker"),
         ((0.2, 0.35), (0.35, 0.55), (0.2, 0.35)), (
        Slot((lever_push_back, tap_press_down), "front", (-0.2, 0.2), (0.3, 0.45),
             ("dispense coffee", "fill your cup with coffee", "pour coffee")),
        Slot((button_top,), "top", (-0.3, 0.3), (0.3, 0.5),
             ("pump out coffee", "dispense hot coffee"), (), 1, _RED),
        Slot((switch_toggle, switch_rocker), "front", (0.5, 0.8), (0.7, 0.85),
             ("turn on the warmer", "switch the dispenser on"), ("turn off the warmer",)),
        Slot((button_front,), "front", (-0.8, -0.5), (0.7, 0.85),
             ("start brewing a new pot",), (), 1, _RED),
    )),
    Kind("soda dispenser", ("soda dispenser", "soda fountain", "drink dispenser"),
         ((0.3, 0.6), (0.4, 0.6), (0.3, 0.5)), (
        Slot((lever_push_back,), "front", (-0.7, -0.3), (0.35, 0.5),
             ("fill the cup with soda", "dispense cola", "pour lemonade"), (), 2),
        Slot((button_front,), "front", (0.3, 0.7), (0.55, 0.7),
             ("get some ice", "dispense ice", "pour soda water"), (), 2, _RED),
    )),
    Kind("cereal dispenser", ("cereal dispenser", "cereal machine", "dry food dispenser"),
         ((0.15, 0.3), (0.4, 0.6), (0.15, 0.3)), (
        Slot((crank_handle,), "front", (-0.15, 0.15), (0.3, 0.45),
             ("dispense cereal", "get a bowl of cereal", "pour out cereal"), (), 2),
        Slot((knob_front,), "front", (-0.15, 0.15), (0.7, 0.8),
             ("release the cereal", "dispense a portion")),
    )),
    Kind("toaster", ("toaster", "bread toaster", "slot toaster"),
         ((0.25, 0.35), (0.18, 0.24), (0.15, 0.2)), (
        Slot((lever_slide_down,), "front", (0.5, 0.8), (0.7, 0.85),
             ("start toasting", "toast the bread", "drop the bread in")),
        Slot((dial_front, knob_front), "front", (0.5, 0.8), (0.3, 0.45),
             ("set the browning level", "make the toast darker"), ("make the toast lighter",)),
        Slot((button_front,), "front", (-0.8, -0.5), (0.3, 0.45),
             ("cancel toasting", "pop the bread out early", "defrost the bread"), (), 2, _RED),
    )),
    Kind("rice cooker", ("rice cooker", "rice steamer", "cooker"),
         ((0.25, 0.35), (0.2, 0.3), (0.25, 0.35)), (
        Slot((lid_lift, lid_handle), "top", (-0.1, 0.1), (0.1, 0.2),
             ("open the lid", "check on the rice"), ("close the lid",)),
        Slot((button_front, switch_toggle), "front", (-0.2, 0.2), (0.3, 0.45),
             ("start cooking the rice", "switch to cooking mode"), ("switch to keep warm",)),
        Slot((button_top,), "top", (0.5, 0.7), (0.1, 0.25),
             ("release the lid", "unlatch the lid"), (), 1, _RED),
        Slot((dial_front,), "front", (0.5, 0.8), (0.3, 0.45),
             ("set the cooking timer",), ("reset the timer",)),
    )),
    Kind("stove", ("stove", "cooktop", "range", "gas stove"),
         ((0.5, 0.8), (0.1, 0.15), (0.5, 0.6)), (
        Slot((knob_front,), "front", (-0.8, 0.8), (0.4, 0.6),
             ("turn on the burner", "light the burner", "heat the pan"),
             ("turn off the burner", "switch the burner off"), 4),
        Slot((button_front,), "front", (-0.95, -0.9), (0.4, 0.6),
             ("ignite the gas", "make a spark"), (), 1, _RED),
    )),
    Kind("sink", ("sink", "kitchen sink", "bathroom sink", "washbasin"),
         ((0.4, 0.7), (0.15, 0.2), (0.4, 0.5)), (
        Slot((faucet_lift, faucet_sideways, faucet_cross), "top", (0.4, 0.6), (0.15, 0.3),
             ("turn on the water", "get some water", "wash your hands"),
             ("turn off the water", "stop the water")),
        Slot((spout_swivel, spout_pull_out), "top", (-0.15, 0.15), (0.15, 0.3),
             ("move the water over the other basin", "aim the water", "rinse the sink")),
        Slot((faucet_cross,), "top", (-0.6, -0.4), (0.15, 0.3),
             ("get hot water", "run the hot water"), ("turn off the hot water",)),
        Slot((knob_pull,), "front", (-0.3, 0.3), (0.3, 0.6),
             ("open the cabinet under the sink",), ("close the cabinet",)),
    )),
    Kind("urinal", ("urinal", "toilet", "restroom urinal"),
         ((0.3, 0.4), (0.5, 0.7), (0.3, 0.4)), (
        Slot((urinal_lever,), "front", (-0.2, 0.2), (0.8, 0.9),
             ("flush the urinal", "flush it", "rinse the bowl")),
        Slot((button_front, button_top), "front", (0.4, 0.6), (0.85, 0.95),
             ("flush", "start the flush"), (), 1, ("silver", "chrome", "white")),
    )),
    Kind("soap dispenser", ("soap dispenser", "hand soap dispenser", "soap pump"),
         ((0.08, 0.15), (0.15, 0.25), (0.08, 0.12)), (
        Slot((pump_top,), "top", (-0.1, 0.1), (0.4, 0.6),
             ("get some soap", "dispense soap", "squirt soap onto your hand")),
        Slot((lever_push_back,), "front", (-0.1, 0.1), (0.3, 0.4),
             ("dispense hand soap", "get foam")),
        Slot((button_front,), "front", (-0.1, 0.1), (0.6, 0.7),
             ("dispense soap",), (), 1, ("white", "grey", "blue")),
    )),
    Kind("lamp", ("lamp", "desk lamp", "table lamp", "reading lamp"),
         ((0.12, 0.2), (0.3, 0.5), (0.12, 0.2)), (
        Slot((knob_top, switch_toggle), "top", (-0.3, 0.3), (0.3, 0.6),
             ("turn on the light", "switch the lamp on"), ("turn off the light",)),
        Slot((button_top, switch_rocker), "front", (-0.3, 0.3), (0.1, 0.2),
             ("turn the lamp on", "light the room"), ()),
        Slot((knob_front, switch_slide), "front", (-0.3, 0.3), (0.25, 0.35),
             ("dim the light", "make the light brighter"), ("make it dimmer",)),
    )),
    Kind("power supply", ("power supply", "bench power supply", "DC power supply"),
         ((0.2, 0.3), (0.12, 0.18), (0.25, 0.3)), (
        Slot((switch_rocker, switch_toggle), "front", (-0.9, -0.7), (0.3, 0.6),
             ("turn the power supply on", "power it on"), ("turn it off",)),
        Slot((knob_front,), "front", (0.1, 0.4), (0.5, 0.7),
             ("increase the voltage", "set the output voltage"), ("decrease the voltage",), 2),
        Slot((button_front,), "front", (0.6, 0.9), (0.2, 0.35),
             ("enable the output", "switch the output on"), (), 1, _RED),
    )),
    Kind("kettle", ("kettle", "electric kettle", "water kettle"),
         ((0.15, 0.22), (0.2, 0.28), (0.15, 0.22)), (
        Slot((switch_toggle,), "front", (-0.2, 0.2), (0.05, 0.15),
             ("boil the water", "turn the kettle on"), ("turn the kettle off",)),
        Slot((button_top,), "top", (-0.2, 0.2), (0.6, 0.8),
             ("open the lid", "pop the lid open"), (), 1, _RED),
        Slot((lid_handle,), "top", (-0.1, 0.1), (0.2, 0.3),
             ("add water",), ("close the lid",)),
    )),
    Kind("microwave", ("microwave", "microwave oven", "oven"),
         ((0.45, 0.55), (0.28, 0.35), (0.35, 0.45)), (
        Slot((door_pull,), "front", (0.3, 0.45), (0.4, 0.6),
             ("open the door", "put your food in"), ("close the door",)),
        Slot((dial_front,), "front", (0.7, 0.85), (0.6, 0.75),
             ("set the timer", "heat the food for two minutes"), ("reset the timer",)),
        Slot((button_front,), "front", (0.7, 0.85), (0.2, 0.35),
             ("start the microwave", "open the door", "stop the microwave"), (), 2, _RED),
        Slot((knob_front,), "front", (0.7, 0.85), (0.4, 0.5),
             ("set the power level",), ("reduce the power",)),
    )),
    Kind("blender", ("blender", "food processor", "smoothie blender"),
         ((0.15, 0.22), (0.3, 0.45), (0.15, 0.22)), (
        Slot((button_front,), "front", (-0.6, 0.6), (0.1, 0.18),
             ("start blending", "pulse the blender", "crush the ice"), (), 2, _RED),
        Slot((dial_front,), "front", (-0.1, 0.1), (0.2, 0.25),
             ("set the speed", "blend faster"), ("slow the blender down",)),
        Slot((switch_toggle, switch_slide), "front", (0.5, 0.7), (0.05, 0.1),
             ("turn the blender on",), ("turn the blender off",)),
    )),
    Kind("water cooler", ("water cooler", "water dispenser", "drinking fountain"),
         ((0.28, 0.35), (0.9, 1.1), (0.3, 0.35)), (
        Slot((tap_push_back, tap_press_down), "front", (-0.5, -0.3), (0.7, 0.8),
             ("dispense hot water", "get hot water for tea")),
        Slot((tap_push_back, tap_press_down), "front", (0.3, 0.5), (0.7, 0.8),
             ("dispense cold water", "fill your glass with cold water")),
        Slot((button_front,), "front", (-0.1, 0.1), (0.85, 0.9),
             ("unlock the hot water tap", "switch on the heater"), (), 1, _RED),
    )),
    Kind("fridge door", ("fridge", "refrigerator", "fridge door"),
         ((0.55, 0.7), (0.8, 1.0), (0.6, 0.7)), (
        Slot((door_pull, door_pull_handle), "front", (0.75, 0.9), (0.45, 0.65),
             ("open the fridge", "get the milk out"), ("close the fridge",)),
        Slot((drawer_pull, flap_pull_handle), "front", (-0.3, 0.3), (0.1, 0.2),
             ("open the freezer drawer", "get some ice cream"), ("close the drawer",)),
        Slot((lever_push_back,), "front", (-0.6, -0.4), (0.7, 0.8),
             ("dispense ice", "get crushed ice")),
        Slot((button_front,), "front", (-0.6, -0.4), (0.85, 0.9),
             ("dispense chilled water", "switch to crushed ice"), (), 1, _RED),
    )),
    Kind("cabinet", ("cabinet", "cupboard", "dresser", "chest of drawers"),
         ((0.5, 0.8), (0.6, 0.9), (0.4, 0.5)), (
        Slot((drawer_pull, knob_pull), "front", (-0.5, 0.5), (0.75, 0.85),
             ("open the top drawer", "get a spoon"), ("close the drawer",), 2),
        Slot((door_pull_handle, flap_pull_handle), "front", (-0.5, 0.5), (0.3, 0.5),
             ("open the door", "get a plate"), ("shut the door",)),
        Slot((knob_pull,), "front", (-0.5, 0.5), (0.55, 0.65),
             ("open the middle drawer",), ("close the middle drawer",)),
    )),
    Kind("dishwasher", ("dishwasher", "dish washer"),
         ((0.55, 0.6), (0.8, 0.85), (0.55, 0.6)), (
        Slot((flap_pull_handle,), "front", (-0.2, 0.2), (0.85, 0.9),
             ("open the dishwasher", "load the dishes"), ("close the dishwasher",)),
        Slot((button_front,), "front", (0.5, 0.9), (0.93, 0.97),
             ("start the wash", "pick the eco program"), (), 2, _RED),
        Slot((dial_front,), "front", (-0.8, -0.6), (0.93, 0.97),
             ("choose the program",), ("reset the program",)),
    )),
    Kind("washing machine", ("washing machine", "washer", "laundry machine"),
         ((0.55, 0.6), (0.8, 0.9), (0.55, 0.6)), (
        Slot((dial_front,), "front", (-0.7, -0.4), (0.85, 0.92),
             ("choose the wash cycle", "set the temperature"), ("reset it",)),
        Slot((button_front,), "front", (0.4, 0.8), (0.85, 0.92),
             ("start the wash", "pause the cycle"), (), 2, _RED),
        Slot((door_pull,), "front", (0.4, 0.6), (0.45, 0.55),
             ("open the door", "take out the laundry"), ("close the door",)),
    )),
    Kind("door", ("door", "office door", "room door"),
         ((0.8, 0.9), (1.9, 2.0), (0.04, 0.05)), (
        Slot((door_lever,), "front", (0.75, 0.85), (0.45, 0.5),
             ("open the door", "unlatch the door")),
        Slot((knob_top, button_front), "front", (0.75, 0.85), (0.53, 0.56),
             ("lock the door", "unlock the door")),
    )),
    Kind("hand dryer", ("hand dryer", "air dryer", "dryer"),
         ((0.25, 0.3), (0.25, 0.3), (0.15, 0.2)), (
        Slot((button_front,), "front", (-0.2, 0.2), (0.2, 0.35),
             ("dry your hands", "start the dryer"), (), 1, ("silver", "chrome", "black")),
        Slot((nozzle_swivel,), "front", (-0.2, 0.2), (0.05, 0.1),
             ("point the air at your face", "turn the nozzle")),
    )),
)  # fmt: skip
