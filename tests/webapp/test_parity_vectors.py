"""The committed interpolation vectors are what Python gives today.

``webapp/tests/interpolation.test.ts`` checks the TypeScript port against the committed
JSON; if Python's interpolation changes, this test fails until the vectors are
regenerated (and the port then fails until it follows).
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import pytest

from tests.webapp import parity_vectors

REGENERATE = f"regenerate with: .venv/bin/{parity_vectors.COMMAND} (from the repository root)"
#: libm's sin/acos/atan2 may differ by an ulp between machines; the port is held to 1e-9.
FLOAT_TOLERANCE = 1e-12


def _differences(committed: Any, fresh: Any, where: str = "$") -> list[str]:
    if isinstance(committed, float) and isinstance(fresh, float):
        if math.isclose(committed, fresh, rel_tol=0, abs_tol=FLOAT_TOLERANCE):
            return []
        return [f"{where}: {committed!r} != {fresh!r}"]
    if type(committed) is not type(fresh):
        return [f"{where}: {type(committed).__name__} != {type(fresh).__name__}"]
    if isinstance(committed, dict):
        if committed.keys() != fresh.keys():
            return [f"{where}: keys {sorted(committed)} != {sorted(fresh)}"]
        return [d for k in committed for d in _differences(committed[k], fresh[k], f"{where}.{k}")]
    if isinstance(committed, list):
        if len(committed) != len(fresh):
            return [f"{where}: {len(committed)} items != {len(fresh)}"]
        return [
            d
            for i, (a, b) in enumerate(zip(committed, fresh, strict=True))
            for d in _differences(a, b, f"{where}[{i}]")
        ]
    return [] if committed == fresh else [f"{where}: {committed!r} != {fresh!r}"]


@pytest.fixture(scope="module")
def fresh() -> dict[str, Any]:
    return parity_vectors.build()


def test_parity_vectors_committed_equal_generated(fresh: dict[str, Any]) -> None:
    path = parity_vectors.DEFAULT_FILE
    assert path.is_file(), f"{path} is missing; {REGENERATE}"
    committed = json.loads(path.read_text())
    differences = _differences(committed, fresh)
    assert not differences, (
        f"{path} is not what Python's interpolation gives today "
        f"({len(differences)} differences, first: {differences[:3]}); {REGENERATE}"
    )


def test_parity_vectors_cover_the_required_cases(fresh: dict[str, Any]) -> None:
    names = [c["name"] for c in fresh["cases"]]
    assert "single waypoint" in names
    assert "identical consecutive poses" in names
    assert any("180" in n for n in names)
    assert any("sign flip" in n for n in names)
    assert sum(n.startswith("random") for n in names) >= 20
    random = [c for c in fresh["cases"] if c["name"].startswith("random")]
    changes = [
        sum(a["gripper"] != b["gripper"] for a, b in itertools.pairwise(c["smooth"]))
        for c in random
    ]
    assert sum(k > 0 for k in changes) >= 10, "too few random cases change the gripper"
    for case in fresh["cases"]:
        lengths = [n["length"] for n in case["normalized"]]
        assert case["minimum_length"] in lengths, case["name"]
        assert all(len(n["waypoints"]) == n["length"] for n in case["normalized"])
    ops = {e["op"] for e in fresh["errors"]}
    assert ops == {"smooth", "normalize_length", "config"}


def test_parity_vectors_cli_writes_the_vectors(tmp_path: Path, fresh: dict[str, Any]) -> None:
    out = tmp_path / "vectors" / "interpolation.json"
    assert parity_vectors.main([str(out)]) == 0
    assert not _differences(json.loads(out.read_text()), fresh)


def test_parity_vectors_cli_refuses_extra_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert parity_vectors.main(["a.json", "b.json"]) == 2
    assert "usage:" in capsys.readouterr().err


def test_parity_vectors_differences_name_the_place() -> None:
    a = {"cases": [{"x": [1.0, 2.0]}]}
    b = {"cases": [{"x": [1.0, 2.5]}]}
    assert _differences(a, b) == ["$.cases[0].x[1]: 2.0 != 2.5"]
    assert _differences(a, a) == []
    assert _differences([1.0], [1.0 + 1e-13]) == []
    assert _differences({"n": 1}, {"n": 1.0}) == ["$.n: int != float"]
