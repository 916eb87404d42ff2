"""The viewer's scene-building functions, without a browser."""

from __future__ import annotations

import numpy as np
import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.dataset.appliance import Joint
from robobarista_core.sim import Simulators
from robobarista_core.trajectory import GripperState, Trajectory
from robobarista_core.viewer import scene


def test_filters_narrow_the_task_list_by_fold_kind_and_label(viewer_dataset: Dataset) -> None:
    entries = scene.task_entries(viewer_dataset)
    assert len(entries) == len(viewer_dataset.tasks())
    fold = entries[0].fold
    kind = entries[0].kind
    chosen = scene.filter_tasks(entries, fold=fold, kind=kind)
    assert chosen and all(e.fold == fold and e.kind == kind for e in chosen)
    assert scene.filter_tasks(entries, label="no such label") == []
    assert len({e.title for e in entries}) == len(entries)  # the dropdown needs unique titles


def test_the_scene_is_drawn_in_the_part_frame_without_the_part(viewer_dataset: Dataset) -> None:
    task = viewer_dataset.tasks()[0]
    obj = viewer_dataset.objects[task.key.object_id]
    layers = scene.cloud_layers(obj, task.part.id)
    assert obj.scene is not None
    n_part = len(obj.scene.part_indices[task.part.id])
    assert len(layers.static_points) == len(obj.scene.points) - n_part
    np.testing.assert_allclose(layers.part_points, task.part.points.xyz, atol=1e-6)
    assert layers.static_colours.shape == layers.static_points.shape
    alone = scene.cloud_layers(obj, task.part.id, whole_scene=False)
    assert len(alone.static_points) == 0 and len(alone.part_points) == len(task.part.points)


def test_polylines_and_markers_follow_the_smooth_trajectory() -> None:
    trajectory = Trajectory.from_entries(
        [GripperState.OPEN, (0, 0, 0.1, 0, 0, 0, 1), (0, 0, 0, 0, 0, 0, 1), GripperState.HOLDING,
         (0.05, 0, 0, 0, 0, 0, 1)]
    )  # fmt: skip
    segments = scene.polyline(trajectory)
    assert segments.shape[1:] == (2, 3)
    assert np.all(np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1) <= 0.01 + 1e-6)
    points, colours = scene.gripper_markers(trajectory)
    assert len(points) == 2  # the start, and the change to holding
    assert tuple(colours[1]) == scene.STATE_COLOURS[GripperState.HOLDING]


def test_dtw_colours_go_from_green_to_red() -> None:
    low, high = scene.dtw_colours([0.0, 100.0])
    assert low[1] > low[0] and high[0] > high[1]
    image = scene.colour_bar_image()
    assert image.ndim == 3 and image.shape[2] == 3 and image.shape[1] > image.shape[0]


def test_demo_rows_mark_the_consensus(viewer_dataset: Dataset) -> None:
    task = next(t for t in viewer_dataset.tasks() if len(t.crowd) >= 3)
    rows = scene.demo_rows(task)
    consensus = [r for r in rows if r.consensus]
    assert len(consensus) == 1 and consensus[0].dtw_to_consensus == 0.0
    assert [r.source for r in rows].count("expert") == len(task.expert)
    assert "(consensus)" in scene.demo_table(rows)


def test_playback_starts_at_the_first_pose_and_ends_at_the_last(viewer_dataset: Dataset) -> None:
    trajectory = viewer_dataset.tasks()[0].expert[0].trajectory
    plan = scene.trajectory_schedule(trajectory)
    start, end = scene.pose_at(plan, 0.0), scene.pose_at(plan, 1e9)
    np.testing.assert_allclose(start.position, trajectory.translations[0], atol=1e-9)
    np.testing.assert_allclose(end.position, trajectory.translations[-1], atol=1e-9)
    assert end.state == GripperState(int(trajectory.gripper[-1]))


@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
def test_joint_motion_moves_the_part_about_its_axis(kind: str) -> None:
    joint = Joint(kind, (0.0, 0.0, 1.0), (0.1, 0.0, 0.0), -2.0, 2.0)  # type: ignore[arg-type]
    wxyz, position = scene.joint_motion(joint, 0.5)
    from robobarista_core import rotations

    q = wxyz[[1, 2, 3, 0]]
    moved = rotations.rotate(q, np.array([0.1, 0.0, 0.0])) + position
    if kind == "revolute":
        np.testing.assert_allclose(moved, [0.1, 0.0, 0.0], atol=1e-12)  # the axis stays put
    else:
        np.testing.assert_allclose(moved, [0.1, 0.0, 0.5], atol=1e-12)


def test_a_simulated_replay_puts_the_gripper_in_the_part_frame(viewer_dataset: Dataset) -> None:
    task = viewer_dataset.tasks()[0]
    simulators = Simulators(viewer_dataset.objects)
    result = simulators.execute(task.key, task.expert[0].trajectory, record=True)
    frame = simulators.simulator(task.key.object_id).appliance.part_frames[task.part.id]
    first = scene.frame_pose(scene.frame_at(result.frames, 0.0), frame)
    np.testing.assert_allclose(first.position, task.expert[0].trajectory.translations[0], atol=2e-3)
    meshes = scene.gripper_meshes()
    assert len(meshes.fingers) == 2 and meshes.palm[1].max() < len(meshes.palm[0])
