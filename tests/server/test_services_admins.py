"""Admin accounts: creation rules, password changes, the first admin, the audit log."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select
from sqlalchemy.orm import Session

from server import models
from server.cli import main
from server.config import Settings
from server.errors import ConflictError, InvalidInputError, NotFoundError
from server.services import admins, audit
from tests.server.conftest import make_settings


def _entries(db: Session) -> list[tuple[str, str, str]]:
    rows = db.scalars(select(models.AuditEntry).order_by(models.AuditEntry.id))
    return [(r.actor, r.action, r.target) for r in rows]


def test_create_admin_records_who_and_what(empty_db: Session) -> None:
    owner = admins.create_admin(db=empty_db, username="ada", password="a-long-password")
    lab = admins.create_admin(
        db=empty_db, username="lab", password="another-password", role="labeller", actor=owner
    )
    assert (owner.role, lab.role) == ("owner", "labeller")
    assert _entries(empty_db) == [
        (audit.COMMAND_LINE, "admin.create", f"admin:{owner.id}"),
        ("ada", "admin.create", f"admin:{lab.id}"),
    ]
    entry = empty_db.scalars(select(models.AuditEntry).order_by(models.AuditEntry.id)).all()[1]
    assert entry.admin_id == owner.id and entry.after == {"username": "lab", "role": "labeller"}
    assert admins.authenticate(db=empty_db, username="lab", password="another-password") == lab


@pytest.mark.parametrize(
    ("username", "password", "role", "message"),
    [
        ("ada", "short", "owner", r"at least 12 characters \(got 5\)"),
        ("ada", "a-long-password", "root", "must be one of owner, labeller"),
        ("a d a", "a-long-password", "owner", "letters, digits"),
        ("", "a-long-password", "owner", "letters, digits"),
    ],
)
def test_create_admin_refuses_bad_values(
    empty_db: Session, username: str, password: str, role: str, message: str
) -> None:
    with pytest.raises(InvalidInputError, match=message):
        admins.create_admin(db=empty_db, username=username, password=password, role=role)
    assert admins.list_admins(db=empty_db) == [] and _entries(empty_db) == []


def test_create_admin_twice_is_a_conflict(empty_db: Session) -> None:
    admins.create_admin(db=empty_db, username="ada", password="a-long-password")
    with pytest.raises(ConflictError, match="'ada' exists already"):
        admins.create_admin(db=empty_db, username="ada", password="other-long-password")
    assert len(admins.list_admins(db=empty_db)) == 1


def test_set_password_replaces_the_old_one(empty_db: Session) -> None:
    admins.create_admin(db=empty_db, username="ada", password="the-first-password")
    admins.set_password(db=empty_db, username="ada", password="the-second-password")
    assert admins.authenticate(db=empty_db, username="ada", password="the-first-password") is None
    assert admins.authenticate(db=empty_db, username="ada", password="the-second-password")
    assert _entries(empty_db)[-1][1] == "admin.set_password"
    with pytest.raises(InvalidInputError, match="at least 12"):
        admins.set_password(db=empty_db, username="ada", password="short")
    with pytest.raises(NotFoundError, match="no admin named 'bob'"):
        admins.set_password(db=empty_db, username="bob", password="the-third-password")


def test_first_admin_gets_a_random_password_shown_once(empty_db: Session, tmp_path: Path) -> None:
    settings = make_settings(tmp_path, "sqlite://", tmp_path, first_admin_password=None)
    first = admins.ensure_first_admin(db=empty_db, settings=settings)
    assert first.created and first.new_password is not None and len(first.new_password) >= 16
    assert admins.authenticate(db=empty_db, username="admin", password=first.new_password)
    again = admins.ensure_first_admin(db=empty_db, settings=settings)
    assert (again.created, again.new_password, again.admin.id) == (False, None, first.admin.id)
    other = admins.ensure_first_admin(
        db=empty_db,
        settings=make_settings(tmp_path, "sqlite://", tmp_path, first_admin_password=None),
    )
    assert other.new_password is None  # a second start never prints (or changes) it


def test_first_admin_password_applies_only_at_creation(empty_db: Session, tmp_path: Path) -> None:
    given = make_settings(tmp_path, "sqlite://", tmp_path, first_admin_password="first-password!")
    first = admins.ensure_first_admin(db=empty_db, settings=given)
    assert first.created and first.new_password is None
    changed = make_settings(tmp_path, "sqlite://", tmp_path, first_admin_password="second-pass!!")
    admins.ensure_first_admin(db=empty_db, settings=changed)
    assert admins.authenticate(db=empty_db, username="admin", password="first-password!")
    assert not admins.authenticate(db=empty_db, username="admin", password="second-pass!!")


@pytest.fixture
def data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("ROBOBARISTA_DATA_DIR", str(tmp_path / "data"))
    return tmp_path / "data"


def test_cli_admin_create_set_password_list(
    data_dir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("labeller-password\n"))
    assert main(["admin", "create", "lab", "--role", "labeller", "--password-stdin"]) == 0
    assert "created labeller 'lab'" in capsys.readouterr().out
    monkeypatch.setattr("sys.stdin", io.StringIO("short\n"))
    assert main(["admin", "set-password", "lab", "--password-stdin"]) == 2
    assert "at least 12 characters" in capsys.readouterr().err
    monkeypatch.setattr("sys.stdin", io.StringIO("a-new-labeller-password\n"))
    assert main(["admin", "set-password", "lab", "--password-stdin"]) == 0
    monkeypatch.setattr("sys.stdin", io.StringIO("x-long-password\n"))
    assert main(["admin", "set-password", "nobody", "--password-stdin"]) == 2
    assert "no admin named 'nobody'" in capsys.readouterr().err
    assert main(["admin", "list"]) == 0
    listed = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert listed == [{"username": "lab", "role": "labeller", "active": True}]


def test_api_me_and_audit_log(client: TestClient, db: Session, settings: Settings) -> None:
    owner = admins.create_admin(db=db, username="ada", password="a-long-password")
    admins.create_admin(db=db, username="lab", password="labeller-password", role="labeller")
    admins.set_password(db=db, username="lab", password="labeller-password-2", actor=owner)
    token = client.post(
        "/api/v1/admin/login", json={"username": "ada", "password": "a-long-password"}
    ).json()["access_token"]
    headers = {"Authorization": f"Bearer {token}"}
    me = client.get("/api/v1/admin/me", headers=headers).json()
    assert (me["username"], me["role"], me["active"]) == ("ada", "owner", True)
    log = client.get("/api/v1/admin/audit", headers=headers).json()
    assert log["count"] == 4
    assert [e["action"] for e in log["data"]] == [
        "login.succeeded",
        "admin.set_password",
        "admin.create",
        "admin.create",
    ]
    assert log["data"][1]["actor"] == "ada" and log["data"][1]["admin_id"] == owner.id
    created = client.get("/api/v1/admin/audit?action=admin.create", headers=headers).json()
    assert created["count"] == 2
    prefix = client.get("/api/v1/admin/audit?action=admin.", headers=headers).json()
    assert prefix["count"] == 3
    bad = client.get("/api/v1/admin/audit?action=DROP TABLE", headers=headers)
    assert bad.status_code == 422
