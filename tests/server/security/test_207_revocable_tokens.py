"""Issue 24.7: admin tokens could not be revoked. Sign-out sent nothing and a captured
token still answered ``/admin/me`` 200; tokens issued before ``set-password`` stayed
valid; re-enabling an account revived its old tokens; tokens lived 12 h.

Now each token carries the account's ``token_version`` (a column: SQLite and PostgreSQL),
bumped by sign-out, a new password, disabling and enabling; tokens last 30 min and are
refreshed up to 12 h after the sign-in.
"""

from __future__ import annotations

import time
from typing import Any

import pytest
from fastapi.testclient import TestClient
from itsdangerous import URLSafeTimedSerializer
from sqlalchemy.orm import Session

from server.config import Settings
from server.security import make_admin_token
from server.services.admins import create_admin, ensure_first_admin, set_password
from tests.server.helpers import login

RIGHT = "admin-password-for-tests"


def _me(client: TestClient, headers: dict[str, str]) -> int:
    return client.get("/api/v1/admin/me", headers=headers).status_code


def test_a_captured_token_is_refused_after_sign_out(
    client: TestClient, db: Session, settings: Settings
) -> None:
    ensure_first_admin(db=db, settings=settings)
    captured = login(client, "admin", RIGHT)
    other_device = login(client, "admin", RIGHT)
    assert _me(client, captured) == 200
    assert client.post("/api/v1/admin/logout", headers=captured).status_code == 204
    refused = client.get("/api/v1/admin/me", headers=captured)
    assert refused.status_code == 403 and "revoked" in refused.json()["detail"]
    assert _me(client, other_device) == 403  # sign-out ends the session on every device
    assert client.post("/api/v1/admin/refresh", headers=captured).status_code == 403
    assert client.post("/api/v1/admin/logout", headers=captured).status_code == 403
    assert _me(client, login(client, "admin", RIGHT)) == 200  # signing in again works


def test_a_new_password_and_disabling_revoke_tokens_and_enabling_revives_none(
    client: TestClient, db: Session, settings: Settings
) -> None:
    ensure_first_admin(db=db, settings=settings)
    owner = login(client, "admin", RIGHT)
    create_admin(db=db, username="carol", password="carols-first-password", role="labeller")
    before = login(client, "carol", "carols-first-password")
    set_password(db=db, username="carol", password="carols-second-password")
    assert _me(client, before) == 403
    carol = login(client, "carol", "carols-second-password")
    carol_id = client.get("/api/v1/admin/me", headers=carol).json()["id"]
    off = client.patch(f"/api/v1/admin/admins/{carol_id}", json={"active": False}, headers=owner)
    assert off.status_code == 200 and _me(client, carol) == 403
    on = client.patch(f"/api/v1/admin/admins/{carol_id}", json={"active": True}, headers=owner)
    assert on.status_code == 200
    assert _me(client, carol) == 403  # the token from before the disabling stays dead
    assert _me(client, login(client, "carol", "carols-second-password")) == 200
    # a change of role alone revokes nothing
    again = login(client, "carol", "carols-second-password")
    role = client.patch(f"/api/v1/admin/admins/{carol_id}", json={"role": "owner"}, headers=owner)
    assert role.status_code == 200 and _me(client, again) == 200


def test_tokens_are_short_lived_and_refreshed_within_the_session(
    client: TestClient, db: Session, settings: Settings, monkeypatch: pytest.MonkeyPatch
) -> None:
    admin = ensure_first_admin(db=db, settings=settings).admin
    answer = client.post("/api/v1/admin/login", json={"username": "admin", "password": RIGHT})
    assert answer.json()["expires_in"] == settings.admin_token_max_age_s == 30 * 60
    headers = {"Authorization": f"Bearer {answer.json()['access_token']}"}
    refreshed = client.post("/api/v1/admin/refresh", headers=headers)
    assert refreshed.status_code == 200 and refreshed.json()["expires_in"] == 1800
    assert _me(client, {"Authorization": f"Bearer {refreshed.json()['access_token']}"}) == 200

    def issued(seconds_ago: float, **claims: Any) -> dict[str, str]:
        """A genuine token, issued ``seconds_ago``."""
        now = time.time()
        with monkeypatch.context() as m:
            m.setattr(time, "time", lambda: now - seconds_ago)
            if claims:
                key = settings.signing_key()
                token = URLSafeTimedSerializer(key, salt="admin").dumps(claims)
            else:
                token = make_admin_token(settings=settings, admin_id=admin.id, version=0)
        return {"Authorization": f"Bearer {token}"}

    assert _me(client, issued(29 * 60)) == 200
    assert _me(client, issued(31 * 60)) == 403  # expired: 30 minutes, not 12 hours
    # a refresh keeps the sign-in time: 12 h after it, no more refreshes
    long_ago = int(time.time()) - 12 * 3600 - 5
    old_session = make_admin_token(
        settings=settings, admin_id=admin.id, version=0, signed_in_at=long_ago
    )
    stale = {"Authorization": f"Bearer {old_session}"}
    assert _me(client, stale) == 200  # the token itself is fresh
    ended = client.post("/api/v1/admin/refresh", headers=stale)
    assert ended.status_code == 401 and "sign in again" in ended.json()["detail"]
    # tokens of the old format (no version) are refused
    assert _me(client, issued(0, a=admin.id)) == 403


def test_settings_keep_the_session_at_least_as_long_as_a_token() -> None:
    with pytest.raises(ValueError, match="admin_session_max_age_s"):
        Settings(admin_token_max_age_s=3600, admin_session_max_age_s=600)
