"""Issue 24.11, the accounts' part: login and entry answers had no ``Cache-Control:
no-store`` (a shared cache could keep a token), and neither logins nor exports were in
the audit log."""

from __future__ import annotations

import json

from fastapi.testclient import TestClient
from sqlalchemy import select
from sqlalchemy.orm import Session

from server import models
from server.config import Settings
from server.services.admins import ensure_first_admin
from tests.server.helpers import invite_entry

RIGHT = "admin-password-for-tests"


def _audit(db: Session, prefix: str) -> list[models.AuditEntry]:
    db.expire_all()
    query = select(models.AuditEntry).where(models.AuditEntry.action.startswith(prefix))
    return list(db.scalars(query.order_by(models.AuditEntry.id)))


def test_login_refresh_and_entry_answers_are_not_cached(
    client: TestClient, db: Session, settings: Settings
) -> None:
    ensure_first_admin(db=db, settings=settings)
    signed_in = client.post("/api/v1/admin/login", json={"username": "admin", "password": RIGHT})
    assert signed_in.status_code == 200
    assert signed_in.headers["cache-control"] == "no-store"
    wrong = client.post("/api/v1/admin/login", json={"username": "admin", "password": "wrong"})
    assert wrong.status_code == 401 and wrong.headers["cache-control"] == "no-store"
    headers = {"Authorization": f"Bearer {signed_in.json()['access_token']}"}
    refreshed = client.post("/api/v1/admin/refresh", headers=headers)
    assert refreshed.status_code == 200 and refreshed.headers["cache-control"] == "no-store"
    entry = client.post("/api/v1/sessions?bearer=true", json=invite_entry(settings))
    assert entry.status_code == 200 and entry.json()["token"]
    assert entry.headers["cache-control"] == "no-store"


def test_logins_are_audited_without_the_password(
    client: TestClient, db: Session, settings: Settings
) -> None:
    admin = ensure_first_admin(db=db, settings=settings).admin
    client.post("/api/v1/admin/login", json={"username": "admin", "password": "wrong-guess-1"})
    client.post("/api/v1/admin/login", json={"username": "nobody", "password": "wrong-guess-2"})
    client.post("/api/v1/admin/login", json={"username": "admin", "password": RIGHT})
    entries = _audit(db, "login.")
    assert [e.action for e in entries] == ["login.failed", "login.failed", "login.succeeded"]
    failed, unknown, succeeded = entries
    assert failed.actor == "anonymous" and failed.admin_id is None
    assert failed.after is not None and failed.after["username"] == "admin"
    assert unknown.after is not None and unknown.after["username"] == "nobody"
    assert succeeded.admin_id == admin.id and succeeded.actor == "admin"
    assert succeeded.after is not None and succeeded.after["address"]
    stored = json.dumps([[e.before, e.after, e.target, e.actor] for e in entries])
    for password in ("wrong-guess-1", "wrong-guess-2", RIGHT):
        assert password not in stored
    # sign-out too
    token = client.post("/api/v1/admin/login", json={"username": "admin", "password": RIGHT})
    headers = {"Authorization": f"Bearer {token.json()['access_token']}"}
    assert client.post("/api/v1/admin/logout", headers=headers).status_code == 204
    assert _audit(db, "login.")[-1].action == "login.signed_out"


def test_exports_are_audited(client: TestClient, db: Session, settings: Settings) -> None:
    ensure_first_admin(db=db, settings=settings)
    token = client.post("/api/v1/admin/login", json={"username": "admin", "password": RIGHT})
    headers = {"Authorization": f"Bearer {token.json()['access_token']}"}
    assert client.get("/api/v1/admin/export/robobarista.zip?fold=1", headers=headers).is_success
    listed = client.get("/api/v1/admin/export/demonstrations?limit=5", headers=headers)
    assert listed.is_success
    entries = _audit(db, "export.")
    assert [e.action for e in entries] == ["export.zip", "export.demonstrations"]
    assert all(e.actor == "admin" for e in entries)
    assert entries[0].after is not None and entries[0].after["fold"] == 1
    assert entries[1].after is not None and entries[1].after["rows"] == 5
