"""Issue 24.2: five wrong passwords for an account, from any addresses, gave 429 to its
*correct* password (after 20, ``Retry-After: 3400``): anyone could lock an owner out. And
the first owner was named ``admin`` on every install.

Now OWASP's device cookies: the browser that signed in before is held back only by its
own failures; a guesser without the cookie stays limited per address, per (address,
account) pair and per account. Counters live in memory on SQLite and in the database's
``rate_limits`` table on PostgreSQL: both run.
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select
from sqlalchemy.orm import Session

from server import models
from server.api.routes.admin_sign_in import DEVICE_COOKIE
from server.config import Settings
from server.services.admins import create_admin, ensure_first_admin
from tests.server.security.conftest import app_client

RIGHT = "admin-password-for-tests"  # tests/server/conftest.py: make_settings
#: Small windows, so that the tests reach every limit in a few requests.
LIMITS: dict[str, Any] = {
    "forwarded_header": "X-Forwarded-For",
    "login_limits_per_address": "30/minute",
    "login_limits_per_address_account": "3/minute",
    "login_limits_per_account": "6/minute",
    "login_limits_per_device": "4/minute",
}


def _login(client: TestClient, address: str, password: str, username: str = "admin") -> int:
    response = client.post(
        "/api/v1/admin/login",
        json={"username": username, "password": password},
        headers={"X-Forwarded-For": address},
    )
    return response.status_code


def _attack(client: TestClient, guesses: int, username: str = "admin") -> list[int]:
    """Wrong passwords from ever new addresses (a botnet), no device cookie."""
    client.cookies.clear()
    return [_login(client, f"198.51.100.{i}", f"guess-{i}-xyz", username) for i in range(guesses)]


def test_others_failures_never_lock_out_the_owners_browser(settings: Settings, db: Session) -> None:
    ensure_first_admin(db=db, settings=settings)
    with (
        app_client(settings, https=True, **LIMITS) as owner,
        app_client(settings, https=True, **LIMITS) as attacker,
    ):
        assert _login(owner, "203.0.113.7", RIGHT) == 200
        assert owner.cookies.get(DEVICE_COOKIE)  # the device cookie of this browser
        codes = _attack(attacker, 30)
        assert codes[:6] == [401] * 6 and set(codes[6:]) == {429}  # the attacker is held
        # the right password without the cookie: held as well (an untrusted device)
        assert _login(attacker, "198.51.100.99", RIGHT) == 429
        # the owner's browser, even from the attacker's own address, signs in
        assert _login(owner, "198.51.100.3", RIGHT) == 200
        assert _login(owner, "203.0.113.7", RIGHT) == 200


def test_a_guesser_without_the_cookie_is_limited_per_pair_account_and_address(
    settings: Settings, db: Session
) -> None:
    ensure_first_admin(db=db, settings=settings)
    with app_client(settings, https=True, **LIMITS) as client:
        # one address: 3 failures for the pair, then 429 (with how long to wait)
        assert [_login(client, "192.0.2.1", f"wrong-{i}") for i in range(4)] == [401] * 3 + [429]
        response = client.post(
            "/api/v1/admin/login",
            json={"username": "admin", "password": "wrong"},
            headers={"X-Forwarded-For": "192.0.2.1"},
        )
        assert response.status_code == 429 and int(response.headers["retry-after"]) >= 1
        assert "address" in response.json()["detail"]
        # a second address: 3 more, then the account's 6 over every untrusted device
        assert [_login(client, "192.0.2.2", f"wrong-{i}") for i in range(4)] == [401] * 3 + [429]
        assert _login(client, "192.0.2.3", "wrong-x") == 429
        # the same name in other case is the same account
        assert _login(client, "192.0.2.4", "wrong-y", username="ADMIN") == 429
        # another account is not affected
        create_admin(db=db, username="maria", password="an-unrelated-password-7", role="owner")
        assert _login(client, "192.0.2.4", "an-unrelated-password-7", username="maria") == 200
    narrow = {**LIMITS, "login_limits_per_address": "5/minute"}
    with app_client(settings, https=True, **narrow) as c:
        # and any attempt from one address counts against the address
        names = [f"nobody-{i}" for i in range(7)]
        assert [_login(c, "192.0.2.9", "x", username=n) for n in names] == [401] * 5 + [429] * 2


def test_a_device_cookie_is_limited_by_its_own_failures_and_only_for_its_account(
    settings: Settings, db: Session
) -> None:
    ensure_first_admin(db=db, settings=settings)
    create_admin(db=db, username="maria", password="an-unrelated-password-7", role="owner")
    with app_client(settings, https=True, **LIMITS) as client:
        assert _login(client, "203.0.113.7", RIGHT) == 200
        cookie = client.cookies.get(DEVICE_COOKIE)
        # the cookie's 4 failures (not the pair's 3): then it counts as untrusted
        codes = [_login(client, "203.0.113.7", f"typo-{i}") for i in range(8)]
        assert codes == [401] * 4 + [401] * 3 + [429]
        assert _login(client, "203.0.113.7", RIGHT) == 429  # untrusted now, and that pair full
        # a cookie of one account gives nothing for another: maria's pair limit applies
        client.cookies.set(DEVICE_COOKIE, cookie or "", domain="testserver")
        assert [_login(client, "203.0.113.8", "x-1", "maria") for _ in range(4)][-1] == 429
        # a forged cookie neither
        client.cookies.set(DEVICE_COOKIE, "forged.cookie.value", domain="testserver")
        codes = [_login(client, "203.0.113.9", f"x-{i}") for i in range(4)]
        assert codes == [401] * 3 + [429]  # the pair's 3, and the account's 6 in all


def test_each_install_names_its_first_owner_and_keeps_an_existing_admin(
    db: Session, empty_db: Session, settings: Settings
) -> None:
    default = settings.model_copy(update={"first_admin_username": None})
    assert Settings().first_admin_username is None  # the default
    first = ensure_first_admin(db=empty_db, settings=default)
    assert first.created and re.fullmatch(r"owner-[a-z0-9]{6}", first.admin.username)
    assert first.admin.role == "owner"
    again = ensure_first_admin(db=empty_db, settings=default)
    assert not again.created and again.admin.id == first.admin.id
    # an install from before, whose first owner is "admin": kept, no second owner made
    existing = create_admin(db=db, username="admin", password=RIGHT, role="owner")
    kept = ensure_first_admin(db=db, settings=default)
    assert not kept.created and kept.admin.id == existing.id
    assert db.scalar(select(models.Admin).where(models.Admin.username.startswith("owner-"))) is None


def test_the_start_prints_the_first_owners_name_and_admin_create_suggests_another(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from server.cli import main, start_up

    data = tmp_path / "data"
    lines = "\n".join(start_up(Settings(data_dir=data), host="127.0.0.1", port=8000, demo=False))
    shown = re.search(r"sign in as '(owner-[a-z0-9]{6})'", lines)
    assert shown is not None, lines
    other = "\n".join(
        start_up(Settings(data_dir=tmp_path / "other"), host="127.0.0.1", port=8000, demo=False)
    )
    assert shown.group(1) not in other  # every install its own name
    monkeypatch.setenv("ROBOBARISTA_DATA_DIR", str(data))
    monkeypatch.setattr("sys.stdin", io.StringIO("a-strong-new-password\n"))
    assert main(["admin", "create", "admin", "--password-stdin"]) == 0
    out = capsys.readouterr()
    assert "created owner 'admin'" in out.out
    assert re.search(r"attackers try first; .*'owner-[a-z0-9]{6}'", out.err), out.err
    monkeypatch.setattr("sys.stdin", io.StringIO("another-strong-password\n"))
    assert main(["admin", "create", "--role", "labeller", "--password-stdin"]) == 0
    assert re.search(r"created labeller 'owner-[a-z0-9]{6}'", capsys.readouterr().out)
