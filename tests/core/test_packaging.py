"""The core installs and runs without the web stack: ``pip install .`` is the library and
its CLI; the platform (FastAPI, SQLAlchemy, ...) is the ``server`` extra."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: The platform's distributions and the modules they provide.
WEB_STACK = {
    "fastapi": "fastapi",
    "uvicorn": "uvicorn",
    "sqlalchemy": "sqlalchemy",
    "alembic": "alembic",
    "pydantic-settings": "pydantic_settings",
    "psycopg": "psycopg",
    "python-multipart": "multipart",
    "argon2-cffi": "argon2",
    "itsdangerous": "itsdangerous",
}

#: A fresh interpreter in which the web stack cannot be imported, as after `pip install .`.
HIDE = f"""
import importlib.abc, sys
HIDDEN = {sorted(set(WEB_STACK.values()) | {"starlette"})!r}
class Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in HIDDEN:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None
sys.meta_path.insert(0, Hide())
"""


def _requirement_name(requirement: str) -> str:
    for stop in "[<>=!~; ":
        requirement = requirement.split(stop, maxsplit=1)[0]
    return requirement.lower()


def test_core_dependencies_leave_the_web_stack_to_the_server_extra():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = {_requirement_name(r) for r in project["dependencies"]}
    server = {_requirement_name(r) for r in project["optional-dependencies"]["server"]}
    assert not core & set(WEB_STACK)
    assert set(WEB_STACK) <= server
    assert project["scripts"]["robobarista"] == "robobarista_core.cli:main"


def _run(code: str, tmp_path: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", HIDE + code],
        check=False,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )


def test_core_cli_works_with_the_web_stack_missing(tmp_path):
    code = f"""
from robobarista_core.cli import main
assert main(["synth", {str(tmp_path / "data")!r}, "--objects", "5", "--seed", "1"]) == 0
assert main(["train", {str(tmp_path / "data")!r}, "--model", "chance",
             "--out", {str(tmp_path / "model")!r}]) == 0
"""
    done = _run(code, tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "model" / "model.json").is_file()


def test_platform_commands_without_the_extra_say_what_to_install(tmp_path):
    done = _run("from robobarista_core.cli import main; main(['--help'])", tmp_path)
    assert "pip install 'robobarista[server]'" in " ".join(done.stdout.split())  # wrapped
    done = _run("from robobarista_core.cli import main; main(['serve'])", tmp_path)
    assert done.returncode == 2
    assert "invalid choice: 'serve'" in done.stderr
    assert "pip install 'robobarista[server]'" in done.stderr
