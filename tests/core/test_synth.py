"""The embedded synthetic dataset: sizes, determinism, folds, files, noise and language."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from robobarista_core import rotations
from robobarista_core.dataset import Dataset, Task, read_dataset, write_dataset
from robobarista_core.dtw import consensus_index, dtw_mt_cross, dtw_mt_matrix
from robobarista_core.errors import ConfigError
from robobarista_core.interpolation import smooth
from robobarista_core.synth import SynthConfig, generate
from robobarista_core.synth.language import stock_instruction


@pytest.fixture(scope="module")
def small_dataset() -> Dataset:
    return generate(SynthConfig(objects=8, seed=3))


@pytest.fixture(scope="module")
def crowd_distances(default_dataset: Dataset) -> list[tuple[Task, np.ndarray, int]]:
    """Per task: DTW-MT of each crowd demonstration to the expert, and the consensus index."""
    out = []
    for task in default_dataset.tasks():
        trajectories = [d.trajectory for d in task.crowd]
        to_expert = dtw_mt_cross([task.expert[0].trajectory], trajectories)[0]
        out.append((task, to_expert, consensus_index(dtw_mt_matrix(trajectories))))
    return out


# -- sizes ----------------------------------------------------------------------
def test_generate_default_counts_match_real_dataset(default_dataset: Dataset) -> None:
    summary = default_dataset.summary()
    assert summary["objects"] == 116
    assert summary["parts"] == 249
    assert summary["instructions"] == 250
    assert summary["manuals"] == 155
    assert summary["crowd_demonstrations"] == 1225
    assert summary["workers"] == 71
    assert summary["expert_demonstrations"] == 250
    assert summary["labelled_parts"] == 249
    assert sorted(summary["folds"]) == ["1", "2", "3", "4", "5"]


def test_generate_default_parts_per_object_one_to_four(default_dataset: Dataset) -> None:
    counts = [len(o.parts) for o in default_dataset.objects.values()]
    assert min(counts) >= 1
    assert max(counts) <= 4
    labels = {p.label for o in default_dataset.objects.values() for p in o.parts.values()}
    assert len(labels) >= 10
    kinds = {o.info["kind"] for o in default_dataset.objects.values()}
    assert len(kinds) >= 15


def test_generate_default_some_parts_have_two_steps(default_dataset: Dataset) -> None:
    doubled = 0
    for obj in default_dataset.objects.values():
        used = [s.part_id for m in obj.manuals for s in m.steps]
        doubled += sum(1 for p in set(used) if used.count(p) == 2)
        assert all(used.count(p) <= 2 for p in used)
    assert doubled >= 2


def test_generate_small_sizes_scale_with_objects() -> None:
    summary = generate(SynthConfig(objects=6)).summary()
    assert summary["objects"] == 6
    assert 6 <= summary["parts"] <= 24
    assert summary["crowd_demonstrations"] >= 3 * summary["instructions"]


# -- determinism ----------------------------------------------------------------------
def test_generate_same_seed_equal(small_dataset: Dataset) -> None:
    assert generate(SynthConfig(objects=8, seed=3)) == small_dataset


def test_generate_other_seed_different(small_dataset: Dataset) -> None:
    assert generate(SynthConfig(objects=8, seed=4)) != small_dataset


# -- folds, ids ----------------------------------------------------------------------
def test_folds_disjoint_by_object_and_balanced(default_dataset: Dataset) -> None:
    folds = default_dataset.folds
    assert set(folds) == set(default_dataset.objects)
    assert set(folds.values()) == {1, 2, 3, 4, 5}
    sizes = [len(default_dataset.objects_in_fold(f)) for f in range(1, 6)]
    assert max(sizes) - min(sizes) <= 1
    for fold in range(1, 6):
        train, test = default_dataset.split(fold)
        assert not set(train.objects) & set(test.objects)


def test_object_ids_have_gaps(default_dataset: Dataset) -> None:
    ids = list(default_dataset.objects)
    assert all(re.fullmatch(r"obj\d{3}", oid) for oid in ids)
    numbers = [int(oid[3:]) for oid in ids]
    assert numbers == sorted(numbers)
    assert numbers[-1] > len(numbers)


def test_demonstrations_named_and_tied_to_tasks(default_dataset: Dataset) -> None:
    for obj in default_dataset.objects.values():
        uuids = [d.uuid for d in obj.crowd + obj.expert]
        assert len(uuids) == len(set(uuids))
        for demo in obj.crowd + obj.expert:
            assert re.fullmatch(r"[0-9a-f]{16}_\d+", demo.uuid)
            assert demo.uuid.endswith("_" + demo.part_id.split("_")[1])
            assert demo.manual_id is not None
            assert demo.step is not None
            obj.task_of(demo)
        for demo in obj.crowd:
            assert demo.source == "crowd"
            assert demo.worker_id is not None
            assert re.fullmatch(r"W\d{4}", demo.worker_id)
        assert all(d.source == "expert" and d.worker_id is None for d in obj.expert)


def test_tasks_crowd_by_distinct_workers(default_dataset: Dataset) -> None:
    for task in default_dataset.tasks():
        workers = [d.worker_id for d in task.crowd]
        assert len(workers) == len(set(workers))
        assert 3 <= len(workers) <= 7
        assert len(task.expert) == 1


# -- files ----------------------------------------------------------------------
def test_write_read_round_trip_equal(small_dataset: Dataset, tmp_path) -> None:
    write_dataset(small_dataset, tmp_path / "synth")
    assert read_dataset(tmp_path / "synth") == small_dataset


def test_write_read_round_trip_without_optional_data(tmp_path) -> None:
    config = SynthConfig(objects=5, with_labels=False, with_colours=False, with_experts=False)
    dataset = generate(config)
    write_dataset(dataset, tmp_path / "bare")
    assert read_dataset(tmp_path / "bare") == dataset


def test_cli_synth_writes_dataset(tmp_path, capsys) -> None:
    from robobarista_core.cli import main

    assert main(["synth", str(tmp_path / "out"), "--objects", "6", "--seed", "2"]) == 0
    assert read_dataset(tmp_path / "out").summary()["objects"] == 6
    assert '"objects": 6' in capsys.readouterr().out


# -- geometry ----------------------------------------------------------------------
def test_point_clouds_in_part_frame_noisy_and_sized(default_dataset: Dataset) -> None:
    sizes = []
    for obj in default_dataset.objects.values():
        for part in obj.parts.values():
            xyz = part.points.xyz
            sizes.append(len(xyz))
            assert np.abs(xyz.mean(axis=0)).max() < 1e-3  # origin at the centroid
            assert np.array_equal(xyz, np.round(xyz, 5))
            assert part.points.rgb is not None
            assert part.points.rgb.dtype == np.uint8
            assert np.ptp(xyz, axis=0).max() < 0.6
    assert np.median(sizes) >= 300
    assert max(sizes) >= 2000
    assert np.percentile(sizes, 5) >= 50


def test_info_has_joints_and_part_poses(default_dataset: Dataset) -> None:
    for obj in default_dataset.objects.values():
        assert set(obj.info["joints"]) == set(obj.parts)
        assert set(obj.info["part_poses"]) == set(obj.parts)
        for joint in obj.info["joints"].values():
            assert joint["type"] in ("revolute", "prismatic", "press")
            assert len(joint["axis"]) == 3
            assert abs(np.linalg.norm(joint["axis"]) - 1) < 1e-4
            assert ("range" in joint) == (joint["type"] == "revolute")
        for pose in obj.info["part_poses"].values():
            R = np.asarray(pose["rotation"])
            assert np.allclose(R.T @ R, np.eye(3), atol=1e-5)
            assert 0.5 < np.linalg.norm(pose["origin"]) < 2.0  # the sensor is at the origin


def test_trajectories_near_the_part_and_short(default_dataset: Dataset) -> None:
    experts = default_dataset.demonstrations("expert")
    assert max(np.linalg.norm(d.trajectory.translations, axis=1).max() for d in experts) < 0.35
    crowd = default_dataset.demonstrations("crowd")
    reach = [np.linalg.norm(d.trajectory.translations, axis=1).max() for d in crowd]
    assert np.median(reach) < 0.3  # workers start a little farther out than experts
    assert np.mean([len(smooth(d.trajectory)) for d in crowd]) <= 50


# -- noise ----------------------------------------------------------------------
def test_crowd_bad_fraction_substantial_but_below_half(crowd_distances) -> None:
    """About one demonstration in ten is far (DTW-MT > 10) from the expert: the share that,
    with the spread of reasonable attempts, gives the real crowd's agreement (68 % of
    same-task pairs below 10; test_synth_calibration.py)."""
    bad = np.concatenate([d > 10 for _, d, _ in crowd_distances])
    assert 0.07 <= bad.mean() < 0.45
    per_task = np.array([np.mean(d > 10) for _, d, _ in crowd_distances])
    assert np.mean(per_task <= 0.5) >= 0.95


def test_expert_near_crowd_consensus_most_tasks(crowd_distances) -> None:
    near = [d[c] < 10 for _, d, c in crowd_distances]
    assert np.mean(near) >= 0.7


def test_crowd_includes_varied_gripper_use(default_dataset: Dataset) -> None:
    sequences = {tuple(d.trajectory.gripper_sequence) for d in default_dataset.demonstrations()}
    assert len(sequences) >= 4


# -- language and kinematics ----------------------------------------------------------------------
_DIRECTIONS = {
    "counterclockwise": r"\b(counterclockwise|anticlockwise)\b",
    "clockwise": r"(?<![-\w])clockwise\b",
    "left": r"\bto the left\b|\bleftwards?\b",
    "right": r"\bto the right\b|\brightwards?\b",
    "up": r"\bup\b|\bupwards?\b|\blift\b|\braise\b",
    "down": r"\bdown\b|\bdownwards?\b|\blower\b",
    "toward": r"\btowards? you\b",
    "away": r"\baway from you\b|\bback\b",
}


def _motion(dataset: Dataset, task: Task) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Expert's operating displacement, rotation vector, and the unit vector to the viewer."""
    traj = task.expert[0].trajectory
    disp = traj.translations[-2] - traj.translations[1]
    relative = rotations.multiply(traj.rotations[-2], rotations.conjugate(traj.rotations[1]))
    angle = float(rotations.angle_between(traj.rotations[-2], traj.rotations[1]))
    axis = relative[:3] * (1 if relative[3] >= 0 else -1)
    omega = axis / max(float(np.linalg.norm(axis)), 1e-12) * angle
    pose = dataset.objects[task.key.object_id].info["part_poses"][task.part.id]
    sensor = -np.asarray(pose["origin"]) @ np.asarray(pose["rotation"])
    toward = np.array([sensor[0], sensor[1], 0.0])
    return disp, omega, toward / np.linalg.norm(toward)


def test_direction_words_agree_with_kinematics(default_dataset: Dataset) -> None:
    checked = 0
    for task in default_dataset.tasks():
        text = task.instruction.lower()
        disp, omega, toward = _motion(default_dataset, task)
        right = np.cross(-toward, [0.0, 0.0, 1.0])
        norm = max(float(np.linalg.norm(disp)), 1e-9)
        for word, pattern in _DIRECTIONS.items():
            if not re.search(pattern, text):
                continue
            checked += 1
            if word in ("clockwise", "counterclockwise"):
                vertical = abs(omega[2]) > 0.7 * np.linalg.norm(omega)
                turn = -omega[2] if vertical else float(omega @ -toward)
                assert (turn > 0) == (word == "clockwise"), task.instruction
                continue
            component = {
                "left": -disp @ right,
                "right": disp @ right,
                "up": disp[2],
                "down": -disp[2],
                "toward": disp @ toward,
                "away": -disp @ toward,
            }[word]
            assert component > 0.3 * norm, (task.key, task.instruction, disp.round(3))
    assert checked >= 100


def test_instructions_varied(default_dataset: Dataset) -> None:
    """Varied, though (as real manuals do: test_synth_calibration.py) a share of steps
    reuses the stock phrasing of the same motion, part and purpose on another appliance."""
    texts = [t.instruction for t in default_dataset.tasks()]
    assert len(set(texts)) >= 0.7 * len(texts)
    first_words = {t.split()[0].strip(",").lower() for t in texts}
    assert len(first_words) >= 15
    assert any(re.search(r"\bto (?!the\b)\w+", t) for t in texts)


def test_stock_phrasing_is_the_same_wherever_motion_part_and_purpose_are() -> None:
    words = {
        "tag": "press_in",
        "grasp": "push",
        "noun": "button",
        "position": "on the left",
        "object_name": "coffee dispenser",
        "purpose": "start brewing a new pot",
    }
    text = stock_instruction(**words)
    assert text == (
        "Press the button on the left of the coffee dispenser until it clicks to start "
        "brewing a new pot."
    )
    assert stock_instruction(**{**words, "purpose": "dispense hot coffee"}) != text


def test_part_class_operated_in_two_ways(default_dataset: Dataset) -> None:
    ways: dict[str, set[tuple[str, str]]] = {}
    for task in default_dataset.tasks():
        obj = default_dataset.objects[task.key.object_id]
        joint = obj.info["joints"][task.part.id]["type"]
        disp, _, toward = _motion(default_dataset, task)
        right = np.cross(-toward, [0.0, 0.0, 1.0])
        axis = ("right", "toward", "up")[
            int(np.argmax(np.abs([disp @ right, disp @ toward, disp[2]])))
        ]
        assert task.part.label is not None
        ways.setdefault(task.part.label, set()).add((joint, axis))
    assert max(len(v) for v in ways.values()) >= 3
    assert len({j for j, _ in ways["lever"]}) >= 2


# -- switches and validation ----------------------------------------------------------------------
def test_switches_drop_labels_colours_experts() -> None:
    config = SynthConfig(objects=5, with_labels=False, with_colours=False, with_experts=False)
    dataset = generate(config)
    parts = [p for o in dataset.objects.values() for p in o.parts.values()]
    assert all(p.label is None for p in parts)
    assert all(p.points.rgb is None for p in parts)
    assert dataset.demonstrations("expert") == []
    assert dataset.demonstrations("crowd")
    assert dataset.summary()["labelled_parts"] == 0


def test_switches_keep_geometry_and_crowd() -> None:
    full = generate(SynthConfig(objects=5))
    bare = generate(SynthConfig(objects=5, with_labels=False, with_colours=False))
    for oid, obj in full.objects.items():
        for pid, part in obj.parts.items():
            assert np.array_equal(part.points.xyz, bare.objects[oid].parts[pid].points.xyz)
        assert obj.crowd == bare.objects[oid].crowd


@pytest.mark.parametrize(
    "changes",
    [
        {"objects": 0},
        {"objects": -3},
        {"parts": 3, "objects": 5},
        {"parts": 30, "objects": 5},
        {"manuals": 2, "objects": 5},
        {"instructions": 4, "objects": 5, "manuals": 5},
        {"workers": 0},
        {"workers": 3, "crowd": 2000},
        {"folds": 0},
        {"folds": 7, "objects": 6},
        {"seed": -1},
        {"point_density": 0.0},
        {"point_density": float("nan")},
        {"objects": 2.5},
        {"with_labels": "yes"},
    ],
)
def test_config_bad_values_raise(changes: dict) -> None:
    with pytest.raises(ConfigError):
        SynthConfig(**changes)


def test_config_fields_have_help() -> None:
    for f in dataclasses.fields(SynthConfig):
        assert f.metadata.get("help"), f.name
    with pytest.raises(dataclasses.FrozenInstanceError):
        SynthConfig().seed = 2  # type: ignore[misc]
