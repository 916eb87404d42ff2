"""The committed TypeScript API types are what openapi-typescript makes of today's API.

``webapp/src/api/schema.d.ts`` is generated, never edited: this test writes the OpenAPI
schema as ``python -m server.cli openapi`` does, runs the webapp's pinned
``openapi-typescript`` on it and compares. Skipped when the webapp's node_modules is not
installed (``cd webapp && npm ci``).
"""

from __future__ import annotations

import difflib
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from server.config import Settings
from server.main import create_app

ROOT = Path(__file__).resolve().parents[2]
WEBAPP = ROOT / "webapp"
COMMITTED = WEBAPP / "src" / "api" / "schema.d.ts"
GENERATOR = WEBAPP / "node_modules" / ".bin" / "openapi-typescript"
REGENERATE = (
    "regenerate with: .venv/bin/python -m server.cli openapi build/openapi.json "
    "&& (cd webapp && npm run gen:api)"
)


def openapi_text(tmp: Path) -> str:
    """The schema exactly as ``server.cli openapi`` writes it (sorted keys, 2 spaces)."""
    settings = Settings(environment="development", data_dir=tmp)
    return json.dumps(create_app(settings).openapi(), indent=2, sort_keys=True) + "\n"


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> str:
    if not GENERATOR.exists():
        pytest.skip(f"{GENERATOR} is absent: run `npm ci` in webapp/ to check the API types")
    if shutil.which("node") is None:
        pytest.skip("node is not on PATH: it is needed to run openapi-typescript")
    tmp = tmp_path_factory.mktemp("api-types")
    schema = tmp / "openapi.json"
    schema.write_text(openapi_text(tmp))
    out = tmp / "schema.d.ts"
    done = subprocess.run(
        [str(GENERATOR), str(schema), "-o", str(out)],
        cwd=WEBAPP,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, f"openapi-typescript failed:\n{done.stdout}\n{done.stderr}"
    return out.read_text()


def test_api_types_committed_equal_generated(generated: str) -> None:
    assert COMMITTED.is_file(), f"{COMMITTED} is missing; {REGENERATE}"
    committed = COMMITTED.read_text()
    if committed != generated:
        diff = "".join(
            difflib.unified_diff(
                committed.splitlines(keepends=True),
                generated.splitlines(keepends=True),
                "committed schema.d.ts",
                "generated from today's API",
                n=1,
            )
        )
        pytest.fail(f"{COMMITTED} is out of date with the API; {REGENERATE}\n{diff[:4000]}")


def test_api_types_cover_the_crowd_api(generated: str) -> None:
    for name in (
        "EntryPublic",
        "AssignmentPayload",
        "DemonstrationCreate",
        "DemonstrationPublic",
        "CompletionPublic",
        "HTTPValidationError",
    ):
        assert f"        {name}: {{" in generated, name
    assert '"/api/v1/assignments/{assignment_id}/demonstration"' in generated
    assert "enter_api_v1_sessions_post" in generated  # the client's EntryCreate comes from it


def test_api_types_openapi_is_deterministic(tmp_path: Path) -> None:
    assert openapi_text(tmp_path) == openapi_text(tmp_path)
