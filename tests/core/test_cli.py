import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from robobarista_core.cli import main
from tests.core.examples import EXAMPLE_DATASET as EXAMPLE

EXPECTED_KEYS = {
    "objects",
    "parts",
    "instructions",
    "manuals",
    "crowd_demonstrations",
    "expert_demonstrations",
    "workers",
    "folds",
}


def test_dataset_info_prints_one_json_object_of_counts(capsys):
    assert main(["dataset-info", str(EXAMPLE)]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    summary = json.loads(out)
    assert set(summary) >= EXPECTED_KEYS
    assert summary["objects"] == 2
    assert summary["crowd_demonstrations"] == 5
    assert summary["workers"] == 2
    assert summary["folds"] == {"1": 1, "4": 1}


def test_dataset_info_on_malformed_dataset_exits_2_naming_file_and_line(tmp_path, capsys):
    root = tmp_path / "d"
    shutil.copytree(EXAMPLE, root)
    (root / "obj005" / "manual_001.yaml").write_text('steps:\n- [part_3, "x"]\n')
    assert main(["dataset-info", str(root)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "obj005/manual_001.yaml:2: step names unknown part 'part_3'" in captured.err


def test_dataset_info_on_missing_folder_exits_2(tmp_path, capsys):
    assert main(["dataset-info", str(tmp_path / "nothing")]) == 2
    assert "no such dataset folder" in capsys.readouterr().err


def test_console_script_is_installed_and_prints_help():
    script = Path(sys.executable).parent / "robobarista"
    result = subprocess.run([str(script), "--help"], capture_output=True, text=True, check=False)
    assert result.returncode == 0
    for command in ("synth", "dataset-info", "compare-trajectories"):
        assert command in result.stdout


def test_unknown_command_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["brew-coffee"])
    assert info.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_synth_writes_a_readable_dataset_and_prints_its_summary(tmp_path, capsys):
    out = tmp_path / "synth"
    assert main(["synth", str(out), "--seed", "4", "--objects", "8"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["objects"] == 8
    assert main(["dataset-info", str(out)]) == 0
    assert json.loads(capsys.readouterr().out) == printed


def test_synth_refuses_non_empty_folder_without_overwrite(tmp_path, capsys):
    out = tmp_path / "synth"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    assert main(["synth", str(out), "--objects", "6"]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (out / "precious.txt").read_text() == "keep me"
