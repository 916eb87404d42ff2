"""Issue 24.10 (object names): a new object's name is a whole match of the documented
pattern (``server.services.names``), not a device name Windows reserves, and unique
regardless of case — by the upload's check and by the database itself (SQLite and
PostgreSQL)."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from robobarista_core.dataset.format import write_dataset
from robobarista_core.dataset.model import Dataset
from robobarista_core.errors import RobobaristaError
from robobarista_core.pointcloud_io import CloudFormat
from server import models
from server.services.admins import ensure_first_admin
from tests.server.conftest import make_settings
from tests.server.helpers import login
from tests.server.scans import scan_bytes
from tests.server.security.conftest import app_client

SCENES = "/api/v1/admin/scenes"


@pytest.fixture
def owner_client(
    tmp_path: Path, db_url: str, db: Session
) -> Iterator[tuple[TestClient, dict[str, str]]]:
    settings = make_settings(tmp_path, db_url, tmp_path / "blobs")
    ensure_first_admin(db=db, settings=settings)
    with app_client(settings) as client:
        yield client, login(client, "admin", "admin-password-for-tests")


def _upload(client: TestClient, headers: dict[str, str], name: str) -> Any:
    return client.post(
        SCENES,
        headers=headers,
        files={"file": ("scan.ply", scan_bytes(CloudFormat.PLY_BINARY_LITTLE_ENDIAN), "x")},
        data={"object": name, "up": "camera"},
    )


def _objects(db: Session) -> list[str]:
    db.expire_all()
    return list(db.scalars(sa.select(models.Object.name)))


@pytest.mark.parametrize(
    ("name", "why"),
    [
        ("obj\n", "not a plain folder name"),
        ("obj.", "ends with '.'"),
        ("CON", "reserved on Windows"),
        ("con", "reserved on Windows"),
        ("nul.txt", "reserved on Windows"),
        ("COM1", "reserved on Windows"),
        ("lpt9", "reserved on Windows"),
        ("a..b", "'..'"),
    ],
    ids=["newline", "trailing-dot", "CON", "con", "nul.txt", "COM1", "lpt9", "dot-dot"],
)
def test_bad_object_names_are_422_naming_the_rule(
    name: str, why: str, owner_client: tuple[TestClient, dict[str, str]], db: Session
) -> None:
    client, headers = owner_client
    before = _objects(db)
    response = _upload(client, headers, name)
    assert response.status_code == 422, response.text
    error = response.json()["detail"][0]
    assert error["loc"] == ["body", "object"] and why in error["msg"]
    assert _objects(db) == before


def test_names_that_differ_only_in_case_are_one_name(
    owner_client: tuple[TestClient, dict[str, str]], db: Session
) -> None:
    client, headers = owner_client
    assert _upload(client, headers, "Espresso-1").status_code == 201
    response = _upload(client, headers, "espresso-1")
    assert response.status_code == 409, response.text
    assert "'Espresso-1'" in response.json()["detail"]
    assert [n for n in _objects(db) if n.lower() == "espresso-1"] == ["Espresso-1"]


def test_plain_names_with_dots_and_dashes_are_accepted(
    owner_client: tuple[TestClient, dict[str, str]],
) -> None:
    client, headers = owner_client
    for name in ("obj200", "console-2", "CON2", "lever.v2"):
        response = _upload(client, headers, name)
        assert response.status_code == 201, (name, response.text)


def test_the_database_refuses_names_that_differ_only_in_case(db: Session) -> None:
    """Also a write that skips the service's check cannot store ``OBJ1`` beside ``obj1``."""
    existing = db.scalars(sa.select(models.Object).limit(1)).one()
    twin = models.Object(name=existing.name.upper(), position=999, scene_id=existing.scene_id)
    db.add(twin)
    with pytest.raises(sa.exc.IntegrityError):
        db.commit()
    db.rollback()


def test_the_export_writer_refuses_an_object_id_with_a_trailing_newline(
    synth_dataset: Dataset, tmp_path: Path
) -> None:
    """The dataset format's own check of folder names matches whole: ``obj\\n`` would be a
    folder of the export zip."""
    first = next(iter(synth_dataset.objects.values()))
    bad = dataclasses.replace(first, id=first.id + "\n")
    with pytest.raises(RobobaristaError, match="not a plain folder name"):
        write_dataset(Dataset(objects={bad.id: bad}), tmp_path / "out")
