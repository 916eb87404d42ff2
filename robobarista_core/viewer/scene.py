"""What the viewer draws, as plain arrays: pure functions, testable without a browser.

Everything is in the *part frame* of the selected part (z up), where trajectories
live: the scene (or the part's cloud), the demonstrations as polylines with markers
where the gripper changes, the gripper at any instant of a playback, and the part
moved by its joint during a simulated execution. Colours are (N, 3) uint8.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robobarista_core import rotations
from robobarista_core.config import DTWConfig
from robobarista_core.dataset.appliance import Box, Joint, read_part_frames
from robobarista_core.dataset.model import Dataset, ObjectRecord, Task, TaskKey
from robobarista_core.dtw import consensus_index, dtw_mt, dtw_mt_matrix
from robobarista_core.interpolation import smooth
from robobarista_core.part_frame import PartFrame
from robobarista_core.sim.config import SimConfig
from robobarista_core.sim.execution import Schedule, SimFrame, schedule
from robobarista_core.sim.gripper import BOXES, gap_of
from robobarista_core.synth.geometry import tessellate
from robobarista_core.trajectory import GripperState, Trajectory

F32 = NDArray[np.float32]
U8 = NDArray[np.uint8]

#: Gripper states as the editor shows them (open green, closed red, holding blue).
STATE_COLOURS: dict[GripperState, tuple[int, int, int]] = {
    GripperState.OPEN: (46, 160, 67),
    GripperState.CLOSED: (214, 39, 40),
    GripperState.HOLDING: (31, 119, 180),
}
SCENE_GREY = (150, 150, 150)
PART_ORANGE = (255, 140, 30)
EXPERT_COLOUR = (20, 20, 20)
#: DTW-MT at which the colour scale of the crowd demonstrations saturates.
DTW_COLOUR_MAX = 30.0


# -- tasks -------------------------------------------------------------------------------
@dataclass(frozen=True)
class TaskEntry:
    """One (part, instruction) as the sidebar lists it."""

    key: TaskKey
    fold: int | None
    kind: str
    part_id: str
    label: str
    instruction: str

    @property
    def title(self) -> str:
        words = self.instruction if len(self.instruction) <= 48 else self.instruction[:45] + "…"
        return f"{self.key} · {self.label} · {words}"


def task_entries(dataset: Dataset) -> list[TaskEntry]:
    """Every task of the dataset, in object then manual order."""
    out = []
    for task in dataset.tasks():
        obj = dataset.objects[task.key.object_id]
        out.append(
            TaskEntry(
                task.key,
                dataset.folds.get(obj.id),
                str(obj.info.get("kind", "unknown")),
                task.part.id,
                task.part.label or "unlabelled",
                task.instruction,
            )
        )
    return out


def filter_tasks(
    entries: Sequence[TaskEntry],
    *,
    fold: int | None = None,
    kind: str | None = None,
    label: str | None = None,
) -> list[TaskEntry]:
    """The entries of ``fold``, ``kind`` and part ``label`` (None: any)."""
    return [
        e
        for e in entries
        if (fold is None or e.fold == fold)
        and (kind is None or e.kind == kind)
        and (label is None or e.label == label)
    ]


# -- clouds ----------------------------------------------------------------------------
@dataclass(frozen=True)
class CloudLayers:
    """The cloud around a part, in its part frame: ``static`` points (N, 3) float32 and their
    colours, and the ``part``'s own points (K, 3) with theirs (they move with its joint)."""

    static_points: F32
    static_colours: U8
    part_points: F32
    part_colours: U8


def part_frame_of(obj: ObjectRecord, part_id: str) -> PartFrame | None:
    """The part's frame in the world (``part_poses``), or None where the data has none."""
    if "part_poses" not in obj.info:
        return None
    return read_part_frames(obj.info, list(obj.parts))[part_id]


def cloud_layers(obj: ObjectRecord, part_id: str, *, whole_scene: bool = True) -> CloudLayers:
    """The scene (when the object has one and ``whole_scene``), else the part's cloud, in
    the part frame. Points without colours are grey, or orange for the part."""
    part = obj.parts[part_id]
    part_points = part.points.xyz.astype(np.float32)
    part_colours = (
        part.points.rgb.copy()
        if part.points.rgb is not None
        else np.tile(np.array(PART_ORANGE, np.uint8), (len(part.points), 1))
    )
    frame = part_frame_of(obj, part_id)
    empty = np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8)
    if not whole_scene or obj.scene is None or frame is None:
        return CloudLayers(empty[0], empty[1], part_points, part_colours)
    scene = obj.scene
    keep = np.ones(len(scene.points), dtype=bool)
    keep[scene.part_indices[part_id]] = False
    xyz = frame.points_to_part(scene.points.xyz[keep]).astype(np.float32)
    colours = (
        scene.points.rgb[keep].copy()
        if scene.points.rgb is not None
        else np.tile(np.array(SCENE_GREY, np.uint8), (int(keep.sum()), 1))
    )
    return CloudLayers(xyz, colours, part_points, part_colours)


# -- trajectories ------------------------------------------------------------------------
def polyline(trajectory: Trajectory) -> F32:
    """The smooth trajectory's segments, (M, 2, 3) float32 (M ≥ 1; a single waypoint gives
    one zero-length segment)."""
    t = smooth(trajectory).translations.astype(np.float32)
    if len(t) == 1:
        t = np.concatenate([t, t])
    return np.stack([t[:-1], t[1:]], axis=1)


def gripper_markers(trajectory: Trajectory) -> tuple[F32, U8]:
    """Where the gripper takes each state: the first waypoint and every change, (K, 3)
    positions and (K, 3) colours of the state taken."""
    idx = [0, *trajectory.gripper_changes]
    points = trajectory.translations[idx].astype(np.float32)
    colours = np.array(
        [STATE_COLOURS[GripperState(int(trajectory.gripper[i]))] for i in idx], dtype=np.uint8
    )
    return points, colours


def dtw_colours(values: Sequence[float], vmax: float = DTW_COLOUR_MAX) -> U8:
    """(N, 3) colours of DTW-MT values on a green (0) → yellow → red (``vmax``) scale."""
    import matplotlib

    cmap = matplotlib.colormaps["RdYlGn_r"]
    fractions = np.clip(np.asarray(values, dtype=np.float64) / vmax, 0.0, 1.0)
    rgba = cmap(fractions)
    return (np.asarray(rgba)[..., :3] * 255).round().astype(np.uint8).reshape(-1, 3)


def colour_bar_image(vmax: float = DTW_COLOUR_MAX, threshold: float = 10.0) -> U8:
    """The colour bar of :func:`dtw_colours` as an RGB image (H, W, 3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    fig, ax = plt.subplots(figsize=(3.2, 0.62), dpi=100)
    bar = matplotlib.cm.ScalarMappable(Normalize(0, vmax), matplotlib.colormaps["RdYlGn_r"])
    fig.colorbar(bar, cax=ax, orientation="horizontal")
    ax.axvline(threshold, color="black", linewidth=1.5)
    ax.set_title("DTW-MT to the consensus", fontsize=8)
    ax.tick_params(labelsize=7)
    fig.tight_layout(pad=0.3)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="raw", dpi=100)
    width, height = fig.canvas.get_width_height()
    plt.close(fig)
    image = np.frombuffer(buffer.getvalue(), dtype=np.uint8).reshape(height, width, 4)
    return np.ascontiguousarray(image[..., :3])


@dataclass(frozen=True)
class DemoRow:
    """A demonstration of the selected task, with its DTW-MT to the crowd consensus."""

    name: str
    source: str
    worker: str | None
    trajectory: Trajectory
    dtw_to_consensus: float | None
    consensus: bool


def demo_rows(task: Task, config: DTWConfig | None = None) -> list[DemoRow]:
    """The task's crowd demonstrations (DTW-MT to their consensus, which is marked), then its
    expert demonstrations (DTW-MT to the same consensus where there is a crowd)."""
    config = config or DTWConfig()
    crowd = [d.trajectory for d in task.crowd]
    rows: list[DemoRow] = []
    centre: Trajectory | None = None
    if crowd:
        matrix = dtw_mt_matrix(crowd, config)
        best = consensus_index(matrix)
        centre = crowd[best]
        for k, demo in enumerate(task.crowd):
            rows.append(
                DemoRow(
                    f"crowd {k + 1}",
                    "crowd",
                    demo.worker_id,
                    demo.trajectory,
                    float(matrix[best, k]),
                    k == best,
                )
            )
    for k, demo in enumerate(task.expert):
        value = None if centre is None else dtw_mt(demo.trajectory, centre, config)
        rows.append(DemoRow(f"expert {k + 1}", "expert", None, demo.trajectory, value, False))
    return rows


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A small markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def demo_table(rows: Sequence[DemoRow]) -> str:
    return markdown_table(
        ("demonstration", "worker", "DTW-MT to consensus"),
        [
            (
                f"**{r.name} (consensus)**" if r.consensus else r.name,
                r.worker or "–",
                "–" if r.dtw_to_consensus is None else f"{r.dtw_to_consensus:.1f}",
            )
            for r in rows
        ],
    )


# -- the gripper and the moving part ------------------------------------------------------
@dataclass(frozen=True)
class GripperMeshes:
    """The gripper as three meshes in its frame: the palm, and each finger at gap 0 (a
    finger moves by ``side · gap / 2`` along x)."""

    palm: tuple[F32, NDArray[np.int32]]
    fingers: tuple[tuple[int, F32, NDArray[np.int32]], ...]


def gripper_meshes() -> GripperMeshes:
    palm_v, palm_f, offset = [], [], 0
    fingers = []
    for box in BOXES:
        v, f = tessellate(Box(np.asarray(box.centre), np.eye(3), np.asarray(box.half)))
        if box.finger:
            fingers.append((box.finger, v, f))
            continue
        palm_v.append(v)
        palm_f.append(f + offset)
        offset += len(v)
    return GripperMeshes((np.concatenate(palm_v), np.concatenate(palm_f)), tuple(fingers))


@dataclass(frozen=True)
class Pose:
    """A gripper pose in the part frame, with its finger gap (m) and state."""

    position: NDArray[np.float64]
    wxyz: NDArray[np.float64]
    gap: float
    state: GripperState


def trajectory_schedule(trajectory: Trajectory, config: SimConfig | None = None) -> Schedule:
    """The playback timing of a trajectory: the simulator's, at its bounded speed."""
    return schedule(trajectory, config or SimConfig())


def pose_at(plan: Schedule, t: float) -> Pose:
    """The gripper's pose at time ``t`` (s) of a playback (clamped to its duration)."""
    p, q, states = plan.at(np.array([min(max(t, 0.0), plan.duration)]))
    state = GripperState(int(states[0]))
    return Pose(p[0], q[0][[3, 0, 1, 2]], gap_of(state), state)


def frame_pose(frame: SimFrame, part_frame: PartFrame) -> Pose:
    """A simulated frame's gripper in the part frame."""
    position = part_frame.points_to_part(np.asarray(frame.position)[None, :])[0]
    q = rotations.multiply(rotations.conjugate(part_frame.quaternion), np.asarray(frame.rotation))
    return Pose(position, q[[3, 0, 1, 2]], frame.gap, frame.state)


def joint_motion(joint: Joint, q: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The rigid motion of a part at joint value ``q`` in its part frame: ``(wxyz, position)``
    such that a point p moves to ``R p + position``."""
    axis = np.asarray(joint.axis)
    origin = np.asarray(joint.origin)
    if joint.type == "revolute":
        quat = rotations.from_axis_angle(axis, q)
        moved = origin - rotations.rotate(quat, origin)
        return quat[[3, 0, 1, 2]], moved
    return np.array([1.0, 0.0, 0.0, 0.0]), axis * q


def frame_at(frames: Sequence[SimFrame], t: float) -> SimFrame:
    """The recorded frame at or just before ``t`` (s)."""
    times = np.array([f.time for f in frames])
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(frames) - 1))
    return frames[k]
