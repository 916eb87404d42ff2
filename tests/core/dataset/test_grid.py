"""A part's occupancy grid: the model, its resampling, and its file in the dataset format."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from robobarista_core.dataset import (
    Dataset,
    Manual,
    ManualStep,
    ObjectRecord,
    OccupancyGrid,
    Part,
    PointCloud,
    read_dataset,
    write_dataset,
)
from robobarista_core.errors import DatasetFormatError, RobobaristaError


def _grid(seed: int = 0, cell_m: float = 0.025) -> OccupancyGrid:
    rng = np.random.default_rng(seed)
    values = np.where(rng.random((10, 10, 10)) < 0.1, rng.random((10, 10, 10)) * 2.0, 0.0)
    return OccupancyGrid.make(values, cell_m)


def _dataset(*grids: OccupancyGrid | None) -> Dataset:
    parts = {
        f"part_{k}": Part(f"part_{k}", PointCloud.make([[0.0, 0.0, 0.01 * k]], grid=grid))
        for k, grid in enumerate(grids, start=1)
    }
    obj = ObjectRecord(
        id="obj007",
        parts=parts,
        manuals=[Manual("manual_001", [ManualStep(pid, "w003 w004") for pid in parts])],
    )
    return Dataset(objects={"obj007": obj}, folds={"obj007": 1})


def test_grid_resample_takes_the_cell_that_holds_each_centre_scaled_to_max_1():
    values = np.zeros((10, 10, 10))
    values[5, 5, 5] = 2.0  # x, y, z in [0, 2.5) cm
    values[4, 5, 5] = 0.5  # x in [-2.5, 0) cm
    values[7, 7, 7] = 1.5  # x, y, z in [5, 7.5) cm
    values[0, 0, 0] = 1.0  # x, y, z in [-12.5, -10) cm
    grid = OccupancyGrid.make(values, 0.025)
    np.testing.assert_array_equal(grid.resample(10, 0.025), values.ravel() / 2.0)
    fine = grid.resample(10, 0.01).reshape(10, 10, 10)
    # 1 cm cells centred at x = -4.5 .. 4.5 cm: 0.5 and 1.5 cm lie in source cell 5;
    # 2.5 cm in cell 6; -2.5, -1.5, -0.5 cm in cell 4; -3.5 cm in cell 3.
    np.testing.assert_array_equal(fine[:, 5, 5], [0, 0, 0.25, 0.25, 0.25, 1, 1, 0, 0, 0])
    assert fine[5, 7, 5] == 0.0 and fine[5, 6, 6] == 1.0
    # 10 cm cells centred at ±5, ±15 cm: 5 cm lies in cell 7, -15 cm outside (not clamped)
    wide = grid.resample(4, 0.1).reshape(4, 4, 4)
    assert wide[2, 2, 2] == 0.75
    assert wide[0, 0, 0] == 0.0
    assert wide.sum() == 0.75


def test_grid_values_are_read_only_copies():
    raw = np.ones((2, 2, 2))
    grid = OccupancyGrid.make(raw, 0.01)
    raw[0, 0, 0] = 5.0
    assert grid.values[0, 0, 0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        grid.values[0, 0, 0] = 3.0


@pytest.mark.parametrize(
    ("values", "cell_m", "message"),
    [
        (np.ones((2, 2, 3)), 0.01, "a cube"),
        (np.ones((4, 4)), 0.01, "a cube"),
        (np.full((2, 2, 2), np.nan), 0.01, "NaN"),
        (-np.ones((2, 2, 2)), 0.01, "non-negative"),
        (np.ones((2, 2, 2)), 0.0, "positive length"),
    ],
)
def test_grid_make_refuses_what_is_no_grid(values, cell_m, message):
    with pytest.raises(RobobaristaError, match=message):
        OccupancyGrid.make(values, cell_m)


def test_point_cloud_equality_compares_grids():
    xyz = [[0.0, 0.0, 0.0]]
    assert PointCloud.make(xyz, grid=_grid(1)) == PointCloud.make(xyz, grid=_grid(1))
    assert PointCloud.make(xyz, grid=_grid(1)) != PointCloud.make(xyz, grid=_grid(2))
    assert PointCloud.make(xyz, grid=_grid(1)) != PointCloud.make(xyz)
    assert PointCloud.make(xyz) != PointCloud.make(xyz, grid=_grid(1))
    assert PointCloud.make(xyz, grid=_grid(1)) != PointCloud.make(xyz, grid=_grid(1, 0.01))
    assert PointCloud.make(xyz) == PointCloud.make(xyz)


def test_grid_write_read_round_trip_is_exact(tmp_path):
    dataset = _dataset(_grid(3), None)
    write_dataset(dataset, tmp_path / "d")
    folder = tmp_path / "d" / "obj007"
    assert yaml.safe_load((folder / "info.yaml").read_text())["grid_cell_m"] == 0.025
    stored = np.load(folder / "grid_obj007_part_1.npy")
    assert stored.dtype == np.float64 and stored.shape == (10, 10, 10)
    assert not (folder / "grid_obj007_part_2.npy").exists()
    back = read_dataset(tmp_path / "d")
    assert back == dataset
    grid = back.objects["obj007"].parts["part_1"].points.grid
    assert grid is not None and grid.values.tobytes() == _grid(3).values.tobytes()
    assert back.objects["obj007"].parts["part_2"].points.grid is None
    assert "grid_cell_m" not in back.objects["obj007"].info


def test_grid_write_refuses_two_cell_sizes_in_one_object(tmp_path):
    with pytest.raises(
        RobobaristaError, match=r"obj007: its parts' grids have cells of 0.01, 0.025"
    ):
        write_dataset(_dataset(_grid(1), _grid(2, 0.01)), tmp_path / "d")
    assert not (tmp_path / "d").exists()


def _written(tmp_path):
    write_dataset(_dataset(_grid(3)), tmp_path / "d")
    return tmp_path / "d" / "obj007" / "grid_obj007_part_1.npy"


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"0.0, 1.0\n", "not a numpy .npy array"),
        (np.ones((10, 10)), r"expected a cube of shape \(n, n, n\), found shape \(10, 10\)"),
        (-np.ones((3, 3, 3)), "non-negative"),
        (np.array([["a"]]), "expected float64 values, found dtype <U1"),
    ],
)
def test_malformed_grid_file_is_an_error_naming_it(tmp_path, content, message):
    path = _written(tmp_path)
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        np.save(path, content)
    with pytest.raises(DatasetFormatError, match=message) as error:
        read_dataset(tmp_path / "d")
    assert error.value.path == path


def test_grid_file_of_an_npz_archive_is_refused(tmp_path):
    path = _written(tmp_path)
    with path.open("wb") as handle:
        np.savez(handle, grid=np.ones((2, 2, 2)))
    with pytest.raises(DatasetFormatError, match=r"found an \.npz archive") as error:
        read_dataset(tmp_path / "d")
    assert error.value.path == path


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("", "grid_obj007_part_1.npy exists but there is no 'grid_cell_m'"),
        ("grid_cell_m: -0.01\n", "'grid_cell_m' must be a positive length in metres, got -0.01"),
        ("grid_cell_m: big\n", "'grid_cell_m' must be a positive length in metres, got 'big'"),
    ],
)
def test_grid_cell_size_missing_or_bad_names_info_yaml(tmp_path, line, message):
    _written(tmp_path)
    info = tmp_path / "d" / "obj007" / "info.yaml"
    kept = [raw for raw in info.read_text().splitlines(keepends=True) if "grid_cell_m" not in raw]
    info.write_text("".join(kept) + line)
    with pytest.raises(DatasetFormatError, match=message) as error:
        read_dataset(tmp_path / "d")
    assert error.value.path == info


def test_object_info_may_not_hold_the_grid_cell_size(tmp_path):
    dataset = _dataset(_grid(1))
    dataset.objects["obj007"].info["grid_cell_m"] = 0.01
    with pytest.raises(RobobaristaError, match="info may not hold grid_cell_m"):
        write_dataset(dataset, tmp_path / "d")
