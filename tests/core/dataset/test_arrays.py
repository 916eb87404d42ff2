"""The public crowd arrays → a dataset, on small arrays of the published layout.

Six pairs and twenty rows: pairs 2 and 3 have the same bag of words (their nine rows
are one run, four of pair 2 then five of pair 3, whose trajectories differ), pair 4
has no row, and the rows of pairs 0 and 1 change the gripper between two poses.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from robobarista_core.cli import main
from robobarista_core.dataset import read_dataset
from robobarista_core.dataset.arrays import (
    DEMO_BAGS_FILE,
    PAIR_BAGS_FILE,
    PAIR_GRIDS_FILE,
    TRAJECTORIES_FILE,
    ArraysConversion,
    CrowdArrays,
    SharedRun,
    dataset_from_arrays,
    read_arrays,
)
from robobarista_core.errors import RobobaristaError
from robobarista_core.learning.evaluation import cross_validate
from robobarista_core.learning.features import Vocabulary, occupancy_grid, tokenize
from robobarista_core.trajectory import GripperState

BAGS = [{3: 1, 17: 2}, {5: 1, 9: 1}, {12: 3}, {12: 3}, {40: 1, 41: 1}, {7: 2, 200: 1}]
ROWS_PER_PAIR = [3, 4, 4, 5, 0, 4]
#: (start, end) of the straight paths of each pair's rows, metres.
PATHS = {
    0: ((0.08, 0.0, 0.06), (0.0, 0.0, 0.0)),
    1: ((0.0, 0.08, 0.06), (0.0, 0.01, 0.0)),
    2: ((0.10, 0.0, 0.05), (0.01, 0.0, 0.0)),
    3: ((-0.05, 0.10, 0.10), (0.0, 0.02, 0.0)),
    5: ((0.0, -0.08, 0.05), (0.0, 0.0, 0.01)),
}
QUARTER_TURN_Z = (0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5))
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _bag(words: dict[int, int]) -> np.ndarray:
    bag = np.zeros(250)
    for k, count in words.items():
        bag[k] = count
    return bag


def _row(pair: int, n: int, gripper: list[int]) -> np.ndarray:
    start, end = (np.array(v) for v in PATHS[pair])
    steps = np.linspace(0.0, 1.0, 15)[:, None]
    translations = start + steps * (end - start) + 0.001 * n
    q = QUARTER_TURN_Z if pair == 3 else IDENTITY
    waypoints = np.zeros((15, 10))
    waypoints[np.arange(15), gripper] = 1.0
    waypoints[:, 3:6] = translations
    waypoints[:, 6:] = q
    return waypoints.ravel()


def _gripper(pair: int, n: int) -> list[int]:
    """Pair 0: open, closed from waypoint 7; pair 1: open, holding from waypoint 10."""
    if pair == 0:
        return [0] * 7 + [1] * 8
    if pair == 1:
        return [0] * 10 + [2] * 5
    return [0] * 15


def small_arrays() -> CrowdArrays:
    rng = np.random.default_rng(7)
    grids = np.zeros((6, 10, 10, 10))
    for p in range(6):
        cells = rng.integers(0, 10, size=(6, 3))
        grids[p, cells[:, 0], cells[:, 1], cells[:, 2]] = rng.uniform(0.05, 2.0, size=6)
        grids[p, 5, 5, 5] = 2.0
    rows, bags = [], []
    for p, count in enumerate(ROWS_PER_PAIR):
        for n in range(count):
            rows.append(_row(p, n, _gripper(p, n)))
            bags.append(_bag(BAGS[p]))
    return CrowdArrays(
        pair_bags=np.stack([_bag(b) for b in BAGS]),
        pair_grids=grids.reshape(6, 1000),
        demo_bags=np.stack(bags),
        demo_rows=np.stack(rows),
    )


def _replaced(**arrays: np.ndarray) -> CrowdArrays:
    return dataclasses.replace(small_arrays(), **arrays)


def _save(arrays: CrowdArrays, folder: Path, **replace: np.ndarray) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    files = {
        PAIR_BAGS_FILE: arrays.pair_bags,
        PAIR_GRIDS_FILE: arrays.pair_grids,
        DEMO_BAGS_FILE: arrays.demo_bags,
        TRAJECTORIES_FILE: arrays.demo_rows,
    }
    for name, array in files.items():
        np.save(folder / name, replace.get(name, array))
    return folder


@pytest.fixture(scope="module")
def conversion() -> ArraysConversion:
    return dataset_from_arrays(small_arrays(), pairs_per_object=2, folds=3)


def test_arrays_objects_are_consecutive_pairs_with_a_part_and_manual_each(conversion):
    dataset = conversion.dataset
    assert list(dataset.objects) == ["obj001", "obj002", "obj003"]
    for j, obj in enumerate(dataset.objects.values()):
        assert list(obj.parts) == ["part_1", "part_2"]
        assert [m.id for m in obj.manuals] == ["manual_001", "manual_002"]
        assert [[s.part_id for s in m.steps] for m in obj.manuals] == [["part_1"], ["part_2"]]
        assert obj.info["array_pairs"] == [2 * j, 2 * j + 1]
    assert len(dataset.tasks()) == 6


def test_arrays_instructions_are_pseudo_words_that_give_back_the_bags(conversion):
    tasks = conversion.dataset.tasks()
    assert tasks[0].instruction == "w003 w017 w017"
    assert tokenize(tasks[5].instruction) == ["w007", "w007", "w200"]
    vocabulary = Vocabulary.fit(t.instruction for t in tasks)
    for task, words in zip(tasks, BAGS, strict=True):
        encoded = vocabulary.encode(task.instruction)
        assert {int(vocabulary.words[k][1:]): int(v) for k, v in enumerate(encoded) if v} == words


def test_arrays_folds_are_contiguous_near_equal_and_object_disjoint():
    dataset = dataset_from_arrays(small_arrays(), pairs_per_object=1, folds=4).dataset
    folds = [dataset.folds[oid] for oid in dataset.objects]
    assert folds == [1, 1, 2, 3, 3, 4]  # object j of 6 in fold floor(j·4/6) + 1
    for fold in dataset.fold_ids:
        train, test = dataset.split(fold)
        assert not set(train.objects) & set(test.objects)


def test_arrays_shuffled_folds_deal_the_objects_in_a_seeded_order():
    """--shuffle-folds: the same fold sizes, objects dealt in a random order of the seed
    (the same order for the same seed), the objects themselves unchanged."""
    contiguous = dataset_from_arrays(small_arrays(), pairs_per_object=1, folds=3).dataset
    dealt = [
        dataset_from_arrays(
            small_arrays(), pairs_per_object=1, folds=3, shuffle_seed=seed
        ).dataset.folds
        for seed in (0, 0, 1)
    ]
    assert dealt[0] == dealt[1]
    orders = {tuple(d[oid] for oid in contiguous.objects) for d in dealt}
    contiguous_order = tuple(contiguous.folds[oid] for oid in contiguous.objects)
    assert any(order != contiguous_order for order in orders)  # not the contiguous blocks
    for folds in dealt:
        assert sorted(folds.values()) == sorted(contiguous.folds.values())  # same sizes


def test_arrays_every_demonstration_belongs_to_its_pair(conversion):
    expected = np.repeat(np.arange(6), ROWS_PER_PAIR)
    np.testing.assert_array_equal(conversion.pair_of_row, expected)
    tasks = conversion.dataset.tasks()
    for pair, task in enumerate(tasks):
        rows = [int(d.uuid.removeprefix("row")) for d in task.crowd]
        assert rows == np.flatnonzero(expected == pair).tolist()
    assert conversion.pairs_without_demonstrations == (4,)
    assert tasks[4].crowd == ()
    assert conversion.pair_tasks[4] == "obj003/manual_001#0"


def test_arrays_shared_run_is_split_where_the_trajectories_say(conversion):
    assert conversion.shared_runs == (SharedRun(pairs=(2, 3), first_row=7, sizes=(4, 5)),)
    summary = conversion.summary()
    assert summary["shared_runs"] == [{"pairs": [2, 3], "first_row": 7, "split": [4, 5]}]
    assert summary["tasks_without_demonstrations"] == [{"pair": 4, "task": "obj003/manual_001#0"}]


def test_arrays_gripper_change_between_two_poses_holds_the_first(conversion):
    row = small_arrays().demo_rows[0].reshape(15, 10)
    trajectory = conversion.dataset.tasks()[0].crowd[0].trajectory
    assert len(trajectory) == 16
    assert trajectory.gripper[:7].tolist() == [GripperState.OPEN] * 7
    assert trajectory.gripper[7:].tolist() == [GripperState.CLOSED] * 9
    np.testing.assert_array_equal(trajectory.translations[7], row[6, 3:6])  # held pose
    np.testing.assert_array_equal(trajectory.translations[8], row[7, 3:6])
    holding = conversion.dataset.tasks()[1].crowd[0].trajectory
    assert holding.gripper.tolist() == [0] * 10 + [2] * 6


def test_arrays_quaternions_are_normalised():
    arrays = small_arrays()
    rows = arrays.demo_rows.copy()
    rows[0].reshape(15, 10)[3, 6:] *= 1.004
    converted = dataset_from_arrays(_replaced(demo_rows=rows), folds=3)
    trajectory = converted.dataset.tasks()[0].crowd[0].trajectory
    np.testing.assert_allclose(np.linalg.norm(trajectory.rotations, axis=1), 1.0, atol=1e-12)


def test_arrays_grid_is_carried_exactly_and_points_fill_its_cells(conversion):
    grids = small_arrays().pair_grids
    for pair, task in enumerate(conversion.dataset.tasks()):
        cloud = task.part.points
        assert cloud.grid is not None and cloud.grid.cell_m == 0.025
        np.testing.assert_array_equal(cloud.grid.values.ravel(), grids[pair])
        assert cloud.rgb is None
        support = occupancy_grid(cloud.xyz, 10, 0.025)
        np.testing.assert_array_equal(support, (grids[pair] > 0).astype(float))
        # the grid's largest cell holds 4³ points, a cell of an eighth of it 2³ or so
        assert len(cloud) >= 64


def test_arrays_dataset_writes_and_reads_back_equal(conversion, tmp_path):
    from robobarista_core.dataset import write_dataset

    write_dataset(conversion.dataset, tmp_path / "d")
    assert read_dataset(tmp_path / "d") == conversion.dataset


def test_arrays_evaluation_skips_the_task_without_demonstrations(conversion):
    result = cross_validate(conversion.dataset, ["chance"], truth="consensus", jobs=1)
    scored = result.tasks["chance"]
    assert len(scored) == 5
    assert "obj003/manual_001#0" not in {t.task for t in scored}


# -- the command ------------------------------------------------------------------------------
def test_cli_dataset_from_arrays_writes_the_dataset_and_prints_the_choices(tmp_path, capsys):
    folder = _save(small_arrays(), tmp_path / "arrays")
    out = tmp_path / "dataset"
    code = main(
        ["dataset-from-arrays", str(folder), str(out), "--pairs-per-object", "1", "--folds", "3"]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["objects"] == 6
    assert summary["tasks"] == 6
    assert summary["crowd_demonstrations"] == 20
    assert summary["tasks_without_demonstrations"] == [{"pair": 4, "task": "obj005/manual_001#0"}]
    assert summary["shared_runs"][0]["split"] == [4, 5]
    assert summary["folds"] == {str(f): {"objects": 2, "tasks": 2} for f in (1, 2, 3)}
    dataset = read_dataset(out)
    assert json.loads((out / "folds.json").read_text()) == dataset.folds
    assert (out / "obj001" / "grid_obj001_part_1.npy").is_file()
    assert dataset == dataset_from_arrays(small_arrays(), pairs_per_object=1, folds=3).dataset
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arrays", "dataset"]  # no staging


def test_cli_dataset_from_arrays_refuses_a_non_empty_out_dir(tmp_path, capsys):
    folder = _save(small_arrays(), tmp_path / "arrays")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "keep.txt").write_text("mine")
    assert main(["dataset-from-arrays", str(folder), str(tmp_path / "out"), "--folds", "3"]) == 2
    assert "exists and is not empty" in capsys.readouterr().err
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["keep.txt"]


def test_cli_dataset_from_arrays_wrong_shape_exits_2_naming_file_and_shapes(tmp_path, capsys):
    arrays = small_arrays()
    folder = _save(arrays, tmp_path / "arrays", **{PAIR_GRIDS_FILE: arrays.pair_grids[:, :999]})
    out = tmp_path / "dataset"
    assert main(["dataset-from-arrays", str(folder), str(out), "--folds", "3"]) == 2
    err = capsys.readouterr().err
    assert f"{folder / PAIR_GRIDS_FILE}: expected shape (6, 1000) float" in err
    assert "found (6, 999) float64" in err
    assert not out.exists()


def test_cli_dataset_from_arrays_too_many_folds_exits_2(tmp_path, capsys):
    folder = _save(small_arrays(), tmp_path / "arrays")
    assert main(["dataset-from-arrays", str(folder), str(tmp_path / "d")]) == 2  # 5 folds
    assert "folds must be 2..3" in capsys.readouterr().err


# -- refusals -----------------------------------------------------------------------------------
def test_read_arrays_missing_file_is_named(tmp_path):
    folder = _save(small_arrays(), tmp_path / "arrays")
    (folder / TRAJECTORIES_FILE).unlink()
    with pytest.raises(RobobaristaError, match=f"{TRAJECTORIES_FILE}: no such file"):
        read_arrays(folder)


def test_read_arrays_rows_of_another_count_name_both_files(tmp_path):
    arrays = small_arrays()
    folder = _save(arrays, tmp_path / "a", **{TRAJECTORIES_FILE: arrays.demo_rows[:19]})
    with pytest.raises(RobobaristaError) as error:
        read_arrays(folder)
    message = str(error.value)
    assert f"{TRAJECTORIES_FILE}: expected shape (20, 150) float" in message
    assert f"one row per row of {DEMO_BAGS_FILE}" in message
    assert "found (19, 150) float64" in message


def test_read_arrays_nan_names_file_and_row(tmp_path):
    arrays = small_arrays()
    rows = arrays.demo_rows.copy()
    rows[11, 40] = np.nan
    folder = _save(arrays, tmp_path / "a", **{TRAJECTORIES_FILE: rows})
    with pytest.raises(RobobaristaError, match=f"{TRAJECTORIES_FILE}: row 11 holds NaN"):
        read_arrays(folder)


def test_read_arrays_refuses_fractional_counts_and_object_arrays(tmp_path):
    arrays = small_arrays()
    bags = arrays.pair_bags.copy()
    bags[2, 12] = 2.5
    folder = _save(arrays, tmp_path / "a", **{PAIR_BAGS_FILE: bags})
    with pytest.raises(RobobaristaError, match=rf"{PAIR_BAGS_FILE}: row 2, word 12: a count"):
        read_arrays(folder)
    np.save(folder / PAIR_BAGS_FILE, np.array(["a", "b"]))
    with pytest.raises(RobobaristaError, match=r"expected float values .* found \(2,\) <U1"):
        read_arrays(folder)


def test_arrays_rows_that_do_not_follow_the_pairs_are_refused():
    arrays = small_arrays()
    bags = arrays.demo_bags.copy()
    bags[[1, 10]] = bags[[10, 1]]  # a row of pair 2 among those of pair 0
    with pytest.raises(RobobaristaError) as error:
        dataset_from_arrays(_replaced(demo_bags=bags), folds=3)
    message = str(error.value)
    assert f"{DEMO_BAGS_FILE} row" in message
    assert "the rows must follow the pairs in order" in message


def test_arrays_gripper_not_one_hot_names_row_and_waypoint():
    arrays = small_arrays()
    rows = arrays.demo_rows.copy()
    rows[5].reshape(15, 10)[2, :3] = (0.0, 0.5, 0.5)
    with pytest.raises(
        RobobaristaError,
        match=rf"{TRAJECTORIES_FILE} row 5, waypoint 2: gripper \[0.0, 0.5, 0.5\] is not one-hot",
    ):
        dataset_from_arrays(_replaced(demo_rows=rows), folds=3)


def test_arrays_quaternion_far_from_unit_names_row_and_waypoint():
    arrays = small_arrays()
    rows = arrays.demo_rows.copy()
    rows[8].reshape(15, 10)[4, 6:] *= 1.5
    with pytest.raises(
        RobobaristaError, match=rf"{TRAJECTORIES_FILE} row 8, waypoint 4: quaternion .* norm 1.5"
    ):
        dataset_from_arrays(_replaced(demo_rows=rows), folds=3)


def test_arrays_empty_grid_is_refused(tmp_path):
    arrays = small_arrays()
    grids = arrays.pair_grids.copy()
    grids[3] = 0.0
    folder = _save(arrays, tmp_path / "a", **{PAIR_GRIDS_FILE: grids})
    with pytest.raises(RobobaristaError, match=rf"{PAIR_GRIDS_FILE}: row 3: a grid"):
        read_arrays(folder)
