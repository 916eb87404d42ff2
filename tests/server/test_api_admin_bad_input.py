"""The admin routes' bad-input matrix: each case answers 4xx with a clear message and
stores nothing (no row, no audit entry)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from server import models, schemas
from server.blobstore import BlobStore
from server.config import Settings
from server.services import parts
from server.services.admins import ensure_first_admin
from tests.server.scans import segmented_object

COUNTED = (
    models.Object,
    models.Part,
    models.Manual,
    models.ManualStep,
    models.Fold,
    models.Admin,
    models.AuditEntry,
    models.Job,
)


@dataclass
class Ids:
    """A segmented upload with one part; ids to aim at."""

    object: int
    scene: int
    part: int
    supervoxels: int
    imported_part: int
    me: int


def counts(engine: sa.Engine) -> dict[str, Any]:
    with engine.connect() as c:
        rows: dict[str, Any] = {
            m.__tablename__: c.execute(sa.select(sa.func.count()).select_from(m)).scalar_one()
            for m in COUNTED
        }
        rows["rejected"] = c.execute(
            sa.select(sa.func.count()).where(models.CrowdDemonstration.review == "rejected")
        ).scalar_one()
        rows["flagged"] = c.execute(
            sa.select(sa.func.count()).where(models.Worker.flagged.is_(True))
        ).scalar_one()
        rows["folds"] = c.execute(sa.select(models.Object.id, models.Object.fold_id)).all()
    return rows


@dataclass(frozen=True)
class Case:
    name: str
    method: str
    path: Callable[[Ids], str]
    status: int
    message: str
    body: Callable[[Ids], Any] | None = None


A = "/api/v1/admin"
CASES = [
    Case(
        "part: no such object",
        "POST",
        lambda i: f"{A}/objects/424242/parts",
        404,
        "no object 424242",
        lambda i: {"supervoxels": [0]},
    ),
    Case(
        "part: no supervoxel",
        "POST",
        lambda i: f"{A}/objects/{i.object}/parts",
        422,
        "no supervoxel",
        lambda i: {"supervoxels": [i.supervoxels + 1]},
    ),
    Case(
        "part: negative supervoxel",
        "POST",
        lambda i: f"{A}/objects/{i.object}/parts",
        422,
        "greater than or equal to 0",
        lambda i: {"supervoxels": [-1]},
    ),
    Case(
        "part: no supervoxels",
        "POST",
        lambda i: f"{A}/objects/{i.object}/parts",
        422,
        "supervoxels",
        lambda i: {"supervoxels": []},
    ),
    Case(
        "part: taken supervoxels",
        "POST",
        lambda i: f"{A}/objects/{i.object}/parts",
        409,
        "belong to",
        lambda i: {"supervoxels": [0]},
    ),
    Case(
        "part: unsegmented scene",
        "POST",
        lambda i: f"{A}/objects/1/parts",
        409,
        "segment it first",
        lambda i: {"supervoxels": [0]},
    ),
    Case(
        "part: revolute without a range",
        "POST",
        lambda i: f"{A}/objects/{i.object}/parts",
        422,
        "needs its range",
        lambda i: {"supervoxels": [3], "joint": {"type": "revolute", "axis": [0, 0, 1]}},
    ),
    Case(
        "part: unknown joint type",
        "POST",
        lambda i: f"{A}/objects/{i.object}/parts",
        422,
        "joint",
        lambda i: {"supervoxels": [3], "joint": {"type": "hinge", "axis": [0, 0, 1]}},
    ),
    Case(
        "part: label too long",
        "PATCH",
        lambda i: f"{A}/parts/{i.part}",
        422,
        "at most 100",
        lambda i: {"label": "x" * 101},
    ),
    Case(
        "part: unknown field",
        "PATCH",
        lambda i: f"{A}/parts/{i.part}",
        422,
        "extra",
        lambda i: {"colour": "red"},
    ),
    Case(
        "part: used part's points",
        "PATCH",
        lambda i: f"{A}/parts/{i.imported_part}",
        409,
        "trajectories in its frame",
        lambda i: {"supervoxels": [1]},
    ),
    Case(
        "part: delete a used part",
        "DELETE",
        lambda i: f"{A}/parts/{i.imported_part}",
        409,
        "is in use",
    ),
    Case("part: no such part", "DELETE", lambda i: f"{A}/parts/424242", 404, "no part 424242"),
    Case(
        "manual: no steps",
        "POST",
        lambda i: f"{A}/objects/{i.object}/manuals",
        422,
        "steps",
        lambda i: {"steps": []},
    ),
    Case(
        "manual: another object's part",
        "POST",
        lambda i: f"{A}/objects/{i.object}/manuals",
        422,
        "has no part",
        lambda i: {"steps": [{"part_id": i.imported_part, "instruction": "Pull"}]},
    ),
    Case(
        "manual: blank instruction",
        "POST",
        lambda i: f"{A}/objects/{i.object}/manuals",
        422,
        "must not be blank",
        lambda i: {"steps": [{"part_id": i.part, "instruction": "  "}]},
    ),
    Case(
        "manual: NUL in the instruction",
        "POST",
        lambda i: f"{A}/objects/{i.object}/manuals",
        422,
        "NUL",
        lambda i: {"steps": [{"part_id": i.part, "instruction": "a\u0000"}]},
    ),
    Case(
        "manual: no such manual",
        "PUT",
        lambda i: f"{A}/manuals/424242",
        404,
        "no manual 424242",
        lambda i: {"steps": [{"part_id": i.part, "instruction": "x"}]},
    ),
    Case(
        "fold: zero",
        "PUT",
        lambda i: f"{A}/objects/{i.object}/fold",
        422,
        "greater than or equal to 1",
        lambda i: {"fold": 0},
    ),
    Case(
        "fold: no such object",
        "PUT",
        lambda i: f"{A}/objects/424242/fold",
        404,
        "no object 424242",
        lambda i: {"fold": 2},
    ),
    Case(
        "balance: not a boolean",
        "POST",
        lambda i: f"{A}/folds/balance",
        422,
        "only_unassigned",
        lambda i: {"only_unassigned": "maybe"},
    ),
    Case(
        "review: reject without a reason",
        "POST",
        lambda i: f"{A}/demonstrations/1/review",
        422,
        "needs its reason",
        lambda i: {"review": "rejected"},
    ),
    Case(
        "review: unknown verdict",
        "POST",
        lambda i: f"{A}/demonstrations/1/review",
        422,
        "review",
        lambda i: {"review": "maybe", "reason": "x"},
    ),
    Case(
        "review: no such demonstration",
        "POST",
        lambda i: f"{A}/demonstrations/424242/review",
        404,
        "no crowd demonstration 424242",
        lambda i: {"review": "accepted"},
    ),
    Case(
        "review: no such worker",
        "POST",
        lambda i: f"{A}/workers/424242/review",
        404,
        "no worker 424242",
        lambda i: {"review": "accepted"},
    ),
    Case(
        "flag: no such worker",
        "PUT",
        lambda i: f"{A}/workers/424242/flag",
        404,
        "no worker 424242",
        lambda i: {"flagged": True},
    ),
    Case(
        "plane: no such scene",
        "PUT",
        lambda i: f"{A}/scenes/424242/plane",
        404,
        "no scene 424242",
        lambda i: {"mode": "flip"},
    ),
    Case(
        "plane: after parts were picked",
        "PUT",
        lambda i: f"{A}/scenes/{i.scene}/plane",
        409,
        "delete them before changing the plane",
        lambda i: {"mode": "flip"},
    ),
    Case(
        "segmentation: no such scene",
        "POST",
        lambda i: f"{A}/scenes/424242/segmentation",
        404,
        "no scene 424242",
    ),
    Case("quality: no such task", "GET", lambda i: f"{A}/quality/tasks/424242", 404, "no task"),
    Case(
        "admins: short password",
        "POST",
        lambda i: f"{A}/admins",
        422,
        "at least 12 characters",
        lambda i: {"username": "eve", "password": "short"},
    ),
    Case(
        "admins: name taken",
        "POST",
        lambda i: f"{A}/admins",
        409,
        "exists already",
        lambda i: {"username": "admin"},
    ),
    Case(
        "admins: name with a space",
        "POST",
        lambda i: f"{A}/admins",
        422,
        "username",
        lambda i: {"username": "a b"},
    ),
    Case(
        "admins: unknown role",
        "POST",
        lambda i: f"{A}/admins",
        422,
        "role",
        lambda i: {"username": "eve", "role": "root"},
    ),
    Case(
        "admins: disable yourself",
        "PATCH",
        lambda i: f"{A}/admins/{i.me}",
        409,
        "your own account",
        lambda i: {"active": False},
    ),
    Case(
        "admins: no such admin",
        "PATCH",
        lambda i: f"{A}/admins/424242",
        404,
        "no admin 424242",
        lambda i: {"active": False},
    ),
]


@pytest.fixture
def ids(db: Session, blobs: BlobStore, settings: Settings) -> Ids:
    obj = segmented_object(db, blobs, settings, "bad-input")
    part = parts.create_part(
        db=db, blobs=blobs, object_id=obj.id, body=schemas.PartCreate(supervoxels=[0]), admin=None
    )
    imported = db.scalars(sa.select(models.Part.id).order_by(models.Part.id)).first()
    me = ensure_first_admin(db=db, settings=settings).admin
    assert imported is not None and obj.scene.n_supervoxels is not None
    return Ids(obj.id, obj.scene_id, part.id, obj.scene.n_supervoxels, imported, me.id)


@pytest.fixture
def owner(client: TestClient, settings: Settings, ids: Ids) -> dict[str, str]:
    assert settings.first_admin_password is not None
    token = client.post(
        "/api/v1/admin/login",
        json={"username": "admin", "password": settings.first_admin_password.get_secret_value()},
    ).json()["access_token"]
    return {"Authorization": f"Bearer {token}"}


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_admin_bad_input_answers_4xx_and_stores_nothing(
    case: Case, client: TestClient, owner: dict[str, str], ids: Ids, engine: sa.Engine
) -> None:
    before = counts(engine)
    body = None if case.body is None else case.body(ids)
    response = client.request(case.method, case.path(ids), headers=owner, json=body)
    assert response.status_code == case.status, response.text
    assert case.message in response.text, response.text
    assert counts(engine) == before
