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


def test_cli_refuses_a_weak_secret_in_production(
    data_dir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("ROBOBARISTA_ENVIRONMENT", "production")
    monkeypatch.setenv("ROBOBARISTA_SECRET_KEY", "short-but-not-the-placeholder")
    assert main(["invite", "pilot"]) == 2
    assert "ROBOBARISTA_SECRET_KEY is 29 bytes long" in capsys.readouterr().err


def test_cli_invite_codes_are_personal_and_expire(
    data_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from server.config import Settings
    from server.security import read_invite

    assert main(["invite", "pilot", "--participant", "p-07", "--expires-in-days", "2"]) == 0
    out, err = capsys.readouterr()
    invite = read_invite(settings=Settings(), code=out.strip())
    assert invite is not None and (invite.study, invite.participant) == ("pilot", "p-07")
    assert "personal, for p-07; expires" in err
    assert main(["invite", "pilot", "--participant", "a b"]) == 2
    assert "participant" in capsys.readouterr().err


def test_robobarista_command_runs_the_server_commands(
    data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``robobarista db import`` (the core CLI) reaches the server through its entry point."""
    from robobarista_core.cli import main as robobarista

    assert robobarista(["db", "import", str(EXAMPLE)]) == 0
    assert json.loads(capsys.readouterr().out)["objects"] == len(read_dataset(EXAMPLE).objects)
    assert robobarista(["db", "export", str(tmp_path / "out")]) == 0
    assert read_dataset(tmp_path / "out") == read_dataset(EXAMPLE)
    assert robobarista(["db", "import", str(EXAMPLE)]) == 2
    assert "robobarista: error: " in capsys.readouterr().err


def test_robobarista_help_lists_serve(capsys: pytest.CaptureFixture[str]) -> None:
    from robobarista_core.cli import main as robobarista

    with pytest.raises(SystemExit) as exit_info:
        robobarista(["serve", "--help"])
    assert exit_info.value.code == 0
    assert "--demo" in capsys.readouterr().out


def test_cli_openapi_writes_the_schema(data_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "schema" / "openapi.json"
    assert main(["openapi", str(out)]) == 0
    schema = json.loads(out.read_text())
    assert "/api/v1/assignments/{assignment_id}/demonstration" in schema["paths"]


def test_cli_scene_add_stores_a_scan_and_queues_or_runs_its_segmentation(
    data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from robobarista_core.pointcloud_io import CloudFormat
    from tests.server.scans import scan_bytes, small_frame, valid

    scan = tmp_path / "frame.pcd"
    scan.write_bytes(scan_bytes(CloudFormat.PCD_BINARY_COMPRESSED, organized=True))
    assert main(["scene", "add", str(scan), "--object", "obj300"]) == 0
    queued = json.loads(capsys.readouterr().out)
    keep = valid(small_frame())
    assert queued["points"] == int(keep.sum()) and queued["dropped"] == int((~keep).sum())
    assert queued["format"] == "pcd_binary_compressed" and queued["segmentation_job"] is not None
    assert main(["scene", "add", str(scan), "--object", "obj301", "--segment"]) == 0
    out = capsys.readouterr()
    segmented = json.loads(out.out)
    assert segmented["supervoxels"] > 50 and segmented["segmentation_job"] is None
    assert "segmenting: done 100%" in out.err


@pytest.mark.parametrize(
    ("content", "name", "message"),
    [
        (b"0.1,0.2\n", "obj400", "frame.txt: line 1: 2 values"),
        (b"1,2,3\n", "obj001 x", "not a plain folder name"),
    ],
)
def test_cli_scene_add_bad_input_exits_2_with_the_problem(
    content: bytes,
    name: str,
    message: str,
    data_dir: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    scan = tmp_path / "frame.txt"
    scan.write_bytes(content)
    assert main(["scene", "add", str(scan), "--object", name]) == 2
    assert message in capsys.readouterr().err
    assert main(["scene", "add", str(tmp_path / "missing.ply"), "--object", "obj401"]) == 2
    assert "No such file" in capsys.readouterr().err
