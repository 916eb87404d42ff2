"""Reading and writing scene point clouds: the good-file matrix, the bad-file matrix,
round trips, fuzzing, and agreement with open3d's readers."""

from __future__ import annotations

import struct
from pathlib import Path

import lzf
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robobarista_core.errors import CloudProblem, PointCloudFormatError, RobobaristaError
from robobarista_core.pointcloud_io import (
    CloudFormat,
    ScannedCloud,
    Viewpoint,
    detect_format_family,
    encode_cloud,
    read_cloud,
    write_cloud,
)

PCD_FORMATS = [
    CloudFormat.PCD_ASCII,
    CloudFormat.PCD_BINARY,
    CloudFormat.PCD_BINARY_COMPRESSED,
]
PLY_FORMATS = [
    CloudFormat.PLY_ASCII,
    CloudFormat.PLY_BINARY_LITTLE_ENDIAN,
    CloudFormat.PLY_BINARY_BIG_ENDIAN,
]


def float32_cloud(n: int, seed: int = 0, invalid: float = 0.0):
    """(n, 3) float32-representable metres (some rows NaN/±inf), (n, 3) uint8 colours."""
    rng = np.random.default_rng(seed)
    xyz = rng.normal(0.0, 1.5, (n, 3)).astype(np.float32).astype(np.float64)
    rgb = rng.integers(0, 256, (n, 3)).astype(np.uint8)
    if invalid:
        bad = rng.random(n) < invalid
        values = np.array([np.nan, np.inf, -np.inf])
        xyz[bad, rng.integers(0, 3, bad.sum())] = values[rng.integers(0, 3, bad.sum())]
    return xyz, rgb


def colours_of(cloud: ScannedCloud):
    assert cloud.colours is not None
    return cloud.colours


def valid_rows(xyz):
    return np.isfinite(xyz).all(axis=1)


def read_problem(data: bytes, **limits) -> PointCloudFormatError:
    with pytest.raises(PointCloudFormatError) as info:
        read_cloud(data, **limits)
    return info.value


# --------------------------------------------------------------------------- good files


@pytest.mark.parametrize("fmt", list(CloudFormat))
@pytest.mark.parametrize("with_colours", [True, False])
def test_round_trip_exact_for_float32_data(fmt, with_colours):
    xyz, rgb = float32_cloud(500, invalid=0.1)
    data = encode_cloud(xyz, rgb if with_colours else None, format=fmt)
    cloud = read_cloud(data)
    keep = valid_rows(xyz)
    assert cloud.format is fmt
    assert np.array_equal(cloud.points, xyz[keep])
    assert cloud.dropped == int((~keep).sum()) > 0
    if with_colours:
        assert cloud.colours is not None
        assert np.array_equal(cloud.colours, rgb[keep])
    else:
        assert cloud.colours is None
    assert cloud.points.dtype == np.float64 and cloud.points.shape == (keep.sum(), 3)
    assert not cloud.points.flags.writeable


@pytest.mark.parametrize(
    "fmt", [*PLY_FORMATS, CloudFormat.PCD_ASCII, CloudFormat.PCD_BINARY, *PCD_FORMATS[2:]]
)
def test_round_trip_exact_for_float64_precision(fmt):
    rng = np.random.default_rng(3)
    xyz = rng.normal(size=(200, 3))  # not float32-representable
    cloud = read_cloud(encode_cloud(xyz, format=fmt, precision="float64"))
    assert np.array_equal(cloud.points, xyz)


def test_text_round_trip_is_exact_for_float64():
    xyz = np.random.default_rng(4).normal(size=(300, 3))
    for header in (False, True):
        cloud = read_cloud(encode_cloud(xyz, format=CloudFormat.XYZRGB_TEXT, text_header=header))
        assert np.array_equal(cloud.points, xyz)


@pytest.mark.parametrize("fmt", PCD_FORMATS)
def test_organized_kinect_frame_keeps_shape_pixels_and_drops_nan(fmt):
    width, height = 640, 480
    xyz, rgb = float32_cloud(width * height, seed=1)
    holes = np.random.default_rng(2).random(width * height) < 0.3
    xyz[holes] = np.nan
    data = encode_cloud(xyz, rgb, format=fmt, organized_shape=(width, height))
    cloud = read_cloud(data)
    assert cloud.organized_shape == (640, 480)
    assert len(cloud) == int((~holes).sum())
    assert cloud.dropped == int(holes.sum())
    assert cloud.pixel_indices is not None
    assert np.array_equal(cloud.pixel_indices, np.flatnonzero(~holes))
    assert np.array_equal(cloud.points, xyz[~holes])
    assert np.array_equal(colours_of(cloud), rgb[~holes])


def test_unorganized_clouds_have_no_shape_or_pixels():
    xyz, rgb = float32_cloud(50)
    for fmt in CloudFormat:
        cloud = read_cloud(encode_cloud(xyz, rgb, format=fmt))
        assert cloud.organized_shape is None and cloud.pixel_indices is None


def test_pcd_viewpoint_is_read_in_xyzw_order():
    xyz, _ = float32_cloud(10)
    viewpoint = Viewpoint((0.5, -1.0, 2.0), (0.0, 0.0, 0.6, 0.8))
    data = encode_cloud(xyz, format=CloudFormat.PCD_BINARY, viewpoint=viewpoint)
    assert b"VIEWPOINT 0.5 -1 2 0.80000000000000004 0 0 0.59999999999999998" in data
    assert read_cloud(data).viewpoint == viewpoint
    assert read_cloud(encode_cloud(xyz, format=CloudFormat.PLY_ASCII)).viewpoint is None


@pytest.mark.parametrize("fmt", PCD_FORMATS)
@pytest.mark.parametrize(
    ("field", "kind"), [("rgb", "F"), ("rgb", "U"), ("rgba", "U"), ("rgba", "F")]
)
def test_pcd_packed_colour_variants(fmt, field, kind):
    xyz, rgb = float32_cloud(300, seed=5)
    data = encode_cloud(xyz, rgb, format=fmt, pcd_colour_field=field, pcd_colour_type=kind)
    assert f"FIELDS x y z {field}\n".encode() in data
    written = "U" if fmt is CloudFormat.PCD_ASCII else kind  # PCL's ascii: always a uint32
    assert f"TYPE F F F {written}\n".encode() in data
    assert np.array_equal(colours_of(read_cloud(data)), rgb)


def test_pcd_ascii_float_rgb_holds_the_colour_in_its_bits():
    packed = np.array([0x00FF8001, 0x00010203], dtype=np.uint32)
    floats = packed.view(np.float32)
    body = f"0 0 0 {floats[0]:.9g}\n1 1 1 {floats[1]:.9g}\n".encode()
    data = _pcd("x y z rgb", "4 4 4 4", "F F F F", "1 1 1 1", 2, "ascii", body)
    assert colours_of(read_cloud(data)).tolist() == [[255, 128, 1], [1, 2, 3]]


def _pcd(fields: str, size: str, type_: str, count: str, n: int, data: str, body: bytes) -> bytes:
    head = (
        f"# .PCD v0.7\nVERSION 0.7\nFIELDS {fields}\nSIZE {size}\nTYPE {type_}\nCOUNT {count}\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    )
    return head.encode() + body


def _pcl_cloud_with_extra_fields():
    """Three points with PCL-style extra fields: a normal (COUNT 3), padding, a uint16."""
    xyz = np.array([[1.0, 2.0, 3.0], [-0.5, 0.25, 4.0], [0.0, 0.0, 0.5]])
    rgb = np.array([[255, 0, 10], [1, 2, 3], [200, 100, 50]], dtype=np.uint8)
    packed = (rgb[:, 0].astype(np.uint32) << 16) | (rgb[:, 1].astype(np.uint32) << 8) | rgb[:, 2]
    normals = np.arange(9, dtype=np.float32).reshape(3, 3)
    ring = np.array([7, 8, 9], dtype=np.uint16)
    return xyz, rgb, packed, normals, ring


FIELDS = ("x y z _ normal rgb ring", "4 4 4 1 4 4 2", "F F F U F F U", "1 1 1 4 3 1 1")


def test_pcd_binary_skips_padding_and_other_fields():
    xyz, rgb, packed, normals, ring = _pcl_cloud_with_extra_fields()
    records = np.zeros(
        3,
        dtype=[
            ("x", "<f4"),
            ("y", "<f4"),
            ("z", "<f4"),
            ("pad", "u1", 4),
            ("normal", "<f4", 3),
            ("rgb", "<u4"),
            ("ring", "<u2"),
        ],
    )
    records["x"], records["y"], records["z"] = xyz.T
    records["normal"], records["rgb"], records["ring"] = normals, packed, ring
    cloud = read_cloud(_pcd(*FIELDS, 3, "binary", records.tobytes()))
    assert np.array_equal(cloud.points, xyz)
    assert np.array_equal(colours_of(cloud), rgb)


def test_pcd_binary_compressed_fields_column_wise_without_padding():
    xyz, rgb, packed, normals, ring = _pcl_cloud_with_extra_fields()
    columns = [xyz[:, i].astype("<f4").tobytes() for i in range(3)]
    columns += [normals.astype("<f4").tobytes(), packed.astype("<u4").tobytes()]
    columns.append(ring.astype("<u2").tobytes())
    raw = b"".join(columns)
    stream = lzf.compress(raw, 2 * len(raw) + 16)
    body = struct.pack("<II", len(stream), len(raw)) + stream
    cloud = read_cloud(_pcd(*FIELDS, 3, "binary_compressed", body))
    assert np.array_equal(cloud.points, xyz)
    assert np.array_equal(colours_of(cloud), rgb)


def test_pcd_ascii_skips_padding_and_other_fields():
    xyz, rgb, packed, normals, ring = _pcl_cloud_with_extra_fields()
    lines = [
        f"{x:g} {y:g} {z:g} 0 0 0 0 {n[0]:g} {n[1]:g} {n[2]:g} {p} {r}"
        for (x, y, z), n, p, r in zip(xyz, normals, packed, ring, strict=True)
    ]
    body = ("\n".join(lines) + "\n").encode()
    fields, sizes, _, counts = FIELDS
    cloud = read_cloud(_pcd(fields, sizes, "F F F U F U U", counts, 3, "ascii", body))
    assert np.array_equal(cloud.points, xyz)
    assert np.array_equal(colours_of(cloud), rgb)


def test_pcd_ascii_nan_pixels_are_dropped():
    body = b"nan nan nan 0\n1 2 3 4278190335\n"
    cloud = read_cloud(_pcd("x y z rgb", "4 4 4 4", "F F F U", "1 1 1 1", 2, "ascii", body))
    assert cloud.dropped == 1
    assert cloud.points.tolist() == [[1.0, 2.0, 3.0]]
    assert colours_of(cloud).tolist() == [[0, 0, 255]]


def test_pcd_without_version_viewpoint_count_and_height():
    head = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA ascii\n"
    cloud = read_cloud(head + b"1 2 3\n4 5 6\n")
    assert cloud.points.tolist() == [[1, 2, 3], [4, 5, 6]]
    assert cloud.viewpoint is None and cloud.colours is None


def _ply(fmt: str, vertex_props: list[str], n: int, body: bytes, extra: str = "") -> bytes:
    head = ["ply", f"format {fmt} 1.0", "comment made in a test", f"element vertex {n}"]
    head += [f"property {p}" for p in vertex_props]
    head.append(extra.strip()) if extra else None
    head.append("end_header")
    return ("\n".join(h for h in head if h) + "\n").encode() + body


def test_ply_ascii_ignores_other_properties_and_skips_faces():
    body = b"0 0 0 0 0 1 255 0 0 128\n1 0 0 0 0 1 0 255 0 128\n0 1 0 0 0 1 0 0 255 128\n"
    body += b"3 0 1 2\n4 0 1 2 0\n"
    props = ["float x", "float y", "float z", "float nx", "float ny", "float nz"]
    props += ["uchar red", "uchar green", "uchar blue", "uchar alpha"]
    data = _ply("ascii", props, 3, body, "element face 2\nproperty list uchar int vertex_indices")
    cloud = read_cloud(data)
    assert cloud.points.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    assert colours_of(cloud).tolist() == [[255, 0, 0], [0, 255, 0], [0, 0, 255]]


@pytest.mark.parametrize("order", ["<", ">"])
def test_ply_binary_skips_faces_and_elements_before_the_vertices(order):
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    xyz = np.array([[0.5, 1.0, 2.0], [3.0, -4.0, 5.0]])
    vertices = np.zeros(
        2,
        dtype=[("x", order + "f8"), ("y", order + "f8"), ("z", order + "f8"), ("i", order + "i4")],
    )
    vertices["x"], vertices["y"], vertices["z"] = xyz.T
    camera = np.zeros(1, dtype=[("f", order + "f4"), ("g", order + "u2")]).tobytes()
    faces = b"".join(struct.pack(order + "B" + "i" * k, k, *range(k)) for k in (3, 4, 0, 5))
    edges = struct.pack(order + "H", 2) + struct.pack(order + "hh", 0, 1)
    header = [
        "ply",
        f"format {fmt} 1.0",
        "element camera 1",
        "property float f",
        "property ushort g",
        "element vertex 2",
        "property double x",
        "property double y",
        "property double z",
        "property int i",
        "element face 4",
        "property list uchar int vertex_indices",
        "element edge 1",
        "property list ushort short ends",
        "end_header",
    ]
    data = ("\n".join(header) + "\n").encode() + camera + vertices.tobytes() + faces + edges
    cloud = read_cloud(data)
    assert cloud.format is (
        CloudFormat.PLY_BINARY_LITTLE_ENDIAN if order == "<" else CloudFormat.PLY_BINARY_BIG_ENDIAN
    )
    assert np.array_equal(cloud.points, xyz)
    assert read_problem(data[:-1]).problem is CloudProblem.TRUNCATED  # the edge list, cut


# --------------------------------------------------------------------------- PLY properties


@pytest.mark.parametrize("fmt", PLY_FORMATS)
def test_ply_integer_properties_round_trip_in_the_smallest_type(fmt):
    xyz, rgb = float32_cloud(6, invalid=0.0)
    xyz[2, 1] = np.nan  # a dropped point takes its property values with it
    properties = {
        "part": np.array([0, 1, 2, 255, 0, 3]),
        "segment": np.array([0, 256, 1, 2, 3, 65535]),
        "pixel": np.array([0, 1, 2, 3, 4, 2**32 - 1], dtype=np.uint64),
        "side": np.array([-1, 0, 1, 0, -128, 127], dtype=np.int8),
        "offset": np.array([-129, 0, 1, 0, 0, 32767]),
        "tick": np.array([-(2**31), 0, 1, 0, 0, 2**31 - 1]),
    }
    data = encode_cloud(xyz, rgb, format=fmt, properties=properties)
    header = data[: data.index(b"end_header")].decode().splitlines()
    assert header[-9:] == [
        "property uchar red",
        "property uchar green",
        "property uchar blue",
        "property uchar part",
        "property ushort segment",
        "property uint pixel",
        "property char side",
        "property short offset",
        "property int tick",
    ]
    cloud = read_cloud(data)
    keep = valid_rows(xyz)
    assert list(cloud.properties) == list(properties)
    for name, values in properties.items():
        back = cloud.properties[name]
        assert back.dtype.byteorder in "=|" and not back.flags.writeable, name
        assert back.tolist() == values[keep].tolist(), name
    assert np.array_equal(cloud.points, xyz[keep])
    assert np.array_equal(colours_of(cloud), rgb[keep])
    assert cloud.properties["part"].dtype == np.uint8
    assert cloud.properties["tick"].dtype == np.int32


def test_ply_properties_are_every_other_scalar_vertex_property():
    body = b"0 0 0 0.5 0 1 255 0 0 128\n1 0 0 0 0 1 0 255 0 7\n"
    props = ["float x", "float y", "float z", "float nx", "double ny", "float nz"]
    props += ["uchar red", "uchar green", "uchar blue", "uchar alpha"]
    cloud = read_cloud(_ply("ascii", props, 2, body))
    assert list(cloud.properties) == ["nx", "ny", "nz", "alpha"]
    assert cloud.properties["nx"].dtype == np.float32 and cloud.properties["ny"].dtype == np.float64
    assert cloud.properties["nx"].tolist() == [0.5, 0.0]
    assert cloud.properties["alpha"].dtype == np.uint8
    assert cloud.properties["alpha"].tolist() == [128, 7]


def test_ply_properties_are_empty_for_other_formats():
    xyz, rgb = float32_cloud(5)
    for fmt in CloudFormat:
        cloud = read_cloud(encode_cloud(xyz, rgb, format=fmt))
        assert dict(cloud.properties) == {}, fmt


@pytest.mark.parametrize(
    ("declared", "value", "fragment"),
    [
        ("uchar", "256", "must be whole numbers 0..255; found 256"),
        ("char", "-129", "must be whole numbers -128..127; found -129"),
        ("ushort", "1.5", "must be whole numbers 0..65535; found 1.5"),
        ("int", "nan", "must be whole numbers"),
    ],
)
def test_ply_ascii_integer_property_that_does_not_fit_names_the_line(declared, value, fragment):
    props = ["float x", "float y", "float z", f"{declared} label"]
    body = f"0 0 0 1\n\n1 1 1 {value}\n".encode()
    error = read_problem(_ply("ascii", props, 2, body))
    assert error.problem is CloudProblem.BAD_VALUE
    assert "vertex property 'label'" in str(error) and fragment in str(error)
    assert error.line == 12  # nine header lines, the first vertex, a blank line


def test_ply_ascii_integer_property_of_a_dropped_point_is_not_checked():
    props = ["float x", "float y", "float z", "uchar label"]
    cloud = read_cloud(_ply("ascii", props, 2, b"0 0 0 1\nnan 1 1 999\n"))
    assert cloud.dropped == 1 and cloud.properties["label"].tolist() == [1]


@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        ({"properties": {"x": np.zeros(3, dtype=int)}}, "read as a coordinate or a colour"),
        ({"properties": {"red": np.zeros(3, dtype=int)}}, "read as a coordinate or a colour"),
        ({"properties": {"my part": np.zeros(3, dtype=int)}}, "without spaces"),
        ({"properties": {"part": np.zeros(4, dtype=int)}}, "must be (3,) like the points"),
        ({"properties": {"part": np.zeros(3)}}, "must hold integers"),
        ({"properties": {"part": np.array([0, 0, 2**32])}}, "do not fit a 32-bit PLY integer"),
        ({"properties": {"part": np.array([0, 0, -(2**31) - 1])}}, "do not fit"),
        ({"comments": ["two\nlines"]}, "one line of ASCII text"),
        ({"comments": "a string"}, "not one string"),
        ({"precision": "float16"}, "float32, float64 or exact"),
    ],
)
def test_encode_refuses_bad_properties_and_comments(options, fragment):
    with pytest.raises(ValueError) as error:
        encode_cloud(np.zeros((3, 3)), format=CloudFormat.PLY_ASCII, **options)
    assert fragment in str(error.value)


@pytest.mark.parametrize("fmt", [*PCD_FORMATS, CloudFormat.XYZRGB_TEXT])
def test_properties_and_comments_are_ply_only(fmt):
    for options in ({"properties": {"part": np.zeros(3, dtype=int)}}, {"comments": ["hello"]}):
        with pytest.raises(ValueError, match="PLY files only"):
            encode_cloud(np.zeros((3, 3)), format=fmt, **options)


def test_ply_comments_follow_the_format_line():
    data = encode_cloud(
        np.zeros((1, 3)), format=CloudFormat.PLY_ASCII, comments=["first one", "second"]
    )
    assert data.decode().splitlines()[:5] == [
        "ply",
        "format ascii 1.0",
        "comment first one",
        "comment second",
        "element vertex 1",
    ]
    assert np.array_equal(read_cloud(data).points, np.zeros((1, 3)))


@pytest.mark.parametrize("fmt", [*PLY_FORMATS, *PCD_FORMATS])
def test_exact_precision_is_float32_only_where_that_is_exact(fmt):
    narrow, _ = float32_cloud(20, invalid=0.1)  # NaN and inf are float32 too
    wide = narrow.copy()
    wide[3, 0] = 0.1  # not a float32
    huge = narrow.copy()
    huge[4, 2] = 1e300  # beyond float32's range
    assert encode_cloud(narrow, format=fmt, precision="exact") == encode_cloud(
        narrow, format=fmt, precision="float32"
    )
    for xyz in (wide, huge):
        data = encode_cloud(xyz, format=fmt, precision="exact")
        assert data == encode_cloud(xyz, format=fmt, precision="float64")
        assert np.array_equal(read_cloud(data).points, xyz[valid_rows(xyz)])


# --------------------------------------------------------------------------- refused points


@pytest.mark.parametrize("fmt", list(CloudFormat))
def test_refused_invalid_point_is_named(fmt):
    xyz, rgb = float32_cloud(30)
    xyz[17, 1] = np.inf
    xyz[21, 0] = np.nan
    data = encode_cloud(xyz, rgb, format=fmt)
    assert read_cloud(data).dropped == 2  # the default: dropped and counted
    error = read_problem(data, invalid_points="refuse")
    assert error.problem is CloudProblem.BAD_VALUE
    assert "a NaN or infinite coordinate" in str(error)
    if fmt in (CloudFormat.PLY_ASCII, CloudFormat.PCD_ASCII, CloudFormat.XYZRGB_TEXT):
        lines = data.decode().splitlines()
        ends = ("end_header", "DATA")
        header = next((k + 1 for k, line in enumerate(lines) if line.startswith(ends)), 0)
        assert error.line == header + 18 and error.element is None  # the 18th point
    else:
        what = "vertex" if fmt in PLY_FORMATS else "point"
        assert error.element == f"{what} 17" and error.line is None
    valid = np.array(xyz)
    valid[[17, 21]] = 0.0
    assert len(read_cloud(encode_cloud(valid, rgb, format=fmt), invalid_points="refuse")) == 30


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_ply_float_colours_in_0_1(fmt):
    props = ["float x", "float y", "float z", "float red", "float green", "float blue"]
    values = np.array([[0, 0, 0, 1.0, 0.5, 0.0], [1, 1, 1, 0.2, 0.0, 1.0]], dtype=np.float32)
    body = b"0 0 0 1 0.5 0\n1 1 1 0.2 0 1\n" if fmt == "ascii" else values.astype("<f4").tobytes()
    cloud = read_cloud(_ply(fmt, props, 2, body))
    assert colours_of(cloud).tolist() == [[255, 128, 0], [51, 0, 255]]


@pytest.mark.parametrize(
    ("text", "points", "colours"),
    [
        ("1,2,3\n4,5,6\n", [[1, 2, 3], [4, 5, 6]], None),
        ("x,y,z,r,g,b\n1,2,3,10,20,30\n", [[1, 2, 3]], [[10, 20, 30]]),
        ("//X,Y,Z,R,G,B\r\n1, 2, 3, 4, 5, 6\r\n", [[1, 2, 3]], [[4, 5, 6]]),
        (
            "1 2 3 255 0 0\n\n  \n4\t5\t6 0 0 255\n",
            [[1, 2, 3], [4, 5, 6]],
            [[255, 0, 0], [0, 0, 255]],
        ),
        ("\ufeff0.5,0.25,0.125\n", [[0.5, 0.25, 0.125]], None),
        ("nan,nan,nan,0,0,0\n1,1,1,9,9,9\n", [[1, 1, 1]], [[9, 9, 9]]),
    ],
)
def test_text_variants(text, points, colours):
    cloud = read_cloud(text.encode())
    assert cloud.format is CloudFormat.XYZRGB_TEXT
    assert cloud.points.tolist() == points
    assert (cloud.colours.tolist() if cloud.colours is not None else None) == colours


def test_values_out_of_float32_range_and_signalling_nans_are_invalid_points():
    # under pytest -W error a floating-point warning would escape as an exception
    props = ["float x", "float y", "float z"]
    cloud = read_cloud(_ply("ascii", props, 2, b"1e100 0 0\n1 2 3\n"))
    assert cloud.points.tolist() == [[1, 2, 3]] and cloud.dropped == 1
    signalling = np.array([0x7F800001, 0, 0, 0x3F800000, 0, 0], dtype="<u4").tobytes()
    cloud = read_cloud(_ply("binary_little_endian", props, 2, signalling))
    assert cloud.points.tolist() == [[1, 0, 0]] and cloud.dropped == 1


def test_read_from_path_and_errors_name_the_file(tmp_path: Path):
    xyz, rgb = float32_cloud(20)
    path = tmp_path / "scene.pcd"
    write_cloud(path, xyz, rgb, format=CloudFormat.PCD_BINARY_COMPRESSED)
    assert np.array_equal(read_cloud(path).points, xyz)
    assert np.array_equal(colours_of(read_cloud(str(path))), rgb)
    path.write_bytes(path.read_bytes()[:-5])
    with pytest.raises(PointCloudFormatError, match=r"scene\.pcd: byte \d+: the LZF stream"):
        read_cloud(path)
    with pytest.raises(FileNotFoundError):
        read_cloud(tmp_path / "missing.ply")


def test_format_family_is_told_by_content_not_name():
    assert detect_format_family(b"ply\nformat ascii 1.0\n") == "ply"
    assert detect_format_family(b"# .PCD v0.7\nVERSION 0.7\n") == "pcd"
    assert detect_format_family(b"FIELDS x y z\n") == "pcd"
    assert detect_format_family(b"# a comment\n1,2,3\n") == "text"
    assert detect_format_family(b"1 2 3\n") == "text"


# --------------------------------------------------------------------------- bad files

GOOD_PCD = encode_cloud(*float32_cloud(40), format=CloudFormat.PCD_BINARY)
GOOD_LZF = encode_cloud(*float32_cloud(40), format=CloudFormat.PCD_BINARY_COMPRESSED)
GOOD_PLY = encode_cloud(*float32_cloud(40), format=CloudFormat.PLY_BINARY_LITTLE_ENDIAN)
PCD_HEAD = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"


def _lzf_header_end(data: bytes) -> int:
    return data.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")


def _corrupt_lzf(data: bytes) -> bytes:
    start = _lzf_header_end(data) + 8
    body = bytearray(data)
    body[start] = 0xFF  # a back reference before the start of the output
    body[start + 1] = 0xFF
    return bytes(body)


BAD_FILES = [
    # (case, bytes, problem, fragment of the message)
    ("empty", b"", CloudProblem.NO_VALID_POINT, "empty"),
    ("only NaN points", b"nan,nan,nan\ninf,1,2\n", CloudProblem.NO_VALID_POINT, "all 2 points"),
    ("header only text", b"x,y,z\n", CloudProblem.NO_VALID_POINT, "no data line"),
    ("text: four columns", b"1,2,3,4\n", CloudProblem.BAD_COLUMNS, "line 1: 4 values"),
    ("text: ragged line", b"1,2,3\n4,5,6\n7,8\n", CloudProblem.BAD_COLUMNS, "line 3: 2 values"),
    ("text: a word", b"1,2,3\n4,five,6\n", CloudProblem.BAD_VALUE, "line 2"),
    ("text: separators only", b",,,\n1,2,3\n,,\n", CloudProblem.BAD_VALUE, "line 3: a value"),
    ("text: colour 256", b"1,2,3,0,0,256\n", CloudProblem.BAD_VALUE, "line 1: colours"),
    ("text: colour 0.5", b"h\n1,2,3,0,0.5,9\n", CloudProblem.BAD_VALUE, "line 2: colours"),
    ("text: not UTF-8", b"1,2,3\n\xff\xfe,1,1\n", CloudProblem.BAD_VALUE, "line 2"),
    (
        "ply: no end_header",
        b"ply\nformat ascii 1.0\nelement vertex 1\n",
        CloudProblem.BROKEN_HEADER,
        "never ends",
    ),
    (
        "ply: unknown format",
        b"ply\nformat binary_middle_endian 1.0\nend_header\n",
        CloudProblem.BROKEN_HEADER,
        "line 2",
    ),
    (
        "ply: unknown type",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty half x\nend_header\n",
        CloudProblem.BROKEN_HEADER,
        "line 4",
    ),
    (
        "ply: no vertex",
        b"ply\nformat ascii 1.0\nelement face 0\nend_header\n",
        CloudProblem.BAD_COLUMNS,
        "no 'vertex'",
    ),
    (
        "ply: no z",
        _ply("ascii", ["float x", "float y"], 1, b"1 2\n"),
        CloudProblem.BAD_COLUMNS,
        "no 'z'",
    ),
    (
        "ply: int coordinates",
        _ply("ascii", ["int x", "int y", "int z"], 1, b"1 2 3\n"),
        CloudProblem.BAD_COLUMNS,
        "float or double",
    ),
    (
        "ply: red without blue",
        _ply(
            "ascii",
            ["float x", "float y", "float z", "uchar red", "uchar green"],
            1,
            b"1 2 3 4 5\n",
        ),
        CloudProblem.BAD_COLUMNS,
        "missing blue",
    ),
    (
        "ply: fewer vertex lines",
        _ply("ascii", ["float x", "float y", "float z"], 3, b"1 2 3\n4 5 6\n"),
        CloudProblem.TRUNCATED,
        "declares 3 'vertex' lines",
    ),
    (
        "ply: more vertex lines",
        _ply("ascii", ["float x", "float y", "float z"], 1, b"1 2 3\n4 5 6\n"),
        CloudProblem.HEADER_MISMATCH,
        "line 10",
    ),
    (
        "ply: short vertex line",
        _ply("ascii", ["float x", "float y", "float z"], 2, b"1 2 3\n4 5\n"),
        CloudProblem.BAD_COLUMNS,
        "line 10: 2 values",
    ),
    ("ply: binary truncated", GOOD_PLY[:-7], CloudProblem.TRUNCATED, "vertex 39"),
    (
        "ply: binary trailing bytes",
        GOOD_PLY + b"\0" * 5,
        CloudProblem.HEADER_MISMATCH,
        "5 bytes follow",
    ),
    (
        "ply: float colour 2",
        _ply(
            "ascii",
            ["float x", "float y", "float z", "float red", "float green", "float blue"],
            1,
            b"1 2 3 2 0 0\n",
        ),
        CloudProblem.BAD_VALUE,
        "0..1",
    ),
    (
        "ply: huge face count",
        _ply(
            "binary_little_endian",
            ["float x", "float y", "float z"],
            1,
            b"\0" * 12 + b"\x03",
            "element face 1000000000\nproperty list uchar int v",
        ),
        CloudProblem.TRUNCATED,
        "face",
    ),
    ("pcd: no DATA", PCD_HEAD + b"WIDTH 1\nPOINTS 1\n", CloudProblem.BROKEN_HEADER, "never ends"),
    (
        "pcd: unknown DATA",
        PCD_HEAD + b"WIDTH 1\nPOINTS 1\nDATA zip\n",
        CloudProblem.BROKEN_HEADER,
        "line 8: DATA",
    ),
    (
        "pcd: SIZE count",
        b"FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
        CloudProblem.BROKEN_HEADER,
        "line 2: SIZE has 2 values",
    ),
    (
        "pcd: float of size 2",
        b"FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
        CloudProblem.BAD_COLUMNS,
        "unsupported type F of size 2",
    ),
    (
        "pcd: unknown keyword",
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nDEPTH 3\nWIDTH 1\nDATA ascii\n1 2 3\n",
        CloudProblem.BROKEN_HEADER,
        "line 4: unknown header line",
    ),
    (
        "pcd: no z",
        b"FIELDS x y rgb\nSIZE 4 4 4\nTYPE F F U\nWIDTH 1\nDATA ascii\n1 2 3\n",
        CloudProblem.BAD_COLUMNS,
        "no 'z'",
    ),
    (
        "pcd: integer x",
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE I F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
        CloudProblem.BAD_COLUMNS,
        "'x' must be TYPE F",
    ),
    (
        "pcd: rgb of 2 bytes",
        b"FIELDS x y z rgb\nSIZE 4 4 4 2\nTYPE F F F U\nWIDTH 1\nDATA ascii\n1 2 3 4\n",
        CloudProblem.BAD_COLUMNS,
        "'rgb' must be SIZE 4",
    ),
    (
        "pcd: WIDTH x HEIGHT lies",
        PCD_HEAD + b"WIDTH 4\nHEIGHT 2\nPOINTS 7\nDATA ascii\n",
        CloudProblem.HEADER_MISMATCH,
        "line 8: WIDTH 4",
    ),
    (
        "pcd: fewer ascii lines",
        PCD_HEAD + b"WIDTH 3\nDATA ascii\n1 2 3\n",
        CloudProblem.TRUNCATED,
        "line 8: the header declares 3 points",
    ),
    (
        "pcd: more ascii lines",
        PCD_HEAD + b"WIDTH 1\nDATA ascii\n1 2 3\n4 5 6\n",
        CloudProblem.HEADER_MISMATCH,
        "line 9",
    ),
    ("pcd: binary truncated", GOOD_PCD[:-3], CloudProblem.TRUNCATED, "point 39"),
    (
        "pcd: binary trailing bytes",
        GOOD_PCD + b"\n",
        CloudProblem.HEADER_MISMATCH,
        "1 bytes follow",
    ),
    (
        "pcd: lzf sizes cut",
        GOOD_LZF[: _lzf_header_end(GOOD_LZF) + 5],
        CloudProblem.TRUNCATED,
        "8 bytes",
    ),
    ("pcd: lzf stream cut", GOOD_LZF[:-10], CloudProblem.TRUNCATED, "LZF stream is"),
    (
        "pcd: lzf uncompressed size lies",
        GOOD_LZF.replace(struct.pack("<I", 40 * 16), struct.pack("<I", 40 * 16 + 4), 1),
        CloudProblem.HEADER_MISMATCH,
        "uncompressed",
    ),
    (
        "pcd: lzf corrupt",
        _corrupt_lzf(GOOD_LZF),
        CloudProblem.CORRUPT_COMPRESSION,
        "corrupt LZF stream",
    ),
    (
        "pcd: huge POINTS",
        PCD_HEAD + b"WIDTH 100000000000\nDATA binary\n",
        CloudProblem.TOO_LARGE,
        "100000000000 points",
    ),
]


@pytest.mark.parametrize(
    ("case", "data", "problem", "fragment"), BAD_FILES, ids=[c[0] for c in BAD_FILES]
)
def test_bad_file_gets_a_named_problem(case, data, problem, fragment):
    error = read_problem(data)
    assert error.problem is problem, str(error)
    assert fragment in str(error), str(error)
    assert isinstance(error, RobobaristaError) and isinstance(error, ValueError)


def test_limits_on_points_and_bytes():
    xyz, rgb = float32_cloud(1000)
    for fmt in CloudFormat:
        data = encode_cloud(xyz, rgb, format=fmt)
        assert len(read_cloud(data, max_points=1000)) == 1000
        error = read_problem(data, max_points=999)
        assert error.problem is CloudProblem.TOO_LARGE and "over the limit of 999" in str(error)
        error = read_problem(data, max_bytes=len(data) - 1)
        assert error.problem is CloudProblem.TOO_LARGE and f"{len(data)} bytes" in str(error)


def test_lzf_decompression_bomb_is_refused_before_decompressing():
    n = 1_000_000  # 12 MB of zeros compress to a small stream
    zeros = np.zeros((n, 3))
    data = encode_cloud(zeros, format=CloudFormat.PCD_BINARY_COMPRESSED)
    assert len(data) < 1_000_000
    error = read_problem(data, max_bytes=1_000_000, max_points=n)
    assert error.problem is CloudProblem.TOO_LARGE
    assert "12000000 bytes uncompressed, over the limit of 1000000" in str(error)
    assert len(read_cloud(data, max_points=n)) == n


# --------------------------------------------------------------------------- fuzzing

FUZZ_SEEDS = {
    fmt: encode_cloud(
        *float32_cloud(12, seed=7, invalid=0.2),
        format=fmt,
        organized_shape=(4, 3) if fmt in PCD_FORMATS else None,
    )
    for fmt in CloudFormat
}
FUZZ_SEEDS_PROPERTIES = encode_cloud(
    *float32_cloud(6, seed=5, invalid=0.2),
    format=CloudFormat.PLY_BINARY_LITTLE_ENDIAN,
    properties={"part": np.array([0, 1, 300, 2, 0, 1]), "side": np.array([-1, 0, 1, 0, 1, -1])},
)
FUZZ_SEEDS_FACES = _ply(
    "binary_little_endian",
    ["float x", "float y", "float z", "uchar red", "uchar green", "uchar blue"],
    2,
    np.zeros(2 * 15, dtype=np.uint8).tobytes() + b"\x03" + b"\0" * 12 + b"\x01\0\0\0\0",
    "element face 2\nproperty list uchar int vertex_indices",
)


def _only_domain_errors(data: bytes) -> None:
    try:
        cloud = read_cloud(data, max_points=10_000, max_bytes=1_000_000)
    except PointCloudFormatError:
        return
    assert isinstance(cloud, ScannedCloud)
    assert len(cloud) >= 1 and np.isfinite(cloud.points).all()
    assert cloud.colours is None or cloud.colours.shape == cloud.points.shape
    assert all(values.shape == (len(cloud),) for values in cloud.properties.values())


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.sampled_from([*FUZZ_SEEDS.values(), FUZZ_SEEDS_FACES, FUZZ_SEEDS_PROPERTIES]),
    cut=st.integers(min_value=0, max_value=2000),
    flips=st.lists(st.tuples(st.integers(0, 2000), st.integers(0, 255)), max_size=4),
)
def test_fuzz_truncated_or_flipped_files_raise_only_domain_errors(seed, cut, flips):
    data = bytearray(seed[: len(seed) - cut % (len(seed) + 1)])
    for position, value in flips:
        if data:
            data[position % len(data)] = value
    _only_domain_errors(bytes(data))


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=400))
def test_fuzz_random_bytes_raise_only_domain_errors(data):
    _only_domain_errors(data)
    _only_domain_errors(b"ply\n" + data)
    _only_domain_errors(PCD_HEAD + b"WIDTH 2\nDATA binary_compressed\n" + data)


# --------------------------------------------------------------------------- open3d agrees


@pytest.mark.parametrize("fmt", [*PLY_FORMATS, *PCD_FORMATS])
def test_open3d_reads_the_same_valid_points_from_our_files(tmp_path: Path, fmt):
    import open3d as o3d

    # open3d's PLY reader (rply) reads no nan/inf in ascii: there, all points are finite
    invalid = 0.0 if fmt is CloudFormat.PLY_ASCII else 0.15
    xyz, rgb = float32_cloud(2000, seed=11, invalid=invalid)
    suffix = ".ply" if fmt in PLY_FORMATS else ".pcd"
    path = tmp_path / f"cloud{suffix}"
    shape = (50, 40) if suffix == ".pcd" else None
    write_cloud(path, xyz, rgb, format=fmt, organized_shape=shape)
    theirs = o3d.io.read_point_cloud(path, remove_nan_points=True, remove_infinite_points=True)
    ours = read_cloud(path)
    # open3d parses ascii decimals to double without rounding to the declared float
    tolerance = 1e-6 if fmt in (CloudFormat.PLY_ASCII, CloudFormat.PCD_ASCII) else 0.0
    assert len(theirs.points) == len(ours) == int(valid_rows(xyz).sum())
    np.testing.assert_allclose(np.asarray(theirs.points), ours.points, rtol=tolerance, atol=0)
    np.testing.assert_array_equal(np.rint(np.asarray(theirs.colors) * 255), colours_of(ours))


@pytest.mark.parametrize("fmt", PLY_FORMATS)
def test_open3d_reads_our_ply_with_integer_properties(tmp_path: Path, fmt):
    import open3d as o3d

    xyz, rgb = float32_cloud(300, seed=4)
    path = tmp_path / "scene.ply"
    parts = np.arange(300) % 280  # over 255: a ushort
    write_cloud(path, xyz, rgb, format=fmt, properties={"part": parts}, comments=["a scene"])
    theirs = o3d.io.read_point_cloud(path)
    np.testing.assert_allclose(np.asarray(theirs.points), xyz, rtol=1e-6, atol=0)
    np.testing.assert_array_equal(np.rint(np.asarray(theirs.colors) * 255), rgb)


@pytest.mark.parametrize(
    ("suffix", "ascii", "compressed"),
    [
        (".pcd", False, True),
        (".pcd", False, False),
        (".pcd", True, False),
        (".ply", False, False),
        (".ply", True, False),
    ],
)
def test_we_read_the_files_open3d_writes(tmp_path: Path, suffix, ascii, compressed):
    import open3d as o3d

    xyz, rgb = float32_cloud(3000, seed=12)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))
    cloud.colors = o3d.utility.Vector3dVector(rgb / 255.0)
    path = tmp_path / f"open3d{suffix}"
    assert o3d.io.write_point_cloud(path, cloud, write_ascii=ascii, compressed=compressed)
    ours = read_cloud(path)
    expected_format = {
        (".pcd", False, True): CloudFormat.PCD_BINARY_COMPRESSED,
        (".pcd", False, False): CloudFormat.PCD_BINARY,
        (".pcd", True, False): CloudFormat.PCD_ASCII,
        (".ply", False, False): CloudFormat.PLY_BINARY_LITTLE_ENDIAN,
        (".ply", True, False): CloudFormat.PLY_ASCII,
    }[(suffix, ascii, compressed)]
    assert ours.format is expected_format
    np.testing.assert_allclose(ours.points, np.asarray(o3d.io.read_point_cloud(path).points))
    np.testing.assert_allclose(ours.points, xyz, atol=1e-5)  # open3d's ascii keeps ~6 decimals
    np.testing.assert_array_equal(colours_of(ours), rgb)
