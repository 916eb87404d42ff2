from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from server.config import Settings


def test_settings_default_database_is_sqlite_in_data_dir(tmp_path: Path) -> None:
    settings = Settings(environment="development", data_dir=tmp_path)
    assert settings.sqlalchemy_url.startswith("sqlite:///")
    assert settings.sqlalchemy_url.endswith("robobarista.sqlite3")
    assert settings.secret_key is None  # a key is made in data_dir when first needed


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("trusted_proxies", ["10.0.0.0/8", "proxy.local"], "not an IP address or network"),
        ("rate_limit_storage", "disk", "rate_limit_storage is"),
        ("login_limits_per_account", "five a minute", "is not a rate limit"),
        ("login_limits_per_account", "", "is not a rate limit"),
        ("predict_limits_per_key", "600 a minute", "is not a rate limit"),
    ],
)
def test_settings_refuse_malformed_values(name: str, value: object, message: str) -> None:
    with pytest.raises(ValidationError, match=message):
        Settings(**{name: value})  # type: ignore[arg-type]


def test_settings_read_from_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("ROBOBARISTA_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("ROBOBARISTA_ASSIGNMENTS_PER_SESSION", "4")
    settings = Settings()
    assert settings.assignments_per_session == 4
    assert settings.blob_path == tmp_path / "blobs"
    assert str(tmp_path) in settings.sqlalchemy_url


def test_settings_predictions_per_key_may_be_unlimited(monkeypatch: pytest.MonkeyPatch) -> None:
    assert Settings().predict_limits_per_key == "600/minute"
    monkeypatch.setenv("ROBOBARISTA_PREDICT_LIMITS_PER_KEY", "")
    assert Settings().predict_limits_per_key == ""  # no limit
