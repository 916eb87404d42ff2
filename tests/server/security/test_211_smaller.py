"""Finding 24.11, the smaller items (the parts about jobs, models, checks and serving):
a labeller could download a model artefact, which holds the crowd's training
trajectories that exports keep owner-only; ``unchanged_seed`` was an exact comparison (a
seed moved by 1 µm was "edited"); the SQLite file was mode 0644 (it holds password
hashes and marketplace ids); ``/api/v1/openapi.json`` was served in production while
``/docs`` was not; ``/admin/`` could be framed by the marketplaces' sites."""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from pydantic import SecretStr
from sqlalchemy.orm import Session

from server import models
from server.cli import main
from server.config import Settings
from server.db import make_engine
from server.services.admins import create_admin
from tests.server.helpers import checks_of, enter, invite_entry, login
from tests.server.security.conftest import app_client

PRODUCTION_KEY = "rP0d-7q2Lk9vX4zB8nW1yT6mH3cF5gJ0sA_eUiQo"


def test_only_owners_download_a_model_artefact(
    client: TestClient,
    db: Session,
    admin_headers: dict[str, str],
    serving: models.ModelVersion,
) -> None:
    create_admin(db=db, username="lab", password="labeller-password", role="labeller")
    labeller = login(client, "lab", "labeller-password")
    url = f"/api/v1/admin/models/{serving.id}/artifact.zip"
    refused = client.get(url, headers=labeller)
    assert refused.status_code == 403 and refused.content[:2] != b"PK"
    assert client.get(f"/api/v1/admin/models/{serving.id}", headers=labeller).status_code == 200
    owned = client.get(url, headers=admin_headers)
    assert owned.status_code == 200 and owned.content[:2] == b"PK"


def _turned(rotation: list[float], degrees: float) -> list[float]:
    """``rotation`` (x, y, z, w) turned by ``degrees`` about z."""
    half = math.radians(degrees) / 2
    s, c = math.sin(half), math.cos(half)
    x, y, z, w = rotation
    return [c * x - s * y, c * y + s * x, c * z + s * w, c * w - s * z]


@pytest.mark.parametrize(
    ("change", "unchanged"),
    [
        ({"dx": 1e-6}, True),  # 1 µm: a browser's rounding, not an edit
        ({"dx": 0.0009}, True),
        ({"dx": 0.002}, False),  # 2 mm: moved
        ({"degrees": 0.3}, True),
        ({"degrees": 1.0}, False),  # turned
    ],
)
def test_unchanged_seed_has_a_tolerance_of_1_mm_and_half_a_degree(
    client: TestClient,
    settings: Settings,
    engine: sa.Engine,
    change: dict[str, float],
    unchanged: bool,
) -> None:
    headers, session = enter(client, invite_entry(settings))
    assignment = session["assignments"][0]["id"]
    payload = client.get(f"/api/v1/assignments/{assignment}", headers=headers).json()
    assert payload["checks"]["unchanged_seed_m"] == 0.001
    assert payload["checks"]["unchanged_seed_deg"] == 0.5
    waypoints: list[dict[str, Any]] = payload["seed"]["waypoints"]
    last = waypoints[-1]
    last["translation"][0] += change.get("dx", 0.0)
    last["rotation"] = _turned(last["rotation"], change.get("degrees", 0.0))
    body = {
        "idempotency_key": f"seed-tolerance-{assignment:06d}",
        "waypoints": waypoints,
        "stats": {"duration_s": 12.0, "edit_count": 1},
    }
    answer = client.post(
        f"/api/v1/assignments/{assignment}/demonstration", json=body, headers=headers
    )
    assert answer.status_code == 201, answer.text
    assert ("unchanged_seed" in answer.json()["warnings"]) is unchanged
    assert ("unchanged_seed" in checks_of(engine, assignment)["warnings"]) is unchanged


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_the_sqlite_file_and_its_wal_are_readable_by_their_owner_only(tmp_path: Path) -> None:
    old = os.umask(0o022)  # the usual umask, which made the file 0644
    try:
        path = tmp_path / "data" / "robobarista.sqlite3"
        engine = make_engine(f"sqlite:///{path}")
        with engine.begin() as connection:
            connection.exec_driver_sql("CREATE TABLE t (x TEXT)")
            connection.exec_driver_sql("INSERT INTO t VALUES ('argon2 hash')")
        wal, shm = (path.with_name(path.name + s) for s in ("-wal", "-shm"))
        assert wal.exists() and shm.exists()
        assert (_mode(path), _mode(wal), _mode(shm)) == (0o600, 0o600, 0o600)
        engine.dispose()
        # A file an older version left readable by others is narrowed at the next start.
        path.chmod(0o644)
        make_engine(f"sqlite:///{path}").dispose()
        assert _mode(path) == 0o600
    finally:
        os.umask(old)


def _production(settings: Settings, **changes: Any) -> Settings:
    return Settings(
        environment="production",
        secret_key=SecretStr(PRODUCTION_KEY),
        data_dir=settings.data_dir,
        database_url=settings.database_url,
        blob_dir=settings.blob_dir,
        **changes,
    )


def test_the_openapi_schema_is_served_only_where_the_docs_are(
    settings: Settings, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with app_client(_production(settings)) as client:
        assert client.get("/docs").status_code == 404
        assert client.get("/api/v1/openapi.json").status_code == 404
        assert client.get("/api/v1/utils/health").status_code == 200
    with app_client(_production(settings, docs_enabled=True)) as client:
        assert client.get("/api/v1/openapi.json").status_code == 200
    # The editor's types come from the code, not from a running server: the command
    # writes the schema in production too.
    monkeypatch.setenv("ROBOBARISTA_ENVIRONMENT", "production")
    monkeypatch.setenv("ROBOBARISTA_SECRET_KEY", PRODUCTION_KEY)
    monkeypatch.setenv("ROBOBARISTA_DATA_DIR", str(tmp_path / "data"))
    out = tmp_path / "openapi.json"
    assert main(["openapi", str(out)]) == 0
    assert "/api/v1/sessions/{session_id}/complete" in json.loads(out.read_text())["paths"]


def _ancestors(response: Any) -> list[str]:
    policy = dict(
        (d.split()[0], d.split()[1:])
        for d in response.headers["content-security-policy"].split(";")
        if d.strip()
    )
    return list(policy["frame-ancestors"])


def test_only_the_workers_page_may_be_framed_by_the_marketplaces(
    settings: Settings, tmp_path: Path
) -> None:
    dist = tmp_path / "dist"
    (dist / "admin").mkdir(parents=True)
    (dist / "index.html").write_text("<!doctype html><title>editor</title>")
    (dist / "admin" / "index.html").write_text("<!doctype html><title>admin</title>")
    with app_client(settings, webapp_dir=dist) as client:
        editor = client.get("/")
        assert "https://worker.mturk.com" in _ancestors(editor)
        assert "x-frame-options" not in editor.headers
        for path in ("/admin/", "/admin/index.html", "/admin", "/docs"):
            page = client.get(path)
            assert _ancestors(page) == ["'none'"], path
            assert page.headers["x-frame-options"] == "DENY", path
