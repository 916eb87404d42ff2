"""``server.cli``: db import, db export (exact round trip), bad input, invite."""

from __future__ import annotations

import filecmp
import json
from pathlib import Path

import pytest

from robobarista_core.dataset.format import read_dataset
from server.cli import main

EXAMPLE = Path(__file__).resolve().parents[1] / "fixtures" / "format-example"


@pytest.fixture
def data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("ROBOBARISTA_DATA_DIR", str(tmp_path / "data"))
    return tmp_path / "data"


def test_cli_import_then_export_is_exact(
    data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["db", "import", str(EXAMPLE)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["objects"] == len(read_dataset(EXAMPLE).objects)
    assert (data_dir / "robobarista.sqlite3").is_file()
    assert main(["db", "export", str(tmp_path / "out")]) == 0
    assert read_dataset(tmp_path / "out") == read_dataset(EXAMPLE)
    assert filecmp.cmp(EXAMPLE / "folds.json", tmp_path / "out" / "folds.json", shallow=False)


def test_cli_import_twice_is_refused(data_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["db", "import", str(EXAMPLE)]) == 0
    assert main(["db", "import", str(EXAMPLE)]) == 2
    assert "already in the database" in capsys.readouterr().err


def test_cli_import_missing_folder(data_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["db", "import", "/nonexistent/dataset"]) == 2
    assert "no such dataset folder" in capsys.readouterr().err


def test_cli_refuses_default_secret_in_production(
    data_dir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("ROBOBARISTA_ENVIRONMENT", "production")
    assert main(["invite", "pilot"]) == 2
    assert "ROBOBARISTA_SECRET_KEY" in capsys.readouterr().err
