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

EXAMPLE = Path("/work/shared/robobarista-format-example/obj007/user_input")

TRAJ_A = """"open"
[0.000000, -0.120000, 0.020000, 0.000000, 0.000000, 0.000000, 1.000000]
[0.002956, -0.085395, 0.020756, 0.000000, 0.000000, 0.099833, 0.995004]
"close"
[-0.002028, -0.043948, 0.015393, 0.000000, 0.000000, 0.198669, 0.980067]
[-0.009927, -0.002760, 0.022256, 0.000000, 0.000000, 0.295520, 0.955336]
"open"
"""
TRAJ_B = """"open"
[0.000000, -0.120000, 0.020000, 0.000000, 0.000000, 0.000000, 1.000000]
[0.001846, -0.075073, 0.016295, 0.000000, 0.000000, 0.099833, 0.995004]
"hold"
[0.003538, -0.034037, 0.012022, 0.000000, 0.000000, 0.198669, 0.980067]
[0.008382, 0.011811, 0.009163, 0.000000, 0.000000, 0.295520, 0.955336]
"""


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path]:
    a, b = tmp_path / "a_1", tmp_path / "b_1"
    a.write_text(TRAJ_A, encoding="utf-8")
    b.write_text(TRAJ_B, encoding="utf-8")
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


def test_compare_trajectories_dataset_example_files(capsys: pytest.CaptureFixture[str]) -> None:
    if not EXAMPLE.is_dir():
        pytest.skip(f"{EXAMPLE} is not on this machine")
    a, b = EXAMPLE / "0144e4b623590f55_1", EXAMPLE / "02bba9680a0bf372_1"
    assert main(["compare-trajectories", str(a), str(b)]) == 0
    assert float(capsys.readouterr().out) == pytest.approx(_expected(a, b), abs=5e-7)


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
