"""Read and write the Robobarista dataset folder format.

::

    DATASET/folds.json                 {"obj001": 1, ...}  (optional)
    DATASET/objNNN/info.yaml           parts: [part_1, ...]; optional part_labels: {part_1: lever}
    DATASET/objNNN/manual_NNN.yaml     steps: [[part_1, "Push down on the lever"], ...]
    DATASET/objNNN/pointcloud_objNNN_part_K   x,y,z[,r,g,b] one point a line
    DATASET/objNNN/user_input/*.yaml   entries: {0: {part: part_1, uuid: FILE, ...}}
    DATASET/objNNN/user_input/FILE     a trajectory (robobarista_core.trajectory_format)
    DATASET/objNNN/expert/...          the same layout, for expert demonstrations

The optional *grid* extension holds a part as an occupancy grid (the public crowd
arrays' representation; see :mod:`robobarista_core.dataset.part_files`)::

    DATASET/objNNN/grid_objNNN_part_K.npy  float64 (n, n, n), cells centred on the origin
    DATASET/objNNN/info.yaml           grid_cell_m: 0.025  (the side of a cell, metres)

The optional *scene* extension adds the object's whole scan::

    DATASET/objNNN/info.yaml           scene: {file: scene_objNNN.ply, frame: world_z_up}
                                       part_poses: {part_1: {origin: [..], rotation: [[..]x3]}}
    DATASET/objNNN/scene_objNNN.ply    binary PLY: x, y, z (float32), red, green, blue,
                                       part (uchar: 0 no part, k the k-th of ``parts``)

The scene is in the world frame (metres, z up, the first sensor at the origin);
``part_poses`` (then required for every part) maps each part frame into it. Each
part's point-cloud file holds exactly the scene's vertices of that part, in their
order, in the part frame (to :data:`SCENE_TOLERANCE_M`); the reader checks it. A
scene is 100k points or so: binary PLY keeps it exact (float32) at 16 bytes a point
(text would take ~40) and every point-cloud tool reads it (see ``dataset/ply.py``).
The writer names the file ``scene_objNNN.ply``. Other optional keys of ``info.yaml``
describe the appliance's geometry and kinematics (``support``, ``primitives``,
``joints``, ``operations``): see :mod:`robobarista_core.dataset.appliance`; when
``primitives`` or ``operations`` is present they are checked on reading.

Missing optional files are absent features. A malformed file raises
:class:`DatasetFormatError` naming the file and line. Writing goes to a temporary
folder that is renamed into place at the end, so a failure leaves nothing behind.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from robobarista_core.dataset.appliance import (
    has_appliance_model,
    object_appliance_model,
    read_part_frames,
)
from robobarista_core.dataset.model import (
    Dataset,
    Demonstration,
    DemonstrationSource,
    Manual,
    ManualStep,
    ObjectRecord,
    OccupancyGrid,
    Part,
    PointCloud,
    Scene,
)
from robobarista_core.dataset.part_files import (
    GRID_CELL_KEY,
    format_point_cloud,
    grid_bytes,
    grid_file_name,
    read_grid,
    read_point_cloud,
)
from robobarista_core.dataset.ply import SCENE_COMMENT, ply_bytes, read_ply
from robobarista_core.errors import DatasetFormatError, RobobaristaError
from robobarista_core.part_frame import PartFrame
from robobarista_core.trajectory_format import format_trajectory, read_trajectory

#: A plain folder or file name: object ids, part ids, manual ids, uuids (always
#: ``fullmatch``: "obj\n" is not one).
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]*")
_ENTRY_KEYS = {"part", "uuid", "worker", "manual", "step"}
_DEMO_DIRS: dict[DemonstrationSource, str] = {"crowd": "user_input", "expert": "expert"}
#: Keys of info.yaml that the model holds elsewhere than ``ObjectRecord.info``.
_RESERVED_INFO = ("parts", "part_labels", "scene", GRID_CELL_KEY)
#: The scene's coordinate frame: metres, z up (against gravity), the first sensor at 0.
SCENE_FRAME = "world_z_up"
#: Largest distance (m) between a part's points mapped by its pose and its scene points.
SCENE_TOLERANCE_M = 1e-4

ProgressCallback = Callable[[str], None]


# -- YAML with line numbers ------------------------------------------------------------
class _LineDict(dict[Any, Any]):
    line: int = 0
    key_lines: dict[Any, int]


class _LineList(list[Any]):
    line: int = 0


class _LineLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # type: ignore[misc]
    """A safe YAML loader whose mappings and sequences know their 1-based line."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> _LineDict:
    out = _LineDict(loader.construct_mapping(node, deep=True))
    out.line = node.start_mark.line + 1
    out.key_lines = {}
    for key_node, _ in node.value:
        if isinstance(key_node, yaml.ScalarNode):
            out.key_lines[loader.construct_object(key_node)] = key_node.start_mark.line + 1
    return out


def _construct_sequence(loader: yaml.SafeLoader, node: yaml.SequenceNode) -> _LineList:
    out = _LineList(loader.construct_sequence(node, deep=True))
    out.line = node.start_mark.line + 1
    return out


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


class _Dumper(yaml.SafeDumper):
    """The safe YAML dumper, which also writes what :class:`_LineLoader` read; a list of
    numbers (a vector) goes on one line."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    vector = bool(data) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in data
    )
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=vector or None)


_Dumper.add_representer(_LineDict, yaml.representer.SafeRepresenter.represent_dict)
_Dumper.add_representer(_LineList, _represent_list)
_Dumper.add_representer(list, _represent_list)


def _dump_yaml(data: Any) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False)


def _line(value: object, key: object = None) -> int | None:
    """The 1-based line of a mapping's ``key`` (where known), else of the node itself."""
    lines = getattr(value, "key_lines", None)
    if key is not None and lines and key in lines:
        return int(lines[key])
    return getattr(value, "line", None)


def _load_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DatasetFormatError(path, "not a UTF-8 text file") from None
    try:
        return yaml.load(text, Loader=_LineLoader)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        line = mark.line + 1 if mark is not None else None
        raise DatasetFormatError(path, f"invalid YAML: {error.problem}", line=line) from None
    except yaml.YAMLError as error:
        raise DatasetFormatError(path, f"invalid YAML: {error}") from None


def _require_mapping(path: Path, data: Any, key: str) -> Any:
    if not isinstance(data, dict) or key not in data:
        raise DatasetFormatError(path, f"expected a mapping with a '{key}' key", line=_line(data))
    return data[key]


def _check_name(path: Path, name: object, what: str, line: int | None) -> str:
    if not isinstance(name, str) or not SAFE_NAME.fullmatch(name) or ".." in name:
        raise DatasetFormatError(
            path,
            f"{what} {name!r} must be a plain name (letters, digits, '_', '-', '.')",
            line=line,
        )
    return name


# -- reading ------------------------------------------------------------------------------
def _read_demonstrations(
    folder: Path, obj: ObjectRecord, source: DemonstrationSource
) -> list[Demonstration]:
    demos: list[Demonstration] = []
    if not folder.is_dir():
        return demos
    for entries_path in sorted(folder.glob("*.yaml")):
        data = _load_yaml(entries_path)
        if data is None:
            continue
        entries = _require_mapping(entries_path, data, "entries")
        if entries is None:
            continue
        if not isinstance(entries, dict):
            raise DatasetFormatError(
                entries_path, "'entries' must map numbers to {part, uuid}", line=_line(data)
            )
        for key, entry in entries.items():
            line = _line(entry) or _line(entries)
            if not isinstance(entry, dict) or "part" not in entry or "uuid" not in entry:
                raise DatasetFormatError(
                    entries_path, f"entry {key!r} needs 'part' and 'uuid'", line=line
                )
            part = _check_name(entries_path, entry["part"], "part", line)
            if part not in obj.parts:
                raise DatasetFormatError(
                    entries_path,
                    f"entry {key!r} names part {part!r}, which info.yaml does not "
                    f"list ({', '.join(obj.parts)})",
                    line=line,
                )
            uuid = _check_name(entries_path, str(entry["uuid"]), "uuid", line)
            trajectory_path = folder / uuid
            if not trajectory_path.is_file():
                raise DatasetFormatError(
                    entries_path, f"entry {key!r}: trajectory file {uuid!r} is missing", line=line
                )
            manual_id = entry.get("manual")
            step = entry.get("step")
            if (manual_id is None) != (step is None):
                raise DatasetFormatError(
                    entries_path, f"entry {key!r}: 'manual' and 'step' go together", line=line
                )
            if manual_id is not None:
                if not isinstance(step, int) or isinstance(step, bool):
                    raise DatasetFormatError(
                        entries_path, f"entry {key!r}: 'step' must be a whole number", line=line
                    )
                try:
                    manual_steps = obj.manual(str(manual_id)).steps
                except KeyError:
                    raise DatasetFormatError(
                        entries_path,
                        f"entry {key!r}: no manual {manual_id!r} in {obj.id}",
                        line=line,
                    ) from None
                if not 0 <= step < len(manual_steps) or manual_steps[step].part_id != part:
                    raise DatasetFormatError(
                        entries_path,
                        f"entry {key!r}: step {step} of {manual_id} is not an instruction for "
                        f"{part}",
                        line=line,
                    )
            worker = entry.get("worker")
            demos.append(
                Demonstration(
                    uuid=uuid,
                    object_id=obj.id,
                    part_id=part,
                    trajectory=read_trajectory(trajectory_path),
                    source=source,
                    worker_id=None if worker is None else str(worker),
                    manual_id=None if manual_id is None else str(manual_id),
                    step=step,
                    extra={k: v for k, v in entry.items() if k not in _ENTRY_KEYS},
                )
            )
    return demos


def read_object(folder: Path) -> ObjectRecord:
    """One ``objNNN`` folder."""
    info_path = folder / "info.yaml"
    info = _load_yaml(info_path)
    part_ids = _require_mapping(info_path, info, "parts")
    if not isinstance(part_ids, list) or not part_ids:
        raise DatasetFormatError(info_path, "'parts' must be a non-empty list", line=_line(info))
    labels = info.get("part_labels") or {}
    if not isinstance(labels, dict):
        raise DatasetFormatError(
            info_path, "'part_labels' must map parts to labels", line=_line(info)
        )
    parts: dict[str, Part] = {}
    for part_id in part_ids:
        name = _check_name(info_path, part_id, "part", _line(part_ids))
        if name in parts:
            raise DatasetFormatError(info_path, f"part {name!r} listed twice", line=_line(part_ids))
        cloud_path = folder / f"pointcloud_{folder.name}_{name}"
        if not cloud_path.is_file():
            raise DatasetFormatError(
                info_path,
                f"part {name!r} has no point cloud file {cloud_path.name}",
                line=_line(part_ids),
            )
        label = labels.get(name)
        cloud = read_point_cloud(cloud_path)
        grid_path = folder / grid_file_name(folder.name, name)
        if grid_path.is_file():
            cell_m = _grid_cell_m(info_path, info, grid_path.name)
            cloud = PointCloud(cloud.xyz, cloud.rgb, read_grid(grid_path, cell_m))
        parts[name] = Part(name, cloud, None if label is None else str(label))
    for labelled in labels:
        if labelled not in parts:
            raise DatasetFormatError(
                info_path, f"'part_labels' names unknown part {labelled!r}", line=_line(labels)
            )
    kept = _LineDict({k: v for k, v in info.items() if k not in _RESERVED_INFO})
    kept.line, kept.key_lines = info.line, info.key_lines
    obj = ObjectRecord(id=folder.name, parts=parts, info=kept)
    if info.get("scene") is not None:
        obj.scene = _read_scene(folder, info_path, info, obj)
    for manual_path in sorted(folder.glob("manual_*.yaml")):
        data = _load_yaml(manual_path)
        steps = _require_mapping(manual_path, data, "steps")
        if not isinstance(steps, list) or not steps:
            raise DatasetFormatError(
                manual_path, "'steps' must be a non-empty list", line=_line(data)
            )
        parsed: list[ManualStep] = []
        for step in steps:
            line = _line(step) or _line(steps)
            if (
                not isinstance(step, list)
                or len(step) != 2
                or not all(isinstance(s, str) for s in step)
            ):
                raise DatasetFormatError(manual_path, 'a step is [part, "instruction"]', line=line)
            if step[0] not in parts:
                raise DatasetFormatError(
                    manual_path, f"step names unknown part {step[0]!r}", line=line
                )
            if not step[1].strip():
                raise DatasetFormatError(manual_path, "empty instruction", line=line)
            parsed.append(ManualStep(step[0], step[1]))
        obj.manuals.append(Manual(manual_path.stem, parsed))
    obj.crowd = _read_demonstrations(folder / _DEMO_DIRS["crowd"], obj, "crowd")
    obj.expert = _read_demonstrations(folder / _DEMO_DIRS["expert"], obj, "expert")
    if has_appliance_model(obj.info):
        object_appliance_model(obj, path=info_path)
    return obj


def _grid_cell_m(info_path: Path, info: dict[str, Any], grid_name: str) -> float:
    """The ``grid_cell_m`` of an object that has a grid file, checked."""
    value = info.get(GRID_CELL_KEY)
    if value is None:
        raise DatasetFormatError(
            info_path,
            f"{grid_name} exists but there is no '{GRID_CELL_KEY}' (the side of the grid's "
            "cells in metres, e.g. 0.025)",
            line=_line(info),
        )
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise DatasetFormatError(
            info_path,
            f"'{GRID_CELL_KEY}' must be a positive length in metres, got {value!r}",
            line=_line(info, GRID_CELL_KEY),
        )
    return float(value)


def _object_grid_cell(obj: ObjectRecord) -> float | None:
    """The one cell side of an object's part grids (None: no part has a grid)."""
    grids: dict[str, OccupancyGrid] = {
        pid: p.points.grid for pid, p in obj.parts.items() if p.points.grid is not None
    }
    sizes = sorted({g.cell_m for g in grids.values()})
    if len(sizes) > 1:
        raise RobobaristaError(
            f"{obj.id}: its parts' grids have cells of {', '.join(map(str, sizes))} m; the "
            f"grids of one object share one cell size ('{GRID_CELL_KEY}' of info.yaml)"
        )
    return sizes[0] if sizes else None


# -- the scene extension ------------------------------------------------------------------
def scene_file_name(object_id: str) -> str:
    return f"scene_{object_id}.ply"


def scene_entry(object_id: str) -> dict[str, str]:
    """The ``scene`` key of ``info.yaml`` for an object with a scene."""
    return {"file": scene_file_name(object_id), "frame": SCENE_FRAME}


def _read_scene(folder: Path, info_path: Path, info: dict[str, Any], obj: ObjectRecord) -> Scene:
    entry = info["scene"]
    if not isinstance(entry, dict) or "file" not in entry:
        raise DatasetFormatError(
            info_path,
            "'scene' must be {file: NAME.ply, frame: world_z_up}",
            line=_line(info, "scene"),
        )
    if entry.get("frame") != SCENE_FRAME:
        raise DatasetFormatError(
            info_path,
            f"scene frame must be {SCENE_FRAME!r}, got {entry.get('frame')!r}",
            line=_line(entry, "frame"),
        )
    name = _check_name(info_path, entry["file"], "scene file", _line(entry, "file"))
    path = folder / name
    if not path.is_file():
        raise DatasetFormatError(
            info_path, f"scene file {name!r} is missing", line=_line(entry, "file")
        )
    cloud = read_ply(path)
    part_ids = list(obj.parts)
    if cloud.part is None:
        raise DatasetFormatError(
            path, "vertices need a 'part' property (0: no part, k: the k-th part)"
        )
    too_big = np.flatnonzero(cloud.part > len(part_ids))
    if too_big.size:
        raise DatasetFormatError(
            path,
            f"vertex {int(too_big[0])}: part {int(cloud.part[too_big[0]])}, but info.yaml "
            f"lists {len(part_ids)} parts",
        )
    indices = {pid: np.flatnonzero(cloud.part == k) for k, pid in enumerate(part_ids, start=1)}
    for pid, idx in indices.items():
        if idx.size == 0:
            raise DatasetFormatError(path, f"no vertex belongs to {pid}")
    scene = Scene.make(PointCloud.make(cloud.xyz, cloud.rgb), indices)
    frames = read_part_frames(info, part_ids, path=info_path)
    for pid, part in obj.parts.items():
        problem = _scene_mismatch(scene, pid, part, frames[pid])
        if problem is not None:
            row, message = problem
            raise DatasetFormatError(
                folder / f"pointcloud_{obj.id}_{pid}",
                message,
                line=None if row is None else row + 1,
            )
    return scene


def _scene_mismatch(
    scene: Scene, part_id: str, part: Part, frame: PartFrame
) -> tuple[int | None, str] | None:
    """(0-based row or None, what is wrong) when a part's cloud is not its scene points."""
    mine = scene.part_indices[part_id]
    if len(mine) != len(part.points):
        return None, (
            f"{len(part.points)} points, but the scene has {len(mine)} points of {part_id}"
        )
    world = frame.points_to_world(part.points.xyz)
    gap = np.linalg.norm(world - scene.points.xyz[mine], axis=1)
    bad = np.flatnonzero(gap > SCENE_TOLERANCE_M)
    if bad.size:
        return int(bad[0]), (
            f"this point lies {gap[bad[0]] * 1000:.3g} mm from its scene point (mapped by "
            f"part_poses.{part_id}; tolerance {SCENE_TOLERANCE_M * 1000:g} mm)"
        )
    if part.points.rgb is not None and scene.points.rgb is not None:
        differ = np.flatnonzero(np.any(part.points.rgb != scene.points.rgb[mine], axis=1))
        if differ.size:
            return int(differ[0]), "this point's colour differs from its scene point's"
    return None


def read_dataset(root: str | Path, *, progress: ProgressCallback | None = None) -> Dataset:
    """Read a Robobarista-format dataset folder."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetFormatError(root, "no such dataset folder")
    folds: dict[str, int] = {}
    folds_path = root / "folds.json"
    if folds_path.is_file():
        try:
            raw = json.loads(folds_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as error:
            raise DatasetFormatError(
                folds_path, f"invalid JSON: {error.msg}", line=error.lineno
            ) from None
        if not isinstance(raw, dict):
            raise DatasetFormatError(folds_path, 'expected {"objNNN": fold, ...}', line=1)
        for oid, fold in raw.items():
            if not isinstance(fold, int) or isinstance(fold, bool) or fold < 1:
                raise DatasetFormatError(
                    folds_path, f"fold of {oid!r} must be a whole number >= 1, got {fold!r}"
                )
            folds[str(oid)] = fold
    objects: dict[str, ObjectRecord] = {}
    folders = sorted(p for p in root.iterdir() if p.is_dir() and (p / "info.yaml").is_file())
    for folder in folders:
        if progress:
            progress(folder.name)
        objects[folder.name] = read_object(folder)
    for oid in folds:
        if oid not in objects:
            raise DatasetFormatError(folds_path, f"folds.json names {oid!r}, which has no folder")
    return Dataset(objects=objects, folds=folds)


# -- writing ------------------------------------------------------------------------------
def _yaml_string(text: str) -> str:
    return json.dumps(text, ensure_ascii=False)


def _format_entries(demos: list[Demonstration]) -> str:
    lines = ["entries:"]
    for k, demo in enumerate(demos):
        entry: dict[str, Any] = {"part": demo.part_id, "uuid": demo.uuid}
        if demo.worker_id is not None:
            entry["worker"] = demo.worker_id
        if demo.manual_id is not None:
            entry["manual"] = demo.manual_id
            entry["step"] = demo.step
        entry.update(demo.extra)
        body = yaml.dump(
            entry, Dumper=_Dumper, default_flow_style=True, width=10_000, sort_keys=False
        )
        lines.append(f"  {k}: {body.strip()}")
    return "\n".join(lines) + "\n"


def check_scene(obj: ObjectRecord, scene: Scene) -> None:
    """Raise :class:`RobobaristaError` unless ``scene`` fits ``obj`` as reading requires:
    the same parts, a pose for each, and each part's cloud its scene points."""
    if list(scene.part_indices) != list(obj.parts):
        raise RobobaristaError(
            f"{obj.id}: the scene marks parts {list(scene.part_indices)}, the object has "
            f"{list(obj.parts)}"
        )
    try:
        frames = read_part_frames(obj.info, list(obj.parts), path=f"{obj.id}/info.yaml")
    except DatasetFormatError as error:
        raise RobobaristaError(f"{obj.id}: a scene needs part_poses: {error.reason}") from None
    for pid, part in obj.parts.items():
        problem = _scene_mismatch(scene, pid, part, frames[pid])
        if problem is not None:
            row, message = problem
            where = "" if row is None else f" (point {row})"
            raise RobobaristaError(f"{obj.id}: the cloud of {pid}{where}: {message}")


def _write_object(folder: Path, obj: ObjectRecord) -> None:
    reserved = [k for k in _RESERVED_INFO if k in obj.info]
    if reserved:
        raise RobobaristaError(
            f"{obj.id}: info may not hold {', '.join(reserved)} (the parts, their labels and "
            "the scene are written from the object itself)"
        )
    if obj.scene is not None:
        check_scene(obj, obj.scene)
    grid_cell = _object_grid_cell(obj)
    folder.mkdir()
    info: dict[str, Any] = {"parts": list(obj.parts)}
    labels = {pid: p.label for pid, p in obj.parts.items() if p.label is not None}
    if labels:
        info["part_labels"] = labels
    if obj.scene is not None:
        info["scene"] = scene_entry(obj.id)
        owners = obj.scene.owners(list(obj.parts))
        (folder / scene_file_name(obj.id)).write_bytes(
            ply_bytes(
                obj.scene.points.xyz,
                obj.scene.points.rgb,
                owners,
                comment=SCENE_COMMENT,
            )
        )
    if grid_cell is not None:
        info[GRID_CELL_KEY] = grid_cell
    info.update(obj.info)
    (folder / "info.yaml").write_text(_dump_yaml(info), encoding="utf-8")
    for manual in obj.manuals:
        lines = ["steps:"] + [
            f"- [{step.part_id}, {_yaml_string(step.instruction)}]" for step in manual.steps
        ]
        (folder / f"{manual.id}.yaml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    for part_id, part in obj.parts.items():
        (folder / f"pointcloud_{obj.id}_{part_id}").write_text(
            format_point_cloud(part.points), encoding="utf-8"
        )
        if part.points.grid is not None:
            (folder / grid_file_name(obj.id, part_id)).write_bytes(grid_bytes(part.points.grid))
    for source, demos in (("crowd", obj.crowd), ("expert", obj.expert)):
        if not demos:
            continue
        sub = folder / _DEMO_DIRS[source]  # type: ignore[index]
        sub.mkdir()
        seen: set[str] = set()
        for demo in demos:
            if demo.uuid in seen:
                raise RobobaristaError(f"{obj.id}: two {source} demonstrations named {demo.uuid}")
            seen.add(demo.uuid)
            (sub / demo.uuid).write_text(format_trajectory(demo.trajectory), encoding="utf-8")
        (sub / "entries.yaml").write_text(_format_entries(demos), encoding="utf-8")


def check_writable(root: Path, *, overwrite: bool = False) -> None:
    """Raise unless ``root`` can receive a dataset: absent, empty, or ``overwrite``."""
    if root.exists() and not root.is_dir():
        raise RobobaristaError(f"{root} is a file; choose a folder")
    if root.exists() and any(root.iterdir()) and not overwrite:
        raise RobobaristaError(
            f"{root} exists and is not empty; choose another folder (or pass --overwrite)"
        )


def write_dataset(
    dataset: Dataset,
    root: str | Path,
    *,
    overwrite: bool = False,
    progress: ProgressCallback | None = None,
) -> Path:
    """Write ``dataset`` to the folder ``root`` atomically (all or nothing)."""
    root = Path(root)
    check_writable(root, overwrite=overwrite)
    for oid, obj in dataset.objects.items():
        if oid != obj.id or not SAFE_NAME.fullmatch(oid):
            raise RobobaristaError(f"object id {oid!r} is not a plain folder name")
    root.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{root.name}.", dir=root.parent))
    try:
        for oid, obj in dataset.objects.items():
            if progress:
                progress(oid)
            _write_object(staging / oid, obj)
        if dataset.folds:
            (staging / "folds.json").write_text(json.dumps(dataset.folds) + "\n", encoding="utf-8")
        if root.exists():
            trash = root.with_name(f".{root.name}.old-{os.getpid()}")
            root.rename(trash)
            staging.rename(root)
            shutil.rmtree(trash)
        else:
            staging.rename(root)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return root
