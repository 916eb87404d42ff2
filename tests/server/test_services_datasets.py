"""Import a core Dataset into the database and export it back exactly (no HTTP)."""

from __future__ import annotations

import filecmp
from pathlib import Path

import pytest
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import read_dataset, write_dataset
from robobarista_core.dataset.model import Dataset
from server import models
from server.blobstore import BlobStore
from server.errors import ImportRejectedError
from server.services.datasets import export_dataset, import_dataset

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
