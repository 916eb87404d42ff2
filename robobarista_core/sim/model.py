"""A MuJoCo model of an appliance and the gripper, from the dataset's appliance model.

The appliance's body and support are fixed geoms of the world; each part is a body at
its part frame (``part_poses``), with its primitives as geoms and its joint (a hinge
with its range, a slide with its travel, a press: a slide with a spring that returns
it to rest), damped and with a little static friction so that it stays where it is
left. Gravity is off: the gripper is carried by its mocap body, and appliance parts
are balanced or held by detents. Data without ``primitives`` (a real scan with
kinematics written by hand) get convex pieces of the clouds instead: each part's
cloud cut into a few clusters, the scene's other points into cells, each piece's
convex hull a mesh geom.

The gripper (:mod:`robobarista_core.sim.gripper`) is a free body welded to a mocap
body, which the executor moves; each finger slides on its own joint, driven by a
position actuator with a force limit (the grip). The appliance collides only with
the gripper, never with itself.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robobarista_core import rotations
from robobarista_core.dataset.appliance import (
    ApplianceModel,
    Box,
    Cylinder,
    Joint,
    Primitive,
    Sphere,
    appliance_model,
)
from robobarista_core.dataset.model import ObjectRecord
from robobarista_core.errors import RobobaristaError
from robobarista_core.part_frame import PartFrame
from robobarista_core.sim.config import SimConfig
from robobarista_core.sim.gripper import BOXES, GAP_M, MAX_GAP_M

F = NDArray[np.float64]

#: Collision bits: appliance geoms collide with the gripper's, never with each other.
_APPLIANCE_BITS = {"contype": "1", "conaffinity": "0"}
_GRIPPER_BITS = {"contype": "0", "conaffinity": "1", "rgba": "0.23 0.25 0.31 1"}
#: Colours of the rendered video: the body and support, the parts.
_FIXED_RGBA = "0.72 0.73 0.76 1"
_PART_RGBA = "0.95 0.55 0.15 1"
#: Pieces of a cloud for data without primitives.
_PART_PIECES_MAX = 4
_BODY_CELL_M = 0.08
_BODY_CLEARANCE_M = 0.03
_MIN_PIECE_POINTS = 8


class SimulationError(RobobaristaError):
    """An object cannot be simulated: no kinematics, or a task it has no operation for."""


@dataclass(frozen=True)
class MeshPiece:
    """A convex piece of a cloud: ``vertices`` (V, 3) metres, in its body's frame."""

    vertices: F


Geometry = Primitive | MeshPiece


@dataclass(frozen=True)
class SimAppliance:
    """What the simulator builds: fixed geometry (world), and each part's geometry in its
    part frame, its frame and its joint. ``from_primitives`` is False for the cloud
    fallback."""

    fixed: tuple[Geometry, ...]
    parts: dict[str, tuple[Geometry, ...]]
    part_frames: dict[str, PartFrame]
    joints: dict[str, Joint]
    model: ApplianceModel
    from_primitives: bool


def _numbers(values: Sequence[float] | F) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.asarray(values, dtype=np.float64).reshape(-1))


def _wxyz(quaternion_xyzw: F) -> str:
    x, y, z, w = quaternion_xyzw
    return _numbers([w, x, y, z])


def _z_to(axis: F) -> F:
    """A quaternion (x, y, z, w) turning +z onto the unit ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    cross = np.cross(z, axis)
    sin, cos = float(np.linalg.norm(cross)), float(z @ axis)
    if sin < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0]) if cos < 0 else rotations.IDENTITY.copy()
    return rotations.from_axis_angle(cross / sin, np.arctan2(sin, cos))


def _geom(parent: ET.Element, geometry: Geometry, name: str, assets: ET.Element, rgba: str) -> None:
    attributes = {"name": name, "rgba": rgba, **_APPLIANCE_BITS}
    if isinstance(geometry, Box):
        attributes |= {
            "type": "box",
            "pos": _numbers(geometry.centre),
            "quat": _wxyz(rotations.from_matrix(geometry.axes)),
            "size": _numbers(geometry.half),
        }
    elif isinstance(geometry, Cylinder):
        attributes |= {
            "type": "cylinder",
            "pos": _numbers(geometry.centre),
            "quat": _wxyz(_z_to(geometry.axis)),
            "size": _numbers([geometry.radius, geometry.length / 2]),
        }
    elif isinstance(geometry, Sphere):
        attributes |= {"type": "sphere", "pos": _numbers(geometry.centre)}
        attributes["size"] = _numbers([geometry.radius])
    else:
        ET.SubElement(assets, "mesh", name=name, vertex=_numbers(geometry.vertices))
        attributes |= {"type": "mesh", "mesh": name}
    ET.SubElement(parent, "geom", attributes)


def _joint(parent: ET.Element, part_id: str, joint: Joint, config: SimConfig) -> None:
    attributes = {
        "name": part_id,
        "axis": _numbers(joint.axis),
        "pos": _numbers(joint.origin),
        "range": _numbers([joint.lower, joint.upper]),
        "limited": "true",
        "armature": "0.0005",
    }
    if joint.type == "revolute":
        attributes |= {
            "type": "hinge",
            "damping": f"{config.revolute_damping:.9g}",
            "frictionloss": f"{config.revolute_frictionloss:.9g}",
        }
    else:
        attributes |= {
            "type": "slide",
            "damping": f"{config.slide_damping:.9g}",
            "frictionloss": f"{config.slide_frictionloss:.9g}",
        }
        if joint.type == "press":
            attributes |= {"stiffness": f"{config.press_stiffness:.9g}", "springref": "0"}
    ET.SubElement(parent, "joint", attributes)


def _gripper(world: ET.Element, config: SimConfig) -> None:
    ET.SubElement(world, "body", name="mocap", mocap="true")
    body = ET.SubElement(world, "body", name="gripper")
    ET.SubElement(body, "freejoint", name="gripper")
    ET.SubElement(body, "inertial", pos="0 0 -0.08", mass="0.8", diaginertia="0.002 0.002 0.001")
    friction = f"{config.friction:.9g} 0.005 0.0001"
    for box in BOXES:
        if box.finger:
            continue
        attributes = {"name": box.name, "type": "box", "pos": _numbers(box.centre)}
        attributes |= {"size": _numbers(box.half), "friction": friction, **_GRIPPER_BITS}
        ET.SubElement(body, "geom", attributes)
    for box in BOXES:
        if not box.finger:
            continue
        finger = ET.SubElement(body, "body", name=box.name)
        ET.SubElement(
            finger,
            "joint",
            name=box.name,
            type="slide",
            axis=_numbers([box.finger, 0.0, 0.0]),
            range=_numbers([0.0, MAX_GAP_M / 2]),
            limited="true",
            damping="4",
            armature="0.001",
        )
        attributes = {"name": box.name, "type": "box", "pos": _numbers(box.centre)}
        attributes |= {"size": _numbers(box.half), "friction": friction, "mass": "0.05"}
        ET.SubElement(finger, "geom", {**attributes, "condim": "4", **_GRIPPER_BITS})


def build_mjcf(appliance: SimAppliance, config: SimConfig, name: str = "appliance") -> str:
    """The MJCF (MuJoCo XML) text of an appliance and the gripper."""
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="radian", boundmass="0.005", boundinertia="1e-7")
    ET.SubElement(
        root,
        "option",
        timestep=f"{config.timestep_s:.9g}",
        gravity="0 0 0",
        integrator="implicitfast",
        cone="elliptic",
    )
    ET.SubElement(
        ET.SubElement(root, "default"),
        "geom",
        density=f"{config.part_density:.9g}",
        friction=f"{config.friction:.9g} 0.005 0.0001",
        solref=f"{config.contact_timeconst_s:.9g} 1",
        solimp="0.95 0.99 0.001",
    )
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", offwidth="1280", offheight="960")
    ET.SubElement(visual, "headlight", ambient="0.35 0.35 0.35", diffuse="0.6 0.6 0.6")
    assets = ET.SubElement(root, "asset")
    world = ET.SubElement(root, "worldbody")
    for k, geometry in enumerate(appliance.fixed):
        _geom(world, geometry, f"fixed_{k}", assets, _FIXED_RGBA)
    for part_id, pieces in appliance.parts.items():
        frame = appliance.part_frames[part_id]
        body = ET.SubElement(
            world,
            "body",
            name=part_id,
            pos=_numbers(frame.origin_array),
            quat=_wxyz(frame.quaternion),
        )
        _joint(body, part_id, appliance.joints[part_id], config)
        for k, geometry in enumerate(pieces):
            _geom(body, geometry, f"{part_id}_{k}", assets, _PART_RGBA)
    _gripper(world, config)
    ET.SubElement(
        ET.SubElement(root, "equality"),
        "weld",
        body1="mocap",
        body2="gripper",
        relpose="0 0 0 1 0 0 0",
        solref=f"{config.weld_timeconst_s:.9g} 1",
    )
    actuators = ET.SubElement(root, "actuator")
    force = f"{-config.grip_force_n:.9g} {config.grip_force_n:.9g}"
    for box in BOXES:
        if box.finger:
            ET.SubElement(
                actuators,
                "position",
                name=box.name,
                joint=box.name,
                kp=f"{config.finger_kp:.9g}",
                kv="20",
                ctrlrange=_numbers([0.0, max(GAP_M.values()) / 2]),
                forcerange=force,
                forcelimited="true",
            )
    if not len(assets):
        root.remove(assets)
    return ET.tostring(root, encoding="unicode")


# -- the appliance, from the dataset ----------------------------------------------------
def _convex_pieces(points: F, max_pieces: int) -> list[MeshPiece]:
    """Up to ``max_pieces`` convex pieces of ``points`` (N, 3): k-means clusters (k by
    extent), each kept as its points (MuJoCo takes the hull)."""
    if len(points) < 4:
        raise SimulationError("a part cloud needs at least 4 points to make a convex piece")
    extent = float(np.max(np.ptp(points, axis=0)))
    k = int(np.clip(round(extent / 0.05), 1, max_pieces))
    if k == 1:
        return [MeshPiece(points.copy())]
    from scipy.cluster.vq import kmeans2

    _, labels = kmeans2(points, k, minit="++", seed=0)
    pieces = [points[labels == c] for c in range(k)]
    return [MeshPiece(p) for p in pieces if len(p) >= _MIN_PIECE_POINTS]


def _cell_pieces(points: F, cell: float) -> list[MeshPiece]:
    keys = np.floor(points / cell).astype(np.int64)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    pieces = []
    for c in range(int(inverse.max()) + 1 if len(points) else 0):
        chunk = points[inverse.reshape(-1) == c]
        if len(chunk) >= _MIN_PIECE_POINTS and np.min(np.ptp(chunk, axis=0)) > 1e-4:
            pieces.append(MeshPiece(chunk))
    return pieces


def _kinematics_only(obj: ObjectRecord) -> ApplianceModel:
    """The joints, poses and operations of an object without ``primitives``."""
    info = dict(obj.info)
    info.setdefault("support", "counter")
    info["primitives"] = {"body": [], "support": [], "parts": {p: [] for p in obj.parts}}
    steps = {(m.id, k): s.part_id for m in obj.manuals for k, s in enumerate(m.steps)}
    return appliance_model(info, list(obj.parts), steps, path=f"{obj.id}/info.yaml")


def sim_appliance(obj: ObjectRecord) -> SimAppliance:
    """The simulator's appliance of ``obj``: its primitives, else convex pieces of its clouds.

    Raises :class:`SimulationError` when the object has no kinematics (``joints``,
    ``part_poses`` and ``operations`` in its ``info.yaml``).
    """
    missing = [k for k in ("joints", "part_poses", "operations") if k not in obj.info]
    if missing:
        raise SimulationError(
            f"{obj.id} cannot be simulated: its info.yaml has no {', '.join(missing)} "
            "(the appliance model's kinematics)"
        )
    if "primitives" in obj.info:
        from robobarista_core.dataset.appliance import object_appliance_model

        model = object_appliance_model(obj)
        fixed: tuple[Geometry, ...] = model.body + model.surroundings
        return SimAppliance(fixed, dict(model.parts), model.part_frames, model.joints, model, True)
    model = _kinematics_only(obj)
    parts: dict[str, tuple[Geometry, ...]] = {
        pid: tuple(_convex_pieces(part.points.xyz, _PART_PIECES_MAX))
        for pid, part in obj.parts.items()
    }
    fixed_pieces: list[MeshPiece] = []
    if obj.scene is not None:
        xyz = obj.scene.points.xyz
        rest = np.ones(len(xyz), dtype=bool)
        for indices in obj.scene.part_indices.values():
            rest[indices] = False
        part_points = np.concatenate([obj.scene.part_points(p) for p in obj.scene.part_indices])
        from scipy.spatial import cKDTree

        distance, _ = cKDTree(part_points).query(xyz[rest], k=1)
        fixed_pieces = _cell_pieces(xyz[rest][distance > _BODY_CLEARANCE_M], _BODY_CELL_M)
    return SimAppliance(tuple(fixed_pieces), parts, model.part_frames, model.joints, model, False)
