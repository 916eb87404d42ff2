"""Issue 24.8: weak secrets and passwords passed in production —
``changethischangethischangethis!!``, ``my-super-secret-key-for-robobarista``,
``abcdefghijklmnopqrstuvwxyz012345`` as the secret key (an owner token forged with the
first worked), ``password1234`` as the first admin's password, ``aaaaaaaaaaaa`` for a
new owner. Now zxcvbn's estimate judges both, with the user name for passwords."""

from __future__ import annotations

import secrets

import pytest
from fastapi.testclient import TestClient
from pydantic import SecretStr, ValidationError
from sqlalchemy.orm import Session

from server.config import Settings, generate_secret, password_problem, secret_problem
from server.errors import InvalidInputError
from server.services.admins import create_admin, invite_admin, set_password

STRONG_KEY = "kR3v9Qz-Lw2xT8nB5yH1mC7dF4gJ6pS0aE_uVbNq"
WEAK_KEYS = [
    "changethischangethischangethis!!",
    "my-super-secret-key-for-robobarista",
    "abcdefghijklmnopqrstuvwxyz012345",
]


@pytest.mark.parametrize("key", WEAK_KEYS)
def test_guessable_secret_keys_are_refused_in_production_and_generated_ones_pass(key: str) -> None:
    with pytest.raises(ValidationError, match=r"SECRET_KEY is guessable .*zxcvbn"):
        Settings(environment="production", secret_key=SecretStr(key))
    Settings(environment="development", secret_key=SecretStr(key))  # allowed while developing
    for _ in range(5):
        generated = generate_secret()
        assert secret_problem(generated) is None
        Settings(environment="production", secret_key=SecretStr(generated))
    assert secret_problem(secrets.token_hex(32)) is None
    # a repeat adds next to nothing: twice as long, as weak
    assert secret_problem(key * 2) is not None


@pytest.mark.parametrize(
    ("password", "username", "why"),
    [
        ("password1234", "admin", "very common password"),
        ("aaaaaaaaaaaa", "bob", "Repeats"),
        ("maria.lopez2026", "maria.lopez", "built on the user name"),
        ("qwertyuiop123", "bob", "too easy to guess"),
        ("short-pw", "bob", "at least 12 characters"),
    ],
)
def test_guessable_admin_passwords_are_refused_saying_why(
    password: str, username: str, why: str, db: Session
) -> None:
    problem = password_problem(password, username)
    assert problem is not None and why in problem
    with pytest.raises(InvalidInputError, match=why) as refused:
        create_admin(db=db, username=username, password=password)
    assert refused.value.errors[0].loc == ("password",)


def test_the_first_admins_password_and_new_passwords_are_judged_too(
    client: TestClient, db: Session
) -> None:
    with pytest.raises(ValidationError, match="FIRST_ADMIN_PASSWORD is too easy to guess"):
        Settings(
            environment="production",
            secret_key=SecretStr(STRONG_KEY),
            first_admin_password=SecretStr("password1234"),
        )
    owner = create_admin(db=db, username="owner1", password="a-fine-owner-password")
    with pytest.raises(InvalidInputError, match="Repeats"):
        set_password(db=db, username="owner1", password="aaaaaaaaaaaa")
    token = client.post(
        "/api/v1/admin/login", json={"username": "owner1", "password": "a-fine-owner-password"}
    ).json()["access_token"]
    refused = client.post(
        "/api/v1/admin/admins",
        json={"username": "newowner", "role": "owner", "password": "aaaaaaaaaaaa"},
        headers={"Authorization": f"Bearer {token}"},
    )
    assert refused.status_code == 422 and "Repeats" in refused.text
    # a generated password always passes
    for i in range(5):
        name = f"made{i}"
        _, made = invite_admin(db=db, username=name, role="labeller", password=None, actor=owner)
        assert made is not None and password_problem(made, name) is None
