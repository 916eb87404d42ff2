"""The scene extension of the folder format: the scene PLY, part poses, the appliance keys."""

from __future__ import annotations

import copy
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from robobarista_core.dataset import (
    Dataset,
    Manual,
    ManualStep,
    ObjectRecord,
    Part,
    PointCloud,
    read_dataset,
    write_dataset,
)
from robobarista_core.dataset.appliance import object_appliance_model
from robobarista_core.dataset.model import Scene
from robobarista_core.dataset.ply import SCENE_COMMENT, ply_bytes, read_ply
from robobarista_core.errors import DatasetFormatError, RobobaristaError
from robobarista_core.part_frame import PartFrame, part_frame_from_points
from robobarista_core.synth import SynthConfig, generate
from tests.core.examples import EXAMPLE_DATASET as EXAMPLE


def _scene_object(rgb: bool = True) -> ObjectRecord:
    """A made-up object: 40 scene points (float32 values), two parts of 10 and 6."""
    rng = np.random.default_rng(7)
    xyz = (rng.normal(0, 0.1, (40, 3)) + [1.0, 0.2, -0.4]).astype(np.float32).astype(np.float64)
    colours = rng.integers(0, 256, (40, 3)) if rgb else None
    cloud = PointCloud.make(xyz, colours)
    members = {"part_1": np.arange(3, 13), "part_2": np.array([20, 22, 25, 30, 31, 39])}
    parts, poses = {}, {}
    for pid, idx in members.items():
        frame = part_frame_from_points(xyz[idx])
        pose = {
            "origin": frame.origin_array.round(6).tolist(),
            "rotation": frame.matrix.round(6).tolist(),
        }
        local = frame.points_to_part(xyz[idx]).round(5)
        parts[pid] = Part(pid, PointCloud.make(local, None if colours is None else colours[idx]))
        poses[pid] = pose
    return ObjectRecord(
        id="obj003",
        parts=parts,
        manuals=[Manual("manual_001", [ManualStep("part_1", "Push the lever down.")])],
        info={"kind": "toaster", "part_poses": poses},
        scene=Scene.make(cloud, members),
    )


def _write(tmp_path: Path, obj: ObjectRecord | None = None) -> Path:
    obj = obj or _scene_object()
    return write_dataset(Dataset(objects={obj.id: obj}, folds={obj.id: 2}), tmp_path / "d")


def _write_ascii_ply(path: Path, n: int, body: str, properties: str = "") -> Path:
    """An ascii PLY of ``n`` vertices: float x, y, z, then the ``properties`` lines; its
    header holds 7 lines and one for each property."""
    path.write_text(
        f"ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\n"
        f"property float z\n{properties}end_header\n{body}"
    )
    return path


@pytest.fixture(scope="module")
def synthetic() -> Dataset:
    return generate(SynthConfig(objects=5, seed=11))


# -- round trips ---------------------------------------------------------------------------
def test_scene_round_trip_is_exact(tmp_path: Path) -> None:
    obj = _scene_object()
    root = _write(tmp_path, obj)
    back = read_dataset(root).objects["obj003"]
    assert back == obj
    assert back.scene == obj.scene
    info = yaml.safe_load((root / "obj003" / "info.yaml").read_text())
    assert info["scene"] == {"file": "scene_obj003.ply", "frame": "world_z_up"}
    assert "scene" not in back.info


def test_scene_file_is_documented_binary_ply(tmp_path: Path) -> None:
    root = _write(tmp_path)
    data = (root / "obj003" / "scene_obj003.ply").read_bytes()
    header = data[: data.index(b"end_header\n") + len(b"end_header\n")].decode("ascii")
    assert header.splitlines() == [
        "ply",
        "format binary_little_endian 1.0",
        "comment Robobarista scene: world frame, z up, metres",
        "element vertex 40",
        "property float x",
        "property float y",
        "property float z",
        "property uchar red",
        "property uchar green",
        "property uchar blue",
        "property uchar part",
        "end_header",
    ]
    assert len(data) == len(header) + 40 * 16
    ply = read_ply(root / "obj003" / "scene_obj003.ply")
    assert ply.part is not None and ply.part[3] == 1 and ply.part[20] == 2 and ply.part[0] == 0


def test_generated_scenes_write_read_equal(synthetic: Dataset, tmp_path: Path) -> None:
    root = write_dataset(synthetic, tmp_path / "synth")
    back = read_dataset(root)
    assert back == synthetic
    for oid, obj in back.objects.items():
        assert obj.scene is not None and obj.scene == synthetic.objects[oid].scene
    again = write_dataset(back, tmp_path / "again")
    for path in root.rglob("*"):
        if path.is_file():
            assert (again / path.relative_to(root)).read_bytes() == path.read_bytes(), path


def test_old_format_dataset_reads_and_writes_unchanged(tmp_path: Path) -> None:
    dataset = read_dataset(EXAMPLE)
    assert all(obj.scene is None for obj in dataset.objects.values())
    out = write_dataset(dataset, tmp_path / "copy")
    assert not list(out.rglob("*.ply"))
    for source in EXAMPLE.rglob("*"):
        if source.is_file() and source.name != "README.md":
            assert (out / source.relative_to(EXAMPLE)).read_text() == source.read_text(), source


def test_scene_without_colours_round_trips(tmp_path: Path) -> None:
    obj = _scene_object(rgb=False)
    back = read_dataset(_write(tmp_path, obj)).objects["obj003"]
    assert back.scene is not None and back.scene.points.rgb is None
    assert back == obj


def test_double_coordinates_are_kept_exactly(tmp_path: Path) -> None:
    xyz = np.array([[0.1, 0.2, 0.3], [1.0 / 3, 2.0, 1e-9]])
    path = tmp_path / "s.ply"
    path.write_bytes(ply_bytes(xyz, None, np.array([0, 1])))
    assert b"property double x" in path.read_bytes()
    assert np.array_equal(read_ply(path).xyz, xyz)


def test_ascii_and_big_endian_ply_read_the_same(tmp_path: Path) -> None:
    ascii_path = _write_ascii_ply(
        tmp_path / "a.ply",
        2,
        "0.5 1 2 0 1\n\n-1 0.25 3 1 0\n",
        "property float nx\nproperty uchar part\n",
    )
    ascii_ply = read_ply(ascii_path)
    assert ascii_ply.xyz.tolist() == [[0.5, 1.0, 2.0], [-1.0, 0.25, 3.0]]
    assert ascii_ply.part is not None and ascii_ply.part.tolist() == [1, 0]
    big = tmp_path / "b.ply"
    table = np.array(
        [(0.5, 1, 2, 1), (-1, 0.25, 3, 0)],
        dtype=[("x", ">f4"), ("y", ">f4"), ("z", ">f4"), ("part", ">u2")],
    )
    big.write_bytes(
        b"ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
        b"property float z\nproperty ushort part\nend_header\n" + table.tobytes()
    )
    assert np.array_equal(read_ply(big).xyz, ascii_ply.xyz)
    big_part = read_ply(big).part
    assert big_part is not None and big_part.tolist() == [1, 0]


# -- the on-disk bytes --------------------------------------------------------------------------
#: Scene files written by the scene writer from before it was folded into
#: robobarista_core.pointcloud_io (robobarista_core/dataset/ply.py at commit 1b3ac9f): they pin
#: the on-disk format byte for byte. Regenerate them only for a deliberate change of the
#: format, with:  python -m tests.core.dataset.test_scene_format
GOLDEN = Path(__file__).parent / "golden"


def _golden_scenes() -> dict[str, tuple[np.ndarray, np.ndarray | None, np.ndarray]]:
    """File name -> (xyz, rgb, part): float32-exact coordinates with colours and a uchar
    part; coordinates that need doubles, no colours and a part over 255 (ushort)."""
    xyz32 = np.array(
        [[0.5, -1.25, 2.0], [0.1, 0.2, 0.3], [-3.0, 0.0, 1e-3], [7.75, -0.0625, 4.5]],
        dtype=np.float32,
    ).astype(np.float64)
    rgb = np.array([[255, 0, 10], [1, 2, 3], [128, 64, 32], [0, 0, 0]], dtype=np.uint8)
    xyz64 = np.array([[0.1, 0.2, 0.3], [1.0 / 3, 2.0, 1e-9], [-5.5, 0.0, 2.25]])
    return {
        "scene_float_rgb_uchar_part.ply": (xyz32, rgb, np.array([0, 1, 2, 1])),
        "scene_double_ushort_part.ply": (xyz64, None, np.array([0, 300, 7])),
    }


def test_scene_file_bytes_equal_the_golden_files() -> None:
    for name, (xyz, rgb, part) in _golden_scenes().items():
        golden = GOLDEN / name
        assert ply_bytes(xyz, rgb, part, comment=SCENE_COMMENT) == golden.read_bytes(), name
        back = read_ply(golden)
        assert np.array_equal(back.xyz, xyz), name
        assert back.part is not None and back.part.tolist() == part.tolist(), name
        if rgb is None:
            assert back.rgb is None, name
        else:
            assert back.rgb is not None and np.array_equal(back.rgb, rgb), name


# -- malformed scenes -------------------------------------------------------------------------
def _edit_info(root: Path, change) -> Path:
    path = root / "obj003" / "info.yaml"
    info = yaml.safe_load(path.read_text())
    change(info)
    path.write_text(yaml.safe_dump(info, sort_keys=False))
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda i: i.update(scene="scene_obj003.ply"), "'scene' must be"),
        (lambda i: i["scene"].update(frame="sensor"), "frame must be 'world_z_up'"),
        (lambda i: i["scene"].update(file="nope.ply"), "scene file 'nope.ply' is missing"),
        (lambda i: i["scene"].update(file="../obj003.ply"), "plain name"),
        (lambda i: i.pop("part_poses"), "part_poses must be a mapping"),
        (lambda i: i["part_poses"].pop("part_2"), "part_poses has no entry for part_2"),
        (
            lambda i: i["part_poses"]["part_1"].update(rotation=[[2, 0, 0]] * 3),
            "part_poses.part_1.rotation",
        ),
    ],
)
def test_malformed_scene_entries_name_info_yaml_and_line(
    tmp_path: Path, change, message: str
) -> None:
    root = _write(tmp_path)
    path = _edit_info(root, change)
    with pytest.raises(DatasetFormatError, match=message) as error:
        read_dataset(root)
    assert error.value.path == path
    assert error.value.line is not None


def test_malformed_ply_names_the_file(tmp_path: Path) -> None:
    root = _write(tmp_path)
    ply = root / "obj003" / "scene_obj003.ply"
    data = ply.read_bytes()
    cases = [  # (content, message, header line or None)
        (data[:-5], "vertex 39, byte 884: the header declares 40 'vertex' records", None),
        (
            data.replace(b"property uchar part\n", b"property list uchar int part\n"),
            "vertex property 'part' is a list; vertex properties must be scalars",
            4,  # the element line
        ),
        (
            data.replace(b"format binary_little_endian", b"format binary_middle_endian"),
            "the format is ascii, binary_little_endian or binary_big_endian",
            2,
        ),
        (data.replace(b"property float z\n", b"property float w\n"), "no 'z' property", 4),
        (b"not a ply", "not a PLY file", 1),
    ]
    for content, message, line in cases:
        ply.write_bytes(content)
        with pytest.raises(DatasetFormatError, match=message) as error:
            read_dataset(root)
        assert error.value.path == ply
        assert error.value.line == line, message


def test_scene_vertex_with_a_non_finite_coordinate_is_an_error(tmp_path: Path) -> None:
    """A scene file holds exactly its points: a NaN vertex is refused, not dropped."""
    xyz = np.array([[0.0, 0.0, 0.0], [1.0, np.nan, 2.0], [0.5, 0.5, 0.5]])
    path = tmp_path / "s.ply"
    path.write_bytes(ply_bytes(xyz, None, np.array([0, 1, 1])))
    with pytest.raises(DatasetFormatError, match="vertex 1: a NaN or infinite coordinate") as error:
        read_ply(path)
    assert error.value.path == path and error.value.line is None
    _write_ascii_ply(path, 2, "0 0 0\n\n1 inf 0\n")
    with pytest.raises(DatasetFormatError, match="a NaN or infinite coordinate") as error:
        read_ply(path)
    assert error.value.line == 10


def test_ply_part_that_is_not_a_whole_number_names_the_vertex(tmp_path: Path) -> None:
    path = tmp_path / "s.ply"
    for part_type, value in (("float", "1.5"), ("int", "-2")):
        _write_ascii_ply(path, 2, f"0 0 0 1\n0 0 1 {value}\n", f"property {part_type} part\n")
        with pytest.raises(DatasetFormatError, match="vertex 1: 'part' must be a whole number"):
            read_ply(path)
    _write_ascii_ply(path, 2, "0 0 0 1\n0 0 1 256\n", "property uchar part\n")
    with pytest.raises(DatasetFormatError, match=r"'part' must be whole numbers 0\.\.255") as error:
        read_ply(path)
    assert error.value.line == 10


def test_ply_header_errors_name_the_line(tmp_path: Path) -> None:
    path = tmp_path / "s.ply"
    path.write_text("ply\nformat ascii 1.0\ncomment ok\nelement vertex two\nend_header\n")
    with pytest.raises(DatasetFormatError, match="element NAME COUNT") as error:
        read_ply(path)
    assert error.value.line == 4
    _write_ascii_ply(path, 2, "0 0 0\n0 oops 0\n")
    with pytest.raises(DatasetFormatError, match="not a number in '0 oops 0'") as error:
        read_ply(path)
    assert error.value.line == 9


def test_ply_part_beyond_the_parts_is_an_error(tmp_path: Path) -> None:
    root = _write(tmp_path)
    ply = root / "obj003" / "scene_obj003.ply"
    cloud = read_ply(ply)
    assert cloud.part is not None
    part = cloud.part.copy()
    part[0] = 5
    ply.write_bytes(ply_bytes(cloud.xyz, cloud.rgb, part))
    with pytest.raises(DatasetFormatError, match=r"vertex 0: part 5, but info\.yaml lists 2 parts"):
        read_dataset(root)


def test_part_cloud_that_is_not_its_scene_points_names_the_part_file(tmp_path: Path) -> None:
    root = _write(tmp_path)
    cloud = root / "obj003" / "pointcloud_obj003_part_2"
    lines = cloud.read_text().splitlines()
    first = lines[2].split(",")
    first[0] = f"{float(first[0]) + 0.01:.5f}"
    lines[2] = ",".join(first)
    cloud.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetFormatError, match="lies 10 mm from its scene point") as error:
        read_dataset(root)
    assert error.value.path == cloud and error.value.line == 3
    cloud.write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(DatasetFormatError, match="5 points, but the scene has 6 points of part_2"):
        read_dataset(root)


def test_writer_refuses_an_inconsistent_scene_and_leaves_nothing(tmp_path: Path) -> None:
    obj = _scene_object()
    moved = PointCloud.make(obj.parts["part_1"].points.xyz + 0.002)
    obj.parts["part_1"] = Part("part_1", moved)
    with pytest.raises(RobobaristaError, match="obj003: the cloud of part_1 \\(point 0\\)"):
        _write(tmp_path, obj)
    assert list(tmp_path.iterdir()) == []
    obj = _scene_object()
    obj.info.pop("part_poses")
    with pytest.raises(RobobaristaError, match="a scene needs part_poses"):
        _write(tmp_path, obj)
    obj = _scene_object()
    obj.info["scene"] = {"file": "x.ply", "frame": "world_z_up"}
    with pytest.raises(RobobaristaError, match="info may not hold scene"):
        _write(tmp_path, obj)
    assert list(tmp_path.iterdir()) == []


def test_scene_model_refuses_overlapping_or_empty_parts() -> None:
    cloud = PointCloud.make(np.zeros((5, 3)))
    with pytest.raises(RobobaristaError, match="shares points"):
        Scene.make(cloud, {"a": [0, 1], "b": [1, 2]})
    with pytest.raises(RobobaristaError, match="no points"):
        Scene.make(cloud, {"a": []})
    with pytest.raises(RobobaristaError, match=r"outside 0\.\.4"):
        Scene.make(cloud, {"a": [4, 5]})
    with pytest.raises(RobobaristaError, match="must increase"):
        Scene.make(cloud, {"a": [2, 1]})


# -- the appliance keys ------------------------------------------------------------------------
def test_generated_appliance_keys_read_back_typed(synthetic: Dataset, tmp_path: Path) -> None:
    root = write_dataset(synthetic, tmp_path / "synth")
    for oid, obj in read_dataset(root).objects.items():
        model = object_appliance_model(obj)
        assert model.info() == {k: synthetic.objects[oid].info[k] for k in model.info()}
        frame = model.part_frames["part_1"]
        assert isinstance(frame, PartFrame)


def _first_object_info(root: Path) -> tuple[Path, dict]:
    folder = sorted(p for p in root.iterdir() if p.is_dir())[0]
    path = folder / "info.yaml"
    return path, yaml.safe_load(path.read_text())


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda i: i["primitives"]["body"][0].update(type="cone"), "primitives.body\\[0\\].type"),
        (lambda i: i["primitives"]["body"][0].update(centre=[0, 1]), "centre must be a list of 3"),
        (lambda i: i["primitives"]["parts"].pop("part_1"), "parts has no entry for part_1"),
        (lambda i: i.update(support="ceiling"), "support must be one of"),
        (
            lambda i: i["joints"]["part_1"].update(axis=[0, 0, 2]),
            "joints.part_1.axis must be a unit",
        ),
        (lambda i: i["joints"]["part_1"].update(type="screw"), "joints.part_1.type must be one of"),
        (
            lambda i: next(iter(i["operations"].values()))[0].update(step=99),
            "step 99 of manual_\\d+ does not operate",
        ),
        (
            lambda i: next(iter(i["operations"].values()))[0].update(to=50.0),
            "lies outside the joint's",
        ),
    ],
)
def test_malformed_appliance_keys_name_info_yaml_and_line(
    synthetic: Dataset, tmp_path: Path, change, message: str
) -> None:
    root = write_dataset(copy.deepcopy(synthetic), tmp_path / "synth")
    path, info = _first_object_info(root)
    change(info)
    path.write_text(yaml.safe_dump(info, sort_keys=False))
    with pytest.raises(DatasetFormatError, match=message) as error:
        read_dataset(root)
    assert error.value.path == path
    assert error.value.line is not None


def test_appliance_keys_absent_is_not_an_error(tmp_path: Path) -> None:
    root = tmp_path / "d"
    shutil.copytree(EXAMPLE, root)
    dataset = read_dataset(root)
    with pytest.raises(DatasetFormatError, match="support must be one of"):
        object_appliance_model(next(iter(dataset.objects.values())))


def test_appliance_key_error_points_at_the_key(synthetic: Dataset, tmp_path: Path) -> None:
    root = write_dataset(copy.deepcopy(synthetic), tmp_path / "synth")
    path, _ = _first_object_info(root)
    lines = path.read_text().splitlines()
    number = next(k for k, line in enumerate(lines, start=1) if line.startswith("support:"))
    lines[number - 1] = "support: ceiling"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetFormatError, match="support must be one of") as error:
        read_dataset(root)
    assert error.value.line == number
    assert f"info.yaml:{number}: " in str(error.value)


if __name__ == "__main__":  # regenerate the golden scene files (see GOLDEN)
    for golden_name, (golden_xyz, golden_rgb, golden_part) in _golden_scenes().items():
        data = ply_bytes(golden_xyz, golden_rgb, golden_part, comment=SCENE_COMMENT)
        (GOLDEN / golden_name).write_bytes(data)
        print(GOLDEN / golden_name, len(data), "bytes")
