"""Generate a synthetic Robobarista dataset: :func:`generate`."""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from robobarista_core.dataset.appliance import (
    ApplianceModel,
    Joint,
    PartOperation,
    Primitive,
    round_decimal,
)
from robobarista_core.dataset.model import (
    Dataset,
    Demonstration,
    Manual,
    ManualStep,
    ObjectRecord,
    Part,
    PointCloud,
    Scene,
)
from robobarista_core.part_frame import PartFrame, part_frame_from_points
from robobarista_core.synth import demos
from robobarista_core.synth.catalog import KINDS, Kind, PartSpec, Slot
from robobarista_core.synth.config import SynthConfig
from robobarista_core.synth.demos import Keyframe, Operation, Worker
from robobarista_core.synth.geometry import F
from robobarista_core.synth.labelling import labelled_parts
from robobarista_core.synth.language import OPPOSITE, direction_tag, instruction
from robobarista_core.synth.scenes import ApplianceScene, build_scene, scan_appliance
from robobarista_core.trajectory import Trajectory

#: Decimals of part-frame point coordinates in the part cloud files (10 µm).
POINT_DECIMALS = 5
#: The scene's voxel (m) away from the parts, drawn per object; / sqrt(point_density).
SCENE_CELL_M = (0.0026, 0.0034)
#: At most this many points of the scene away from the parts; × point_density.
SCENE_BUDGET = (60_000, 100_000)
#: A small appliance's scene is thinned less, to keep at least this many; × point_density.
SCENE_MINIMUM = 40_000


def round_trajectory(trajectory: Trajectory) -> Trajectory:
    q = trajectory.rotations / np.linalg.norm(trajectory.rotations, axis=1, keepdims=True)
    return trajectory.with_poses(round_decimal(trajectory.translations, 6), round_decimal(q, 6))


@dataclass
class _PlannedPart:
    slot: Slot
    spec: PartSpec
    colour: str
    part_id: str


@dataclass
class _Task:
    object_id: str
    manual_id: str
    step: int
    part_id: str
    op: Operation
    frame: PartFrame
    expert: list[Keyframe]
    expert_part: Trajectory
    fold: int
    q_from: float
    q_to: float


def _distribute(rng: np.random.Generator, total: int, low: list[int], high: list[int]) -> list[int]:
    """Integers low <= n_i <= high summing to ``total``, extras placed at random."""
    counts = list(low)
    for _ in range(total - sum(low)):
        room = np.array([h - c for c, h in zip(counts, high, strict=True)], dtype=np.float64)
        k = int(rng.choice(len(counts), p=room / room.sum()))
        counts[k] += 1
    return counts


def _object_numbers(rng: np.random.Generator, count: int) -> list[str]:
    numbers, n = [], 0
    for _ in range(count):
        n += 1 if rng.uniform() < 0.8 else int(rng.integers(2, 4))
        numbers.append(n)
    width = max(3, len(str(numbers[-1])))
    return [f"obj{k:0{width}d}" for k in numbers]


def _positions(plans: list[_PlannedPart]) -> list[str | None]:
    """Words that tell a part from others of its class: "on the left", "leftmost"..."""
    out: list[str | None] = [None] * len(plans)
    by_label: dict[str, list[int]] = {}
    for k, plan in enumerate(plans):
        by_label.setdefault(plan.spec.label, []).append(k)
    for members in by_label.values():
        if len(members) == 1:
            continue
        xs = [plans[k].spec.mount[0] for k in members]
        zs = [plans[k].spec.mount[2] for k in members]
        if max(xs) - min(xs) < 0.03:
            order = np.argsort(zs)[::-1]
            names = ["at the top", "at the bottom", "in the middle", "at the very bottom"]
        else:
            order = np.argsort(xs)
            names = {
                2: ["on the left", "on the right"],
                3: ["leftmost", "in the middle", "rightmost"],
                4: ["leftmost", "second from the left", "second from the right", "rightmost"],
            }[len(members)]
        for rank, idx in enumerate(order.tolist()):
            out[members[idx]] = names[rank]
    return out


def _world_pose(rng: np.random.Generator, size: tuple[float, float, float]) -> tuple[F, F]:
    """Rotation (columns: object x, y, z in the world) and origin of an object's frame."""
    distance = rng.uniform(0.8, 1.35)
    bearing = rng.uniform(-0.35, 0.35)
    height = size[1]
    bottom = rng.uniform(-1.3, -1.1) if height > 0.7 else rng.uniform(-0.55, -0.3)
    origin = np.array([distance * np.cos(bearing), distance * np.sin(bearing), bottom])
    yaw = bearing + rng.uniform(-0.4, 0.4)
    y = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    x = np.cross(y, z)
    return np.column_stack([x, y, z]), origin


def _mount(
    rng: np.random.Generator, slot: Slot, size: tuple[float, float, float], k: int, n: int
) -> F:
    w, h, d = size
    lo, hi = slot.x
    x = (
        (lo + (hi - lo) * (k + 0.5) / n + rng.uniform(-0.05, 0.05) * (hi - lo))
        if n > 1
        else rng.uniform(lo, hi)
    )
    x *= w / 2
    if slot.face == "front":
        return np.array([x, 0.0, rng.uniform(*slot.z) * h])
    return np.array([x, rng.uniform(*slot.z) * d, h])


def _plan_object(rng: np.random.Generator, kind: Kind, n_parts: int) -> list[tuple[Slot, int, int]]:
    """Which slots (and which instance of a repeated slot) the object's parts fill."""
    instances = [(s, k) for s in kind.slots for k in range(s.count)]
    weights = np.array([s.weight for s, _ in instances])
    chosen = sorted(
        rng.choice(len(instances), size=n_parts, replace=False, p=weights / weights.sum()).tolist()
    )
    picked = [instances[c] for c in chosen]
    out = []
    for slot, k in picked:
        n_same = sum(1 for s, _ in picked if s is slot)
        rank = sum(1 for s, j in picked if s is slot and j < k)
        out.append((slot, rank, n_same))
    return out


def _capacity(kind: Kind) -> int:
    return min(4, sum(s.count for s in kind.slots))


def _operation(spec: PartSpec, R: F, t: F, reverse: bool) -> Operation:
    q_from, q_to = (spec.target, 0.0) if reverse else (0.0, spec.target)
    return Operation(
        joint=spec.joint,
        axis=R @ spec.axis,
        origin=R @ spec.origin + t,
        q_from=q_from,
        q_to=q_to,
        contact=R @ spec.contact + t,
        approach=R @ spec.approach,
        finger=R @ spec.finger,
        grasp=spec.grasp,
    )


def _tag(spec: PartSpec, reverse: bool) -> str:
    """The direction tag of the forward operation in the object frame, flipped on reverse."""
    local = Operation(
        joint=spec.joint, axis=spec.axis, origin=spec.origin, q_from=0.0, q_to=spec.target,
        contact=spec.contact, approach=spec.approach, finger=spec.finger, grasp=spec.grasp,
    )  # fmt: skip
    p0, _, _ = local.pose(0.0)
    p1, _, _ = local.pose(spec.target)
    rotation = spec.axis * spec.target if spec.joint == "revolute" else np.zeros(3)
    tag = direction_tag(spec.describe, p1 - p0, rotation, spec.axis, spec.axis)
    return OPPOSITE[tag] if reverse else tag


def generate(config: SynthConfig | None = None, *, progress: bool = False) -> Dataset:
    """A synthetic Robobarista dataset of the sizes of ``config`` (deterministic for a seed)."""
    config = config or SynthConfig()
    rng = np.random.default_rng(config.seed)
    n_obj = config.objects
    # -- sizes ---------------------------------------------------------------------------
    kinds = [KINDS[int(k)] for k in rng.integers(len(KINDS), size=n_obj)]
    caps = [_capacity(k) for k in kinds]
    four = [k for k in KINDS if _capacity(k) == 4]
    while sum(caps) < config.n_parts:
        i = int(rng.choice([i for i, c in enumerate(caps) if c < 4]))
        kinds[i] = four[int(rng.integers(len(four)))]
        caps[i] = 4
    parts_per = _distribute(rng, config.n_parts, [1] * n_obj, caps)
    n_parts = config.n_parts
    n_instr = config.n_instructions
    unused_target = round(0.03 * n_parts)
    unused = max(unused_target, n_parts - n_instr)
    unused = min(unused, (2 * n_parts - n_instr) // 2, n_parts - n_obj)
    used_per = list(parts_per)
    for _ in range(unused):
        several = [i for i, u in enumerate(used_per) if u >= 2]
        used_per[int(rng.choice(several))] -= 1
    doubles = n_instr - sum(used_per)
    object_ids = _object_numbers(rng, n_obj)
    order = rng.permutation(n_obj)
    folds = {object_ids[int(i)]: 1 + r % config.folds for r, i in enumerate(order)}
    workers = demos.make_workers(rng, config.workers)

    # -- objects, parts, point clouds -----------------------------------------------------------
    objects: dict[str, ObjectRecord] = {}
    plans_by_object: dict[str, list[_PlannedPart]] = {}
    used_by_object: dict[str, list[int]] = {}
    poses: dict[str, tuple[F, F, Kind, str]] = {}
    scenes: dict[str, ApplianceScene] = {}
    frames: dict[tuple[str, str], PartFrame] = {}
    bar = tqdm(
        total=n_obj, desc="synth objects", unit="object", file=sys.stderr, disable=not progress
    )
    for i, oid in enumerate(object_ids):
        kind = kinds[i]
        size = tuple(float(rng.uniform(*r)) for r in kind.size)
        R, t = _world_pose(rng, size)  # type: ignore[arg-type]
        plans: list[_PlannedPart] = []
        for k, (slot, rank, n_same) in enumerate(_plan_object(rng, kind, parts_per[i])):
            style = slot.styles[int(rng.integers(len(slot.styles)))]
            mount = _mount(rng, slot, size, rank, n_same)  # type: ignore[arg-type]
            spec = style(rng, mount)
            spec.mount = mount
            spec.purpose = slot.purposes[int(rng.integers(len(slot.purposes)))]
            if slot.reverse:
                spec.reverse_purpose = slot.reverse[int(rng.integers(len(slot.reverse)))]
            colour = str(slot.colours[int(rng.integers(len(slot.colours)))])
            spec.glossy = spec.glossy or colour in ("chrome", "silver")
            plans.append(_PlannedPart(slot, spec, colour, f"part_{k + 1}"))
        name = kind.names[int(rng.integers(len(kind.names)))]
        poses[oid] = (R, t, kind, name)
        plans_by_object[oid] = plans
        # The scan has random streams of its own, so that it changes nothing else.
        scene_rng = np.random.default_rng([config.seed, i, 11])
        specs, colours = [p.spec for p in plans], [p.colour for p in plans]
        scenes[oid] = build_scene(kind, size, specs, colours, R, t, scene_rng)  # type: ignore[arg-type]
        parts, scene = _scan(scenes[oid], scene_rng, plans, config, frames, oid, i)
        unused_here = parts_per[i] - used_per[i]
        used_idx = sorted(
            rng.choice(len(plans), size=len(plans) - unused_here, replace=False).tolist()
        )
        used_by_object[oid] = used_idx
        objects[oid] = ObjectRecord(
            id=oid,
            parts=parts,
            info={"kind": kind.name},
            scene=scene if config.with_scenes else None,
        )
        bar.update()
    bar.close()

    # -- manuals ------------------------------------------------------------------------------
    candidates = [(oid, k) for oid in object_ids for k in used_by_object[oid]]
    weights = np.array(
        [1.0 if plans_by_object[o][k].spec.reversible else 0.03 for o, k in candidates]
    )
    picked = rng.choice(len(candidates), size=doubles, replace=False, p=weights / weights.sum())
    doubled = {candidates[int(c)] for c in picked}
    steps_per = [
        used_per[i] + sum(1 for o, _ in doubled if o == oid) for i, oid in enumerate(object_ids)
    ]
    manuals_per = _distribute(rng, config.n_manuals, [1] * n_obj, steps_per)
    tasks: list[_Task] = []
    for i, oid in enumerate(object_ids):
        R, t, kind, name = poses[oid]
        plans = plans_by_object[oid]
        positions = _positions(plans)
        sequence = [(k, False) for k in used_by_object[oid]]
        sequence += [(k, True) for k in reversed(used_by_object[oid]) if (oid, k) in doubled]
        cuts = (
            sorted(
                rng.choice(
                    np.arange(1, len(sequence)), size=manuals_per[i] - 1, replace=False
                ).tolist()
            )
            if manuals_per[i] > 1
            else []
        )
        bounds = [0, *cuts, len(sequence)]
        obj = objects[oid]
        for m in range(manuals_per[i]):
            manual_id = f"manual_{m + 1:03d}"
            chunk = sequence[bounds[m] : bounds[m + 1]]
            steps: list[ManualStep] = []
            for s, (k, reverse) in enumerate(chunk):
                plan = plans[k]
                spec = plan.spec
                tag = _tag(spec, reverse)
                purpose = spec.reverse_purpose if reverse else spec.purpose
                noun = spec.nouns[0]
                if rng.uniform() < 0.4:
                    noun = spec.nouns[int(rng.integers(len(spec.nouns)))]
                text = instruction(
                    rng, tag=tag, grasp=spec.grasp, noun=noun,
                    colour=plan.colour, position=positions[k], object_name=name,
                    purpose=purpose, step=s, steps=len(chunk), usual_noun=spec.nouns[0],
                    usual_object_name=kind.names[0],
                )  # fmt: skip
                steps.append(ManualStep(plan.part_id, text))
                op = _operation(spec, R, t, reverse)
                frame = frames[(oid, plan.part_id)]
                expert_frames = demos.expert(op, rng)
                expert_part = round_trajectory(
                    frame.trajectory_to_part(demos.to_trajectory(expert_frames))
                )
                tasks.append(
                    _Task(
                        oid,
                        manual_id,
                        s,
                        plan.part_id,
                        op,
                        frame,
                        expert_frames,
                        expert_part,
                        folds[oid],
                        op.q_from,
                        op.q_to,
                    )
                )
            obj.manuals.append(Manual(manual_id, steps))
        model = _appliance_model(scenes[oid], plans, frames, oid, R, t, tasks)
        obj.info.update(model.info())
        if not config.with_labels:
            for part in obj.parts.values():
                part.label = None

    # -- demonstrations --------------------------------------------------------------------------
    _crowd(rng, config, tasks, workers, objects, progress)
    for task in tasks:
        if config.with_experts:
            objects[task.object_id].expert.append(
                Demonstration(
                    uuid=_uuid(rng, task.part_id, objects[task.object_id]),
                    object_id=task.object_id,
                    part_id=task.part_id,
                    trajectory=task.expert_part,
                    source="expert",
                    manual_id=task.manual_id,
                    step=task.step,
                )
            )
    return Dataset(objects=objects, folds=dict(sorted(folds.items())))


def _uuid(rng: np.random.Generator, part_id: str, obj: ObjectRecord) -> str:
    taken = {d.uuid for d in obj.crowd} | {d.uuid for d in obj.expert}
    while True:
        value = f"{int(rng.integers(0, 2**63)):016x}_{part_id.rsplit('_', maxsplit=1)[-1]}"
        if value not in taken:
            return value


def _scan(
    appliance: ApplianceScene,
    rng: np.random.Generator,
    plans: list[_PlannedPart],
    config: SynthConfig,
    frames: dict[tuple[str, str], PartFrame],
    oid: str,
    index: int,
) -> tuple[dict[str, Part], Scene]:
    """The simulated Kinect scan of an appliance; each part's points in its own part frame.

    A part's cloud is the subset of the scene that belongs to it, or, with
    ``config.labelled_supervoxel_m``, the supervoxels an admin would label as it. The
    scene is kept as float32, as its file stores it, so that parts are cut from exactly
    what is written.
    """
    colour_rng = np.random.default_rng([config.seed, index, 7])
    low, high = SCENE_CELL_M
    cell = float(rng.uniform(low, high)) / np.sqrt(config.point_density)
    budget = round(float(rng.uniform(*SCENE_BUDGET)) * config.point_density)
    minimum = round(SCENE_MINIMUM * config.point_density)
    scan = scan_appliance(appliance, rng, colour_rng, cell=cell, budget=budget, minimum=minimum)
    xyz = scan.points.astype(np.float32).astype(np.float64)
    rgb = scan.rgb if config.with_colours else None
    owner = scan.owner
    if config.labelled_supervoxel_m:
        # The labeller sees the scan's colours, stored or not.
        members = labelled_parts(xyz, scan.rgb, owner, len(plans), config.labelled_supervoxel_m)
    else:
        members = [np.flatnonzero(owner == k) for k in range(len(plans))]
    parts: dict[str, Part] = {}
    indices: dict[str, NDArray[np.int64]] = {}
    for plan, mine in zip(plans, members, strict=True):
        world = xyz[mine]
        frame = part_frame_from_points(world, viewpoint=(0.0, 0.0, 0.0))
        frames[(oid, plan.part_id)] = frame
        local = round_decimal(frame.points_to_part(world), POINT_DECIMALS)
        colours = None if rgb is None else rgb[mine]
        parts[plan.part_id] = Part(plan.part_id, PointCloud.make(local, colours), plan.spec.label)
        indices[plan.part_id] = mine
    return parts, Scene.make(PointCloud.make(xyz, rgb), indices)


def _part_frame_primitives(prims: list[Primitive], frame: PartFrame) -> tuple[Primitive, ...]:
    """World primitives in a part frame."""
    inverse = frame.matrix.T
    return tuple(p.moved(inverse, -inverse @ frame.origin_array) for p in prims)


def _appliance_model(
    appliance: ApplianceScene,
    plans: list[_PlannedPart],
    frames: dict[tuple[str, str], PartFrame],
    oid: str,
    R: F,
    t: F,
    tasks: list[_Task],
) -> ApplianceModel:
    """What the object is made of and how its parts move (the ``info.yaml`` keys)."""
    joints: dict[str, Joint] = {}
    part_prims: dict[str, tuple[Primitive, ...]] = {}
    for k, plan in enumerate(plans):
        frame = frames[(oid, plan.part_id)]
        spec = plan.spec
        axis = (R @ spec.axis) @ frame.matrix
        origin = frame.points_to_part((R @ spec.origin + t)[None, :])[0]
        if spec.joint == "revolute":
            lower, upper = sorted([0.0, spec.target])
        else:
            lower, upper = 0.0, spec.target
        joints[plan.part_id] = Joint(
            spec.joint, (axis[0], axis[1], axis[2]), (origin[0], origin[1], origin[2]), lower, upper
        )
        part_prims[plan.part_id] = _part_frame_primitives(appliance.parts[k], frame)
    operations = tuple(
        PartOperation(
            task.part_id, task.manual_id, task.step, task.q_from, task.q_to, joints[task.part_id]
        )
        for task in tasks
        if task.object_id == oid
    )
    return ApplianceModel(
        support=appliance.support,
        body=tuple(appliance.body),
        surroundings=tuple(appliance.surroundings),
        parts=part_prims,
        part_frames={plan.part_id: frames[(oid, plan.part_id)] for plan in plans},
        joints=joints,
        operations=operations,
    )


def _crowd(
    rng: np.random.Generator,
    config: SynthConfig,
    tasks: list[_Task],
    workers: list[Worker],
    objects: dict[str, ObjectRecord],
    progress: bool,
) -> None:
    n_tasks = len(tasks)
    total = config.n_crowd
    base = total // n_tasks
    counts = [base] * n_tasks
    for k in rng.choice(n_tasks, size=total - base * n_tasks, replace=False).tolist():
        counts[k] += 1
    for _ in range(n_tasks // 3):
        i, j = (int(v) for v in rng.integers(n_tasks, size=2))
        if counts[i] > 3 and counts[j] < min(len(workers), base + 2):
            counts[i] -= 1
            counts[j] += 1
    activity = np.array([w.activity for w in workers])
    assignment: list[list[int]] = []
    for k in range(n_tasks):
        chosen = rng.choice(
            len(workers), size=counts[k], replace=False, p=activity / activity.sum()
        )
        assignment.append([int(c) for c in chosen])
    # Every worker does at least one task where there are enough slots.
    done = {w for a in assignment for w in a}
    load = np.bincount([w for a in assignment for w in a], minlength=len(workers))
    for wi in range(len(workers)):
        if wi in done:
            continue
        for _ in range(200):
            k = int(rng.integers(n_tasks))
            if not assignment[k] or wi in assignment[k]:
                continue
            s = int(rng.integers(len(assignment[k])))
            if load[assignment[k][s]] > 1:
                load[assignment[k][s]] -= 1
                assignment[k][s] = wi
                load[wi] += 1
                done.add(wi)
                break
    # Seed pool per fold: trajectories the system already has (part frame).
    pool: dict[int, list[tuple[str, Trajectory]]] = {}
    for task in tasks:
        pool.setdefault(task.fold, []).append((task.object_id, task.expert_part))
    bar = tqdm(
        total=n_tasks, desc="synth demos", unit="task", file=sys.stderr, disable=not progress
    )
    for k, task in enumerate(tasks):
        ws = [workers[w] for w in assignment[k]]
        modes = demos.choose_modes(ws, rng)
        obj = objects[task.object_id]
        others = [t for t in tasks if t.object_id == task.object_id and t.part_id != task.part_id]
        for worker, mode in zip(ws, modes, strict=True):
            seeds = [traj for oid, traj in pool[task.fold] if oid != task.object_id]
            seed = None
            if seeds:
                seed = demos.from_trajectory(
                    task.frame.trajectory_to_world(seeds[int(rng.integers(len(seeds)))])
                )
            other = others[int(rng.integers(len(others)))].op if others else None
            frames = demos.crowd(task.op, mode, worker, rng, seed=seed, other=other)
            trajectory = round_trajectory(
                task.frame.trajectory_to_part(demos.to_trajectory(frames))
            )
            demo = Demonstration(
                uuid=_uuid(rng, task.part_id, obj),
                object_id=task.object_id,
                part_id=task.part_id,
                trajectory=trajectory,
                source="crowd",
                worker_id=worker.id,
                manual_id=task.manual_id,
                step=task.step,
            )
            obj.crowd.append(demo)
            pool[task.fold].append((task.object_id, trajectory))
        bar.update()
    bar.close()
