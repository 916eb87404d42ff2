"""``robobarista compare-trajectories A B``: the DTW-MT on stdout, clear errors on stderr."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from robobarista_core.cli import main
from robobarista_core.dtw import dtw_mt
from robobarista_core.trajectory_format import read_trajectory
from tests.core.examples import EXAMPLE_TRAJECTORY, OTHER_TRAJECTORY


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path]:
    a, b = tmp_path / "a_1", tmp_path / "b_1"
    shutil.copy(EXAMPLE_TRAJECTORY, a)
    shutil.copy(OTHER_TRAJECTORY, b)
    return a, b


def _expected(a: Path, b: Path) -> float:
    return dtw_mt(read_trajectory(a), read_trajectory(b))


def test_compare_trajectories_prints_only_the_value(
    files: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = files
    assert main(["compare-trajectories", str(a), str(b)]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    assert float(out) == pytest.approx(_expected(a, b), abs=5e-7)
    assert _expected(a, b) > 0


def test_compare_trajectories_same_file_is_zero(
    files: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    a, _ = files
    assert main(["compare-trajectories", str(a), str(a)]) == 0
    assert float(capsys.readouterr().out) == 0.0


def test_compare_trajectories_options_change_the_value(
    files: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = files
    main(["compare-trajectories", str(a), str(b)])
    published = float(capsys.readouterr().out)
    main(["compare-trajectories", str(a), str(b), "--beta", "0", "--gamma", "0"])
    assert float(capsys.readouterr().out) != published


def test_compare_trajectories_missing_file_exits_2(
    files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, _ = files
    missing = tmp_path / "no_such_trajectory"
    assert main(["compare-trajectories", str(a), str(missing)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert str(missing) in captured.err
    assert "no such file" in captured.err


def test_compare_trajectories_malformed_file_exits_2(
    files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, _ = files
    bad = tmp_path / "bad_1"
    bad.write_text('"open"\n[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n[0.1, 0.2, oops]\n')
    assert main(["compare-trajectories", str(bad), str(a)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert f"{bad}:3" in captured.err
    assert captured.err.startswith("robobarista: error:")


def test_compare_trajectories_console_script(files: tuple[Path, Path], tmp_path: Path) -> None:
    script = Path(sys.executable).with_name("robobarista")
    if not script.exists():
        found = shutil.which("robobarista")
        if found is None:
            pytest.skip("the robobarista console script is not installed")
        script = Path(found)
    a, b = files
    done = subprocess.run(
        [str(script), "compare-trajectories", str(a), str(b)],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) == pytest.approx(_expected(a, b), abs=5e-7)
    assert done.stdout.strip() == done.stdout.strip().splitlines()[0]

    bad = tmp_path / "bad_2"
    bad.write_text('"open"\n"sideways"\n')
    failed = subprocess.run(
        [str(script), "compare-trajectories", str(a), str(bad)],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert failed.returncode == 2
    assert failed.stdout == ""
    assert f"{bad}:2" in failed.stderr
