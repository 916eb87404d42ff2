"""Import a core Dataset into the database and export it back exactly (no HTTP)."""

from __future__ import annotations

import dataclasses
import filecmp
import gzip
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import read_dataset, write_dataset
from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.part_frame import PartFrame
from robobarista_core.synth import SynthConfig, generate
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import ImportRejectedError
from server.pointcloud import decode_array
from server.services.datasets import export_dataset, import_dataset
from server.services.payloads import scene_ply_gz

EXAMPLE = Path(__file__).resolve().parents[1] / "fixtures" / "format-example"


def _same_tree(a: Path, b: Path) -> None:
    comparison = filecmp.dircmp(a, b)
    assert not comparison.left_only and not comparison.right_only and not comparison.diff_files
    for sub in comparison.common_dirs:
        _same_tree(a / sub, b / sub)


def test_export_equals_imported_synthetic_dataset(
    db: Session, blobs: BlobStore, synth_dataset: Dataset
) -> None:
    exported = export_dataset(db=db, blobs=blobs)
    assert exported == synth_dataset
    assert list(exported.folds) == list(synth_dataset.folds)


def test_export_round_trip_is_exact_on_disk(
    empty_db: Session, blobs: BlobStore, tmp_path: Path
) -> None:
    original = read_dataset(EXAMPLE)
    import_dataset(db=empty_db, blobs=blobs, dataset=original)
    empty_db.commit()
    exported = export_dataset(db=empty_db, blobs=blobs)
    assert exported == original
    write_dataset(original, tmp_path / "a")
    write_dataset(exported, tmp_path / "b")
    _same_tree(tmp_path / "a", tmp_path / "b")


def test_import_refuses_objects_already_present(
    db: Session, blobs: BlobStore, synth_dataset: Dataset
) -> None:
    before = db.scalar(select(func.count()).select_from(models.Object))
    with pytest.raises(ImportRejectedError, match="already in the database: obj001"):
        import_dataset(db=db, blobs=blobs, dataset=synth_dataset)
    db.rollback()
    assert db.scalar(select(func.count()).select_from(models.Object)) == before


def test_import_refuses_info_that_json_would_change(empty_db: Session, blobs: BlobStore) -> None:
    dataset = read_dataset(EXAMPLE)
    first = next(iter(dataset.objects.values()))
    first.info["calibration"] = {1: "integer keys"}
    with pytest.raises(ImportRejectedError, match=f"{first.id}: info.yaml does not survive JSON"):
        import_dataset(db=empty_db, blobs=blobs, dataset=dataset)
    empty_db.rollback()
    assert empty_db.scalar(select(func.count()).select_from(models.Object)) == 0


def test_import_refuses_a_bad_part_pose(empty_db: Session, blobs: BlobStore) -> None:
    dataset = read_dataset(EXAMPLE)
    first = next(iter(dataset.objects.values()))
    part = next(iter(first.parts))
    first.info["part_poses"] = {part: {"origin": [0, 0, 0], "rotation": [[2, 0, 0]] * 3}}
    with pytest.raises(ImportRejectedError, match=f"part_poses.{part}"):
        import_dataset(db=empty_db, blobs=blobs, dataset=dataset)


def test_import_stores_the_scan_as_the_scene_and_each_parts_indices(
    db: Session, blobs: BlobStore, synth_dataset: Dataset
) -> None:
    for row in db.scalars(select(models.Object)).all():
        obj = synth_dataset.objects[row.name]
        assert obj.scene is not None
        assert row.scene.n_points == len(obj.scene.points)
        xyz = decode_array(blobs.get(row.scene.points_hash)).astype(np.float64)
        assert np.array_equal(xyz, obj.scene.points.xyz)
        # The scene is the whole appliance: far more than its parts.
        assert row.scene.n_points > 5 * sum(p.n_points for p in row.parts)
        for part in row.parts:
            indices = decode_array(blobs.get(part.indices_hash)).astype(np.int64)
            assert np.array_equal(indices, obj.scene.part_indices[part.name])
            frame = PartFrame.make(part.frame_origin, part.frame_rotation)
            world = frame.points_to_world(decode_array(blobs.get(part.points_hash)))
            assert np.abs(world - xyz[indices]).max() < 1e-4


def test_without_a_scan_the_scene_is_the_union_of_the_parts(
    empty_db: Session, blobs: BlobStore
) -> None:
    dataset = read_dataset(EXAMPLE)
    import_dataset(db=empty_db, blobs=blobs, dataset=dataset)
    for row in empty_db.scalars(select(models.Object)).all():
        assert row.scene.n_points == sum(
            len(p.points) for p in dataset.objects[row.name].parts.values()
        )
        assert "scene" not in row.info
    assert all(
        obj.scene is None for obj in export_dataset(db=empty_db, blobs=blobs).objects.values()
    )


def test_export_round_trip_with_scenes_is_exact_on_disk(
    empty_db: Session, blobs: BlobStore, tmp_path: Path
) -> None:
    original = generate(SynthConfig(objects=5, seed=12))
    write_dataset(original, tmp_path / "a")
    import_dataset(db=empty_db, blobs=blobs, dataset=read_dataset(tmp_path / "a"))
    empty_db.commit()
    exported = export_dataset(db=empty_db, blobs=blobs)
    assert exported == original
    assert all(obj.scene is not None for obj in exported.objects.values())
    write_dataset(exported, tmp_path / "b")
    _same_tree(tmp_path / "a", tmp_path / "b")


def test_import_refuses_a_scene_that_does_not_fit_its_parts(
    empty_db: Session, blobs: BlobStore
) -> None:
    dataset = generate(SynthConfig(objects=5, seed=12))
    obj = next(iter(dataset.objects.values()))
    part = obj.parts["part_1"]
    obj.parts["part_1"] = dataclasses.replace(
        part, points=PointCloud.make(part.points.xyz + 0.01, part.points.rgb)
    )
    with pytest.raises(ImportRejectedError, match=f"{obj.id}: the cloud of part_1"):
        import_dataset(db=empty_db, blobs=blobs, dataset=dataset)
    empty_db.rollback()
    assert empty_db.scalar(select(func.count()).select_from(models.Object)) == 0


def test_scene_levels_of_detail_of_a_whole_appliance(
    db: Session, blobs: BlobStore, settings: Settings
) -> None:
    """~100k-point scenes go out at 4k/16k/64k points, the finest well under 1 MB."""
    scenes = [row.scene for row in db.scalars(select(models.Object)).all()]
    biggest = max(scenes, key=lambda s: s.n_points)
    assert biggest.n_points > settings.scene_lod_points[-1]
    previous = 0
    for lod, budget in enumerate(settings.scene_lod_points):
        body = gzip.decompress(scene_ply_gz(blobs=blobs, settings=settings, scene=biggest, lod=lod))
        header, _, data = body.partition(b"end_header\n")
        assert f"element vertex {budget}".encode() in header
        assert len(data) == budget * 15
        assert previous < len(body)
        previous = len(body)
    assert len(scene_ply_gz(blobs=blobs, settings=settings, scene=biggest, lod=2)) < 1_000_000
