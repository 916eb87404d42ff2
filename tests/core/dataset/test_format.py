import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from robobarista_core.dataset import (
    Dataset,
    Demonstration,
    Manual,
    ManualStep,
    ObjectRecord,
    Part,
    PointCloud,
    read_dataset,
    write_dataset,
)
from robobarista_core.errors import DatasetFormatError, RobobaristaError
from robobarista_core.trajectory_format import parse_trajectory
from tests.core.examples import EXAMPLE_DATASET as EXAMPLE

TRAJ = parse_trajectory(
    '"open"\n[0.0, -0.1, 0.02, 0, 0, 0, 1]\n"close"\n[0.0, 0.0, 0.02, 0, 0, 0, 1]\n'
)


def _rich_dataset() -> Dataset:
    """Labels, colours and no colours, two manuals, experts, workers and extra keys."""
    rng = np.random.default_rng(3)
    lever = Part(
        "part_1",
        PointCloud.make(rng.normal(0, 0.02, (50, 3)).round(5), rng.integers(0, 256, (50, 3))),
        label="lever",
    )
    knob = Part("part_2", PointCloud.make(rng.normal(0, 0.02, (30, 3)).round(5)))
    obj = ObjectRecord(
        id="obj012",
        parts={"part_1": lever, "part_2": knob},
        manuals=[
            Manual("manual_001", [ManualStep("part_1", 'Pull the "big" lever down.')]),
            Manual(
                "manual_002",
                [
                    ManualStep("part_2", "Turn the knob: clockwise, please."),
                    ManualStep("part_2", "Turn it back."),
                ],
            ),
        ],
        info={"kind": "espresso machine", "joints": {"part_1": {"type": "revolute"}}},
    )
    obj.crowd = [
        Demonstration(
            "aa00_1", "obj012", "part_1", TRAJ, worker_id="W0001", extra={"seconds": 41.5}
        ),
        Demonstration(
            "aa01_2", "obj012", "part_2", TRAJ, worker_id="W0002", manual_id="manual_002", step=1
        ),
    ]
    obj.expert = [
        Demonstration(
            "ex00_1", "obj012", "part_1", TRAJ, source="expert", manual_id="manual_001", step=0
        )
    ]
    return Dataset(objects={"obj012": obj}, folds={"obj012": 3})


def test_read_example_dataset_counts():
    dataset = read_dataset(EXAMPLE)
    summary = dataset.summary()
    assert summary["objects"] == 2
    assert summary["parts"] == 3
    assert summary["instructions"] == 3
    assert summary["crowd_demonstrations"] == 5
    assert summary["workers"] == 2
    assert summary["expert_demonstrations"] == 0
    assert summary["folds"] == {"1": 1, "4": 1}
    assert dataset.objects["obj002"].parts["part_1"].points.rgb is not None
    assert dataset.objects["obj005"].parts["part_1"].points.rgb is None


def test_example_dataset_write_read_is_equal_and_files_identical(tmp_path):
    dataset = read_dataset(EXAMPLE)
    out = write_dataset(dataset, tmp_path / "copy")
    assert read_dataset(out) == dataset
    for source in EXAMPLE.glob("obj*/pointcloud_*"):
        assert (out / source.relative_to(EXAMPLE)).read_text() == source.read_text()
    for source in EXAMPLE.glob("obj*/user_input/*_*"):
        assert (out / source.relative_to(EXAMPLE)).read_text() == source.read_text()


def test_rich_dataset_roundtrip_keeps_every_optional_feature(tmp_path):
    dataset = _rich_dataset()
    back = read_dataset(write_dataset(dataset, tmp_path / "d"))
    assert back == dataset
    obj = back.objects["obj012"]
    assert obj.parts["part_1"].label == "lever"
    assert obj.parts["part_2"].label is None
    assert obj.parts["part_2"].points.rgb is None
    assert obj.crowd[0].extra == {"seconds": 41.5}
    assert obj.info["kind"] == "espresso machine"


def test_tasks_pair_demonstrations_with_instructions():
    tasks = {str(t.key): t for t in _rich_dataset().tasks()}
    assert set(tasks) == {"obj012/manual_001#0", "obj012/manual_002#0", "obj012/manual_002#1"}
    assert [d.uuid for d in tasks["obj012/manual_001#0"].crowd] == ["aa00_1"]
    assert [d.uuid for d in tasks["obj012/manual_001#0"].expert] == ["ex00_1"]
    assert [d.uuid for d in tasks["obj012/manual_002#1"].crowd] == ["aa01_2"]
    assert tasks["obj012/manual_002#0"].crowd == ()


def test_missing_optional_files_are_absent_features(tmp_path):
    root = tmp_path / "d"
    shutil.copytree(EXAMPLE, root)
    (root / "folds.json").unlink()
    shutil.rmtree(root / "obj005" / "user_input")
    dataset = read_dataset(root)
    assert dataset.folds == {}
    assert dataset.objects["obj005"].crowd == []
    assert dataset.summary()["crowd_demonstrations"] == 3


def test_split_by_fold_is_disjoint():
    dataset = read_dataset(EXAMPLE)
    train, test = dataset.split(1)
    assert set(test.objects) == {"obj002"}
    assert set(train.objects) == {"obj005"}
    with pytest.raises(RobobaristaError, match="fold 3 holds no object"):
        dataset.split(3)


def _copy(tmp_path: Path) -> Path:
    root = tmp_path / "d"
    shutil.copytree(EXAMPLE, root)
    return root


@pytest.mark.parametrize(
    ("relative", "content", "line", "message"),
    [
        ("obj002/info.yaml", "parts: [part_1,\n  : x\n", None, "invalid YAML"),
        ("obj002/info.yaml", "name: x\n", 1, "'parts' key"),
        ("obj002/info.yaml", "parts: []\n", 1, "non-empty list"),
        ("obj002/info.yaml", "parts: [part_1, part_9]\n", 1, "no point cloud file"),
        ("obj002/info.yaml", "parts: [../etc]\n", 1, "plain name"),
        (
            "obj002/pointcloud_obj002_part_1",
            "0.1,0.2,0.3,1,2,3\n0.1,oops,0.3,1,2,3\n",
            2,
            "comma-separated numbers",
        ),
        (
            "obj002/pointcloud_obj002_part_1",
            "0.1,0.2,0.3,1,2,3\n0.1,0.2,0.3\n",
            2,
            "3 values where earlier lines have 6",
        ),
        (
            "obj002/pointcloud_obj002_part_1",
            "0.1,0.2,0.3,1,2,3\n0.1,0.2,0.3,1,2,300\n",
            2,
            "0..255",
        ),
        ("obj002/pointcloud_obj002_part_1", "0.1,0.2\n", 1, "x,y,z or x,y,z,r,g,b"),
        ("obj002/pointcloud_obj002_part_1", "", None, "empty point cloud"),
        (
            "obj002/manual_001.yaml",
            'steps:\n- [part_1, "ok"]\n- [part_5, "no"]\n',
            3,
            "unknown part 'part_5'",
        ),
        ("obj002/manual_001.yaml", "steps:\n- [part_1]\n", 2, "a step is"),
        (
            "obj002/user_input/entries.yaml",
            "entries:\n  0: {part: part_1, uuid: nofile_1}\n",
            2,
            "'nofile_1' is missing",
        ),
        (
            "obj002/user_input/entries.yaml",
            "entries:\n  0: {part: part_1, uuid: ../../x}\n",
            2,
            "plain name",
        ),
        (
            "obj002/user_input/entries.yaml",
            "entries:\n  0: {part: part_7, uuid: 3f1c09a2b7d64e15_1}\n",
            2,
            "info.yaml does not list",
        ),
        (
            "obj002/user_input/entries.yaml",
            "entries:\n  0: {uuid: 3f1c09a2b7d64e15_1}\n",
            2,
            "needs 'part' and 'uuid'",
        ),
        (
            "obj002/user_input/entries.yaml",
            "entries:\n  0: {part: part_1, uuid: 3f1c09a2b7d64e15_1,"
            " manual: manual_001, step: 1}\n",
            2,
            "not an instruction for part_1",
        ),
        ("obj002/user_input/3f1c09a2b7d64e15_1", '"open"\n[0, 0, 0, 0, 0, 0]\n', 2, "7 numbers"),
        ("folds.json", '{"obj002": 1,\n "obj005": "four"}', None, "whole number"),
        ("folds.json", '{"obj002": 1,', 1, "invalid JSON"),
        ("folds.json", '{"obj002": 1, "obj005": 4, "obj999": 1}', None, "'obj999', which has"),
    ],
)
def test_malformed_files_name_file_and_line(tmp_path, relative, content, line, message):
    root = _copy(tmp_path)
    (root / relative).write_text(content)
    with pytest.raises(DatasetFormatError, match=message) as info:
        read_dataset(root)
    assert info.value.path == root / relative
    if line is not None:
        assert info.value.line == line
        assert f"{relative}:{line}: " in str(info.value)


def test_read_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(DatasetFormatError, match="no such dataset folder"):
        read_dataset(tmp_path / "nope")


def test_write_refuses_non_empty_folder_and_leaves_it_alone(tmp_path):
    target = tmp_path / "d"
    target.mkdir()
    (target / "keep.txt").write_text("mine")
    with pytest.raises(RobobaristaError, match="not empty"):
        write_dataset(read_dataset(EXAMPLE), target)
    assert (target / "keep.txt").read_text() == "mine"


def test_write_failure_leaves_nothing_half_written(tmp_path):
    dataset = _rich_dataset()
    obj = dataset.objects["obj012"]
    obj.crowd.append(obj.crowd[0])  # duplicate uuid: fails after some files are written
    with pytest.raises(RobobaristaError, match="two crowd demonstrations named aa00_1"):
        write_dataset(dataset, tmp_path / "d")
    assert list(tmp_path.iterdir()) == []


def test_overwrite_replaces_folder_atomically(tmp_path):
    target = write_dataset(read_dataset(EXAMPLE), tmp_path / "d")
    write_dataset(_rich_dataset(), target, overwrite=True)
    assert set(read_dataset(target).objects) == {"obj012"}
    assert [p.name for p in tmp_path.iterdir()] == ["d"]


def test_folds_json_written_as_object_to_fold_map(tmp_path):
    target = write_dataset(_rich_dataset(), tmp_path / "d")
    assert json.loads((target / "folds.json").read_text()) == {"obj012": 3}
