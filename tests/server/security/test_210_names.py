"""Issue 24.10 (admins and API keys; objects are 24.3/24.9's): ``"obj\\n"`` passed (the
pattern's ``$`` admits a trailing newline); ``CON``, ``obj.`` and ``ADMIN`` beside
``admin`` were accepted; an API key could be named ``" "``. Now every kind of name is
the ``fullmatch`` of its pattern in ``server.services.names``, reserved names are
refused, and admin names are unique regardless of case — also when created at once
(a unique ``username_key`` column: SQLite and PostgreSQL)."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import Engine, func, select
from sqlalchemy.orm import Session

from server import models
from server.errors import ConflictError, ServiceError
from server.services.admins import authenticate, create_admin
from server.services.names import RULES, check_name, name_problem

PASSWORD = "a-fine-owner-password"
REFUSED = ["admin\n", "CON", "con", "con.txt", "Aux", "NUL.tar.gz", "COM1", "LPT9", "obj.",
           ".", "..", "name ", " name", "a b", "x/y", "", "n" * 101]  # fmt: skip


def test_admin_names_outside_the_pattern_or_reserved_are_422(
    client: TestClient, admin_headers: dict[str, str]
) -> None:
    for username in REFUSED:
        response = client.post(
            "/api/v1/admin/admins",
            json={"username": username, "role": "labeller"},
            headers=admin_headers,
        )
        assert response.status_code == 422, (username, response.text)
        assert "username" in response.text


def test_admin_names_are_unique_regardless_of_case(
    client: TestClient, admin_headers: dict[str, str]
) -> None:
    for name in ("ADMIN", "Admin"):
        response = client.post(
            "/api/v1/admin/admins",
            json={"username": name, "role": "labeller"},
            headers=admin_headers,
        )
        assert response.status_code == 409 and "regardless of case" in response.text
    made = client.post(
        "/api/v1/admin/admins",
        json={"username": "Maria.Lopez", "role": "labeller", "password": PASSWORD},
        headers=admin_headers,
    )
    assert made.status_code == 201 and made.json()["admin"]["username"] == "Maria.Lopez"
    signed_in = client.post(
        "/api/v1/admin/login", json={"username": "maria.lopez", "password": PASSWORD}
    )
    assert signed_in.status_code == 200  # one account, whatever the case typed


def test_concurrent_creation_of_one_name_in_several_cases_makes_one_account(
    engine: Engine, db: Session
) -> None:
    names = ["Carol", "carol", "CAROL", "cArOl", "caroL", "carol"]
    start = threading.Barrier(len(names))

    def create(name: str) -> str:
        with Session(engine) as session:
            start.wait()
            try:
                create_admin(db=session, username=name, password=PASSWORD)
            except ConflictError:
                return "409"
            except ServiceError as error:  # pragma: no cover - would be a wrong answer
                return f"{error.status_code}"
            return "201"

    with ThreadPoolExecutor(max_workers=len(names)) as pool:
        outcomes = list(pool.map(create, names))
    assert sorted(outcomes) == ["201"] + ["409"] * (len(names) - 1), outcomes
    count = db.scalar(
        select(func.count()).select_from(models.Admin).where(models.Admin.username_key == "carol")
    )
    assert count == 1
    assert authenticate(db=db, username="CAROL", password=PASSWORD) is not None


def test_api_key_names_need_a_visible_character_and_the_pattern(
    client: TestClient, admin_headers: dict[str, str]
) -> None:
    for name in (" ", "   ", "key\n", "NUL", "arm ", " arm", "a" * 101, "", "tab\there"):
        response = client.post("/api/v1/admin/api-keys", json={"name": name}, headers=admin_headers)
        assert response.status_code == 422, (name, response.text)
    response = client.post(
        "/api/v1/admin/api-keys", json={"name": "arm 2: kitchen"}, headers=admin_headers
    )
    assert response.status_code == 201 and response.json()["name"] == "arm 2: kitchen"


def test_the_names_rule_for_every_kind() -> None:
    """The shared rule (objects use it too): a trailing newline or a reserved name never
    passes, whatever the kind; each kind's example does."""
    for kind, rule in RULES.items():
        assert name_problem(kind, rule.example) is None, kind
        for bad in ("x\n", "CON", "prn.txt", "x.", "..", "x "):
            assert name_problem(kind, bad) is not None, (kind, bad)
    assert name_problem("object", "obj200") is None
    assert name_problem("object", "a..b") is not None
    assert name_problem("object", "-obj") is not None
    assert name_problem("admin", "COM10") is None  # only COM1-COM9 are devices
    with pytest.raises(ServiceError) as refused:
        check_name("object", "obj\n", loc=("body", "object"))
    assert refused.value.status_code == 422 and "obj\\n" in refused.value.message
