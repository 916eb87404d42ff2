"""The appliance model: an object's geometry and kinematics, as optional ``info.yaml`` keys.

The synthetic generator writes these keys; a simulator (or anyone who wants to know
what an appliance is made of and how its parts move) reads them back with
:func:`appliance_model`. All lengths are metres, angles radians::

    support: counter              what the appliance stands on or hangs from:
                                  counter, floor, wall or table
    primitives:
      body: [PRIMITIVE, ...]      the appliance's body, world frame (z up)
      support: [PRIMITIVE, ...]   the support and its surroundings, world frame
      parts:                      each part at rest (joint value 0), in its part frame
        part_1: [PRIMITIVE, ...]
    part_poses:                   each part's frame in the world (the scene's frame):
      part_1: {origin: [x, y, z], rotation: [[r11, r12, r13], [r21, ...], [r31, ...]]}
                                  world = rotation · part + origin (columns of rotation:
                                  the part frame's x, y, z axes in the world)
    joints:                       each part's joint, in its part frame
      part_1: {type: revolute, axis: [ax, ay, az], origin: [ox, oy, oz], range: [lo, hi]}
      part_2: {type: prismatic, axis: [...], origin: [...], travel: t}   (also ``press``)
    operations:                   what each instruction asks of its part's joint
      part_1:
      - {manual: manual_001, step: 0, from: 0.0, to: 0.87}

A PRIMITIVE is one of::

    {type: box, centre: [x, y, z], axes: [u, v, w], half: [hu, hv, hw]}
    {type: cylinder, centre: [x, y, z], axis: [ax, ay, az], radius: r, length: l}
    {type: sphere, centre: [x, y, z], radius: r}

A box's ``axes`` are its three unit axes (each ``[x, y, z]``); its points are
``centre + a·u + b·v + c·w`` with ``|a| <= hu, |b| <= hv, |c| <= hw``. A cylinder's
``axis`` is a unit vector through ``centre``; it spans ``length / 2`` either side.

A joint value ``q`` moves a part from rest: a revolute part turns by ``q`` about
``axis`` through ``origin`` (right-handed); a prismatic or press part slides by
``q`` along ``axis``. ``range`` bounds a revolute joint; a prismatic or press joint
moves in ``[0, travel]`` (a press springs back to 0). An operation asks the joint to
go ``from`` → ``to``: a simulator starts the part at ``from`` and counts how far
towards ``to`` it ends. The joint's type, axis and origin are not repeated in
``operations``: :meth:`ApplianceModel.operation` joins them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robobarista_core.dataset.model import ObjectRecord
from robobarista_core.errors import DatasetFormatError, RobobaristaError
from robobarista_core.part_frame import PartFrame

F = NDArray[np.float64]

JointType = Literal["revolute", "prismatic", "press"]
SupportType = Literal["counter", "floor", "wall", "table"]
JOINT_TYPES: tuple[str, ...] = get_args(JointType)
SUPPORT_TYPES: tuple[str, ...] = get_args(SupportType)

#: Keys of ``info.yaml`` that this module reads and writes.
APPLIANCE_KEYS = ("support", "primitives", "part_poses", "joints", "operations")
#: Decimals of the numbers written to ``info.yaml`` (1 µm, 1 µrad).
DECIMALS = 6
_UNIT_TOLERANCE = 1e-4


def round_decimal(values: ArrayLike, decimals: int) -> F:
    """Round through the decimal text, so that writing and reading gives the same floats."""
    text = np.char.mod(f"%.{decimals}f", np.asarray(values, dtype=np.float64))
    return np.asarray(text.astype(np.float64)) + 0.0


def plain(values: ArrayLike, decimals: int = DECIMALS) -> list[float]:
    """A flat list of Python floats rounded to ``decimals``, for YAML."""
    flat = np.asarray(values, dtype=np.float64).reshape(-1)
    return [float(v) for v in round_decimal(flat, decimals)]


# -- primitives -----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Box:
    """``centre`` (3,); ``axes`` (3, 3) whose columns are the box's unit axes; ``half`` (3,)."""

    centre: F
    axes: F
    half: F

    def area(self) -> float:
        hx, hy, hz = self.half
        return float(8 * (hx * hy + hy * hz + hx * hz))

    def moved(self, rotation: F, translation: F) -> Box:
        return Box(rotation @ self.centre + translation, rotation @ self.axes, self.half)


@dataclass(frozen=True, eq=False)
class Cylinder:
    """``centre`` (3,), unit ``axis`` (3,), ``radius`` and ``length`` (m), capped."""

    centre: F
    axis: F
    radius: float
    length: float

    def area(self) -> float:
        return float(2 * np.pi * self.radius * self.length + 2 * np.pi * self.radius**2)

    def moved(self, rotation: F, translation: F) -> Cylinder:
        return Cylinder(
            rotation @ self.centre + translation, rotation @ self.axis, self.radius, self.length
        )


@dataclass(frozen=True, eq=False)
class Sphere:
    centre: F
    radius: float

    def area(self) -> float:
        return float(4 * np.pi * self.radius**2)

    def moved(self, rotation: F, translation: F) -> Sphere:
        return Sphere(rotation @ self.centre + translation, self.radius)


Primitive = Box | Cylinder | Sphere


def primitive_info(primitive: Primitive) -> dict[str, Any]:
    """The ``info.yaml`` mapping of a primitive (numbers rounded to :data:`DECIMALS`)."""
    if isinstance(primitive, Box):
        return {
            "type": "box",
            "centre": plain(primitive.centre),
            "axes": [plain(primitive.axes[:, k]) for k in range(3)],
            "half": plain(primitive.half),
        }
    if isinstance(primitive, Cylinder):
        return {
            "type": "cylinder",
            "centre": plain(primitive.centre),
            "axis": plain(primitive.axis),
            "radius": plain([primitive.radius])[0],
            "length": plain([primitive.length])[0],
        }
    return {
        "type": "sphere",
        "centre": plain(primitive.centre),
        "radius": plain([primitive.radius])[0],
    }


# -- kinematics ------------------------------------------------------------------------
@dataclass(frozen=True)
class Joint:
    """A part's joint in its part frame: ``axis`` (3,) unit, ``origin`` (3,) m.

    ``lower``/``upper`` bound the joint value: radians for a revolute joint (its
    ``range``), metres for a prismatic or press joint (``0`` and its ``travel``).
    """

    type: JointType
    axis: tuple[float, float, float]
    origin: tuple[float, float, float]
    lower: float
    upper: float

    def info(self) -> dict[str, Any]:
        entry: dict[str, Any] = {"type": self.type, "axis": plain(self.axis)}
        entry["origin"] = plain(self.origin)
        if self.type == "revolute":
            entry["range"] = plain([self.lower, self.upper])
        else:
            entry["travel"] = plain([self.upper])[0]
        return entry


@dataclass(frozen=True)
class PartOperation:
    """What one instruction (``manual_id``, 0-based ``step``) asks of a part's joint."""

    part_id: str
    manual_id: str
    step: int
    q_from: float
    q_to: float
    joint: Joint

    @property
    def direction(self) -> float:
        """+1 when the joint value increases, −1 when it decreases."""
        return 1.0 if self.q_to > self.q_from else -1.0

    def info(self) -> dict[str, Any]:
        return {
            "manual": self.manual_id,
            "step": self.step,
            "from": plain([self.q_from])[0],
            "to": plain([self.q_to])[0],
        }


@dataclass(frozen=True)
class ApplianceModel:
    """An object's geometry and kinematics (see the module docstring for the keys)."""

    support: SupportType
    body: tuple[Primitive, ...]
    surroundings: tuple[Primitive, ...]
    parts: dict[str, tuple[Primitive, ...]]
    part_frames: dict[str, PartFrame]
    joints: dict[str, Joint]
    operations: tuple[PartOperation, ...]

    def operation(self, manual_id: str, step: int) -> PartOperation:
        for op in self.operations:
            if op.manual_id == manual_id and op.step == step:
                return op
        raise KeyError(f"no operation for step {step} of {manual_id}")

    def info(self) -> dict[str, Any]:
        """The ``info.yaml`` keys of this model, in the documented order."""
        by_part: dict[str, list[dict[str, Any]]] = {}
        for op in self.operations:
            by_part.setdefault(op.part_id, []).append(op.info())
        return {
            "support": self.support,
            "primitives": {
                "body": [primitive_info(p) for p in self.body],
                "support": [primitive_info(p) for p in self.surroundings],
                "parts": {pid: [primitive_info(p) for p in ps] for pid, ps in self.parts.items()},
            },
            "part_poses": {pid: part_pose_info(f) for pid, f in self.part_frames.items()},
            "joints": {pid: j.info() for pid, j in self.joints.items()},
            "operations": by_part,
        }


def part_pose_info(frame: PartFrame) -> dict[str, Any]:
    """``{origin, rotation}`` of a part frame, rounded to :data:`DECIMALS`."""
    return {"origin": plain(frame.origin_array), "rotation": [plain(r) for r in frame.matrix]}


# -- reading ---------------------------------------------------------------------------
class _Reader:
    """Parses the keys of one ``info.yaml``; errors name the file and the node's line."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, node: object, message: str, key: object = None) -> DatasetFormatError:
        """An error at ``node`` (a mapping or list read with lines), or at its ``key``."""
        lines = getattr(node, "key_lines", None)
        line = lines.get(key) if key is not None and lines else None
        return DatasetFormatError(self.path, message, line=line or getattr(node, "line", None))

    def mapping(self, node: object, where: str, keys: Sequence[str] = ()) -> Mapping[str, Any]:
        if not isinstance(node, Mapping):
            raise self.fail(node, f"{where} must be a mapping")
        missing = [k for k in keys if k not in node]
        if missing:
            raise self.fail(node, f"{where} needs {', '.join(missing)}")
        return node

    def number(self, value: object, where: str, parent: object) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(parent, f"{where} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise self.fail(parent, f"{where} must be finite, got {value!r}")
        return float(value)

    def vector(self, value: object, where: str, parent: object, *, unit: bool = False) -> F:
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(parent, f"{where} must be a list of 3 numbers")
        out = np.array([self.number(v, where, parent) for v in value])
        if unit and abs(float(np.linalg.norm(out)) - 1.0) > _UNIT_TOLERANCE:
            raise self.fail(
                parent, f"{where} must be a unit vector, has length {np.linalg.norm(out):.6g}"
            )
        return out

    def positive(self, value: object, where: str, parent: object) -> float:
        number = self.number(value, where, parent)
        if number <= 0:
            raise self.fail(parent, f"{where} must be > 0, got {number}")
        return number

    def primitive(self, node: object, where: str) -> Primitive:
        entry = self.mapping(node, where, ("type", "centre"))
        kind = entry["type"]
        centre = self.vector(entry["centre"], f"{where}.centre", entry)
        if kind == "box":
            self.mapping(entry, where, ("axes", "half"))
            axes = entry["axes"]
            if not isinstance(axes, list) or len(axes) != 3:
                raise self.fail(entry, f"{where}.axes must be three unit vectors")
            matrix = np.column_stack(
                [self.vector(a, f"{where}.axes", entry, unit=True) for a in axes]
            )
            if not np.allclose(matrix.T @ matrix, np.eye(3), atol=_UNIT_TOLERANCE):
                raise self.fail(entry, f"{where}.axes must be orthogonal")
            half = self.vector(entry["half"], f"{where}.half", entry)
            if np.any(half <= 0):
                raise self.fail(entry, f"{where}.half must be > 0")
            return Box(centre, matrix, half)
        if kind == "cylinder":
            self.mapping(entry, where, ("axis", "radius", "length"))
            return Cylinder(
                centre,
                self.vector(entry["axis"], f"{where}.axis", entry, unit=True),
                self.positive(entry["radius"], f"{where}.radius", entry),
                self.positive(entry["length"], f"{where}.length", entry),
            )
        if kind == "sphere":
            self.mapping(entry, where, ("radius",))
            return Sphere(centre, self.positive(entry["radius"], f"{where}.radius", entry))
        raise self.fail(entry, f"{where}.type must be box, cylinder or sphere, got {kind!r}")

    def primitives(self, node: object, where: str) -> tuple[Primitive, ...]:
        if not isinstance(node, list):
            raise self.fail(node, f"{where} must be a list of primitives")
        return tuple(self.primitive(p, f"{where}[{k}]") for k, p in enumerate(node))

    def per_part(
        self, info: Mapping[str, Any], key: str, parts: Sequence[str]
    ) -> Mapping[str, Any]:
        node = info.get(key)
        if not isinstance(node, Mapping):
            raise self.fail(info, f"{key} must be a mapping of parts", key)
        unknown = [p for p in node if p not in parts]
        if unknown:
            raise self.fail(node, f"{key} names unknown part {unknown[0]!r}")
        missing = [p for p in parts if p not in node]
        if missing:
            raise self.fail(node, f"{key} has no entry for {missing[0]}")
        return node

    def part_frame(self, node: object, where: str) -> PartFrame:
        entry = self.mapping(node, where, ("origin", "rotation"))
        origin = self.vector(entry["origin"], f"{where}.origin", entry)
        rows = entry["rotation"]
        if not isinstance(rows, list) or len(rows) != 3:
            raise self.fail(entry, f"{where}.rotation must be 3 rows of 3 numbers")
        matrix = np.array([self.vector(r, f"{where}.rotation", entry) for r in rows])
        try:
            return PartFrame.make(origin, matrix)
        except RobobaristaError as error:
            raise self.fail(entry, f"{where}.rotation: {error}") from None

    def joint(self, node: object, where: str) -> Joint:
        entry = self.mapping(node, where, ("type", "axis", "origin"))
        kind = entry["type"]
        if kind not in JOINT_TYPES:
            raise self.fail(entry, f"{where}.type must be one of {', '.join(JOINT_TYPES)}")
        axis = self.vector(entry["axis"], f"{where}.axis", entry, unit=True)
        origin = self.vector(entry["origin"], f"{where}.origin", entry)
        if kind == "revolute":
            self.mapping(entry, where, ("range",))
            bounds = entry["range"]
            if not isinstance(bounds, list) or len(bounds) != 2:
                raise self.fail(entry, f"{where}.range must be [lower, upper]")
            lower, upper = (self.number(b, f"{where}.range", entry) for b in bounds)
            if lower > upper:
                raise self.fail(entry, f"{where}.range must have lower <= upper")
        else:
            self.mapping(entry, where, ("travel",))
            lower, upper = 0.0, self.positive(entry["travel"], f"{where}.travel", entry)
        return Joint(kind, _triple(axis), _triple(origin), lower, upper)


def _triple(values: F) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))


def has_appliance_model(info: Mapping[str, Any]) -> bool:
    """Whether ``info`` carries the appliance model (its ``primitives`` or ``operations``)."""
    return "primitives" in info or "operations" in info


def appliance_model(
    info: Mapping[str, Any],
    parts: Sequence[str],
    steps: Mapping[tuple[str, int], str],
    *,
    path: Path | str = "info.yaml",
) -> ApplianceModel:
    """Parse and check the appliance keys of ``info``.

    ``parts`` are the object's part ids; ``steps`` maps each (manual, step) to the part
    it operates. Raises :class:`DatasetFormatError` naming ``path`` and, when ``info``
    was read from a file, the line of the bad entry.
    """
    reader = _Reader(Path(path))
    support = info.get("support")
    if support not in SUPPORT_TYPES:
        raise reader.fail(
            info, f"support must be one of {', '.join(SUPPORT_TYPES)}, got {support!r}", "support"
        )
    if not isinstance(info.get("primitives"), Mapping):
        raise reader.fail(info, "primitives must be a mapping", "primitives")
    prims = reader.mapping(info["primitives"], "primitives", ("body", "support", "parts"))
    part_prims = reader.per_part(prims, "parts", parts)
    poses = reader.per_part(info, "part_poses", parts)
    joints_node = reader.per_part(info, "joints", parts)
    joints = {pid: reader.joint(joints_node[pid], f"joints.{pid}") for pid in parts}
    operations: list[PartOperation] = []
    ops_node = reader.mapping(info.get("operations", {}), "operations")
    for pid, entries in ops_node.items():
        if pid not in joints:
            raise reader.fail(ops_node, f"operations names unknown part {pid!r}")
        if not isinstance(entries, list):
            raise reader.fail(ops_node, f"operations.{pid} must be a list")
        for k, node in enumerate(entries):
            where = f"operations.{pid}[{k}]"
            entry = reader.mapping(node, where, ("manual", "step", "from", "to"))
            manual, step = entry["manual"], entry["step"]
            if not isinstance(step, int) or isinstance(step, bool):
                raise reader.fail(entry, f"{where}.step must be a whole number")
            if steps.get((str(manual), step)) != pid:
                raise reader.fail(entry, f"{where}: step {step} of {manual} does not operate {pid}")
            joint = joints[pid]
            q_from = reader.number(entry["from"], f"{where}.from", entry)
            q_to = reader.number(entry["to"], f"{where}.to", entry)
            for q in (q_from, q_to):
                if not joint.lower - 1e-9 <= q <= joint.upper + 1e-9:
                    raise reader.fail(
                        entry,
                        f"{where}: {q} lies outside the joint's [{joint.lower}, {joint.upper}]",
                    )
            if q_from == q_to:
                raise reader.fail(entry, f"{where}: from and to are equal (no motion asked)")
            operations.append(PartOperation(pid, str(manual), step, q_from, q_to, joint))
    return ApplianceModel(
        support=support,
        body=reader.primitives(prims["body"], "primitives.body"),
        surroundings=reader.primitives(prims["support"], "primitives.support"),
        parts={pid: reader.primitives(part_prims[pid], f"primitives.parts.{pid}") for pid in parts},
        part_frames={pid: reader.part_frame(poses[pid], f"part_poses.{pid}") for pid in parts},
        joints=joints,
        operations=tuple(operations),
    )


def read_part_frames(
    info: Mapping[str, Any], parts: Sequence[str], *, path: Path | str = "info.yaml"
) -> dict[str, PartFrame]:
    """Each part's frame from ``part_poses`` (every part needs one)."""
    reader = _Reader(Path(path))
    poses = reader.per_part(info, "part_poses", parts)
    return {pid: reader.part_frame(poses[pid], f"part_poses.{pid}") for pid in parts}


def object_appliance_model(obj: ObjectRecord, *, path: Path | str | None = None) -> ApplianceModel:
    """The appliance model of an object (its ``info`` keys, checked against its manuals)."""
    steps = {(m.id, k): s.part_id for m in obj.manuals for k, s in enumerate(m.steps)}
    where = path if path is not None else Path(obj.id) / "info.yaml"
    return appliance_model(obj.info, list(obj.parts), steps, path=where)
