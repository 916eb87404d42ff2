from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from server.config import Settings


def test_settings_default_secret_allowed_in_development() -> None:
    settings = Settings(environment="development")
    assert settings.sqlalchemy_url.startswith("sqlite:///")
    assert settings.sqlalchemy_url.endswith("robobarista.sqlite3")


@pytest.mark.parametrize("environment", ["test", "production"])
def test_settings_default_secret_refused_outside_development(environment: str) -> None:
    with pytest.raises(ValidationError, match="ROBOBARISTA_SECRET_KEY"):
        Settings(environment=environment)  # type: ignore[arg-type]


def test_settings_read_from_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("ROBOBARISTA_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("ROBOBARISTA_ASSIGNMENTS_PER_SESSION", "4")
    settings = Settings()
    assert settings.assignments_per_session == 4
    assert settings.blob_path == tmp_path / "blobs"
    assert str(tmp_path) in settings.sqlalchemy_url
