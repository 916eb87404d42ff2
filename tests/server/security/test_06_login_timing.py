"""Finding 6: admin user names leaked by timing — a login took a median 180 ms for an
existing user and 2 ms for an unknown one, because Argon2 ran only for existing users.
Timing belongs in benchmarks; here, the work that makes the time: one Argon2
verification per attempt, whether the account exists or not."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from server import security
from server.config import Settings
from server.services.admins import ensure_first_admin


def test_unknown_and_known_accounts_cost_one_argon2_verification_each(
    client: TestClient, db: Session, settings: Settings, monkeypatch: pytest.MonkeyPatch
) -> None:
    ensure_first_admin(db=db, settings=settings)
    hasher = security._hasher
    calls: list[str] = []

    class Counting:
        """The module's Argon2 hasher, counting verifications."""

        def verify(self, hash_: Any, password: Any) -> bool:
            calls.append(str(hash_)[:10])
            return bool(hasher.verify(hash_, password))

        def hash(self, password: Any) -> str:
            return hasher.hash(password)

    monkeypatch.setattr(security, "_hasher", Counting())
    for username in ("admin", "no-such-admin"):
        calls.clear()
        response = client.post(
            "/api/v1/admin/login", json={"username": username, "password": "wrong-password"}
        )
        assert response.status_code == 401 and response.json()["detail"] == "wrong credentials"
        assert len(calls) == 1 and calls[0].startswith("$argon2id"), (username, calls)
