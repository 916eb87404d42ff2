"""Finding 2: a data folder first served in development, then in production with a
strong ``FIRST_ADMIN_PASSWORD``, still took the old password and refused the new one,
and nothing said so or how to change it."""

from __future__ import annotations

import io
import re
from pathlib import Path

import pytest
from pydantic import SecretStr
from sqlalchemy.orm import Session

from server.config import Settings
from server.db import make_engine
from server.services.admins import authenticate

STRONG_KEY = "kR3v9Qz-Lw2xT8nB5yH1mC7dF4gJ6pS0aE_uVbNq"


def _authenticates(settings: Settings, password: str, username: str) -> bool:
    engine = make_engine(settings.sqlalchemy_url)
    try:
        with Session(engine) as db:
            return authenticate(db=db, username=username, password=password) is not None
    finally:
        engine.dispose()


def test_the_first_password_is_random_and_the_start_says_how_to_change_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from server.cli import main, start_up

    data = tmp_path / "data"
    first = Settings(environment="development", data_dir=data)
    lines = "\n".join(start_up(first, host="127.0.0.1", port=8000, demo=False))
    shown = re.search(r"admin '(owner-[a-z0-9]{6})' created with the password (\S+)", lines)
    assert shown is not None, lines
    name, random_password = shown.group(1), shown.group(2)
    assert f"robobarista admin set-password {name}" in lines
    assert _authenticates(first, random_password, name)
    assert not _authenticates(first, "changethis", name)

    later = Settings(
        environment="production",
        data_dir=data,
        secret_key=SecretStr(STRONG_KEY),
        first_admin_password=SecretStr("a-strong-new-password"),
    )
    lines = "\n".join(start_up(later, host="127.0.0.1", port=8000, demo=False))
    assert "ROBOBARISTA_FIRST_ADMIN_PASSWORD applies only when the account is created" in lines
    assert f"robobarista admin set-password {name}" in lines
    assert _authenticates(later, random_password, name)  # an existing account is never changed

    monkeypatch.setenv("ROBOBARISTA_DATA_DIR", str(data))
    monkeypatch.setattr("sys.stdin", io.StringIO("a-strong-new-password\n"))
    assert main(["admin", "set-password", name, "--password-stdin"]) == 0
    assert _authenticates(later, "a-strong-new-password", name)
    assert not _authenticates(later, random_password, name)


@pytest.mark.parametrize("password", ["changethis", "changethis  ", "short-pw"])
@pytest.mark.parametrize("environment", ["development", "production"])
def test_a_weak_first_admin_password_is_refused(environment: str, password: str) -> None:
    with pytest.raises(
        ValueError, match=r"FIRST_ADMIN_PASSWORD (must be at least 12|is the placeholder)"
    ):
        Settings(
            environment=environment,  # type: ignore[arg-type]
            secret_key=SecretStr(STRONG_KEY),
            first_admin_password=SecretStr(password),
        )
