"""Finding 5: the rate limit keyed on the raw Authorization header — rotating
``Bearer junk-<uuid>`` escaped it — and 200 admin-login guesses from one address met
no limit and no lockout."""

from __future__ import annotations

import time
import uuid
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from server.config import Settings
from server.services.admins import ensure_first_admin
from tests.server.security.conftest import app_client


def test_rotating_bearer_tokens_do_not_escape_the_limit(settings: Settings) -> None:
    with app_client(settings, rate_limit_per_minute=10) as client:
        codes = [client.get("/api/v1/utils/health").status_code for _ in range(10)]
        rotated = [
            client.get(
                "/api/v1/utils/health", headers={"Authorization": f"Bearer junk-{uuid.uuid4()}"}
            ).status_code
            for _ in range(20)
        ]
    assert codes == [200] * 10
    assert rotated == [429] * 20


def _guess(client: TestClient, username: str, address: str, password: str = "guess-1234") -> int:
    response = client.post(
        "/api/v1/admin/login",
        json={"username": username, "password": password},
        headers={"X-Forwarded-For": address},
    )
    return response.status_code


def test_admin_logins_are_limited_per_address(settings: Settings) -> None:
    changes: dict[str, Any] = {
        "login_limits_per_address": "10/minute",
        "forwarded_header": "X-Forwarded-For",
    }
    with app_client(settings, **changes) as client:
        codes = [_guess(client, f"user{i}", "203.0.113.5") for i in range(15)]
        elsewhere = _guess(client, "user0", "198.51.100.5")
    assert codes == [401] * 10 + [429] * 5
    assert elsewhere == 401


def test_failed_logins_of_an_account_wait_longer_and_longer(
    settings: Settings, db: Session
) -> None:
    """Per account, from any address without the account's device cookie (this client
    keeps no Secure cookie: every attempt is an untrusted device's): 2 failures per 2 s,
    3 a minute (the test's windows). The browser that signed in before is not held back
    so: tests/server/security/test_202_lockout.py."""
    ensure_first_admin(db=db, settings=settings)
    assert settings.first_admin_password is not None
    right = settings.first_admin_password.get_secret_value()
    changes: dict[str, Any] = {
        "login_limits_per_account": "2/2second;3/minute",
        "forwarded_header": "X-Forwarded-For",
    }
    with app_client(settings, **changes) as client:
        assert [_guess(client, "admin", f"198.51.100.{i}") for i in range(3)] == [401, 401, 429]
        locked = client.post("/api/v1/admin/login", json={"username": "admin", "password": right})
        assert locked.status_code == 429  # not even the right password, from a new device
        assert int(locked.headers["retry-after"]) <= 2
        time.sleep(2.1)  # the short window passes; the minute's has one failure left
        assert _guess(client, "admin", "198.51.100.20") == 401
        waiting = client.post("/api/v1/admin/login", json={"username": "admin", "password": right})
        assert waiting.status_code == 429
        assert int(waiting.headers["retry-after"]) > 2  # now the minute's window holds it
        # an unknown account name is limited the same (its existence does not show)
        assert [_guess(client, "nobody", f"192.0.2.{i}") for i in range(3)] == [401, 401, 429]


def test_database_counters_are_shared_by_every_process(settings: Settings) -> None:
    """Two apps on one database (two server processes) count the same requests."""
    shared: dict[str, Any] = {"rate_limit_per_minute": 4, "rate_limit_storage": "database"}
    with app_client(settings, **shared) as first, app_client(settings, **shared) as second:
        codes = [first.get("/api/v1/utils/health").status_code for _ in range(3)]
        codes += [second.get("/api/v1/utils/health").status_code for _ in range(2)]
    assert codes == [200, 200, 200, 200, 429]
