"""Finding 1: on the default settings (development, no secret key set) tokens signed
with the placeholder ``changethis`` were accepted on every admin route, exports
included; worker and invite codes forged the same way."""

from __future__ import annotations

import datetime as dt
import os
import stat
from pathlib import Path

import pytest
from itsdangerous import URLSafeTimedSerializer
from pydantic import ValidationError
from sqlalchemy.orm import Session

from server.config import Settings
from server.security import make_admin_token, read_admin_token
from server.services.admins import ensure_first_admin
from tests.server.security.conftest import app_client

PLACEHOLDER = "changethis"
FAR = int((dt.datetime.now(dt.UTC) + dt.timedelta(days=30)).timestamp())


def _default_settings(tmp_path: Path, db_url: str, blob_dir: Path) -> Settings:
    """What a first ``robobarista serve`` runs with: development, no secret key."""
    return Settings(
        environment="development", data_dir=tmp_path, database_url=db_url, blob_dir=blob_dir
    )


def _forge(salt: str, data: dict[str, object]) -> str:
    return URLSafeTimedSerializer(PLACEHOLDER, salt=salt).dumps(data)


def test_placeholder_signed_tokens_are_refused_on_default_settings(
    tmp_path: Path, db_url: str, blob_dir: Path, db: Session
) -> None:
    settings = _default_settings(tmp_path, db_url, blob_dir)
    admin = ensure_first_admin(db=db, settings=settings).admin
    forged_admin = {"Authorization": f"Bearer {_forge('admin', {'a': admin.id})}"}
    forged_worker = {"Authorization": f"Bearer {_forge('worker', {'w': 1, 'b': ''})}"}
    with app_client(settings) as client:
        for path in ("progress", "admins", "export/demonstrations", "export/robobarista.zip"):
            response = client.get(f"/api/v1/admin/{path}", headers=forged_admin)
            assert response.status_code == 403, (path, response.status_code)
        assert client.get("/api/v1/sessions/1", headers=forged_worker).status_code == 401
        invite = {"marketplace": "invite", "invite": _forge("invite", {"s": "pilot", "e": FAR})}
        response = client.post("/api/v1/sessions", json=invite)
        assert response.status_code == 422 and "tampered" in response.text
        # the key in force does sign working tokens
        genuine = make_admin_token(
            settings=settings, admin_id=admin.id, version=admin.token_version
        )
        progress = client.get(
            "/api/v1/admin/progress", headers={"Authorization": f"Bearer {genuine}"}
        )
        assert progress.status_code == 200


def test_the_generated_key_is_random_private_kept_and_reused(tmp_path: Path) -> None:
    from server.config import secret_problem, stored_secret

    settings = Settings(environment="production", data_dir=tmp_path / "data")
    key = settings.signing_key()
    path = tmp_path / "data" / "secret_key"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert key != PLACEHOLDER and secret_problem(key) is None
    token = make_admin_token(settings=settings, admin_id=7, version=0)
    stored_secret.cache_clear()  # as a restarted process would
    restarted = Settings(environment="production", data_dir=tmp_path / "data")
    assert restarted.signing_key() == key
    credential = read_admin_token(settings=restarted, token=token)
    assert credential is not None and credential.admin_id == 7
    other = Settings(environment="production", data_dir=tmp_path / "elsewhere")
    assert other.signing_key() != key
    assert read_admin_token(settings=other, token=token) is None


def test_a_key_file_others_can_read_is_refused(tmp_path: Path) -> None:
    from server.config import stored_secret

    settings = Settings(data_dir=tmp_path)
    settings.signing_key()
    os.chmod(tmp_path / "secret_key", 0o644)
    stored_secret.cache_clear()
    with pytest.raises(ValueError, match="chmod 600"):
        Settings(data_dir=tmp_path).signing_key()


@pytest.mark.parametrize("environment", ["development", "test", "production"])
@pytest.mark.parametrize("value", [PLACEHOLDER, "changethis      ", " CHANGETHIS"])
def test_the_placeholder_secret_is_refused_in_every_environment(
    environment: str, value: str
) -> None:
    with pytest.raises(ValidationError, match="placeholder"):
        Settings(environment=environment, secret_key=value)  # type: ignore[arg-type]
