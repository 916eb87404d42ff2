"""Finding 8: weak settings passed in production — ``SECRET_KEY=aaaaaaaaaaaaaaaa``,
``changethis`` plus six spaces, ``FIRST_ADMIN_PASSWORD=a`` — and the Prolific
completion code defaulted to a word that is public in the source."""

from __future__ import annotations

import secrets
from collections.abc import Callable

import pytest
from pydantic import ValidationError

from server.config import Settings
from server.security import prolific_completion_code

WEAK = [
    "aaaaaaaaaaaaaaaa",
    "a" * 64,
    "changethis      ",
    "0123456789abcdef0123456789abcdef",  # a repeated pattern
    "correct-horse-battery",  # too short
    "abababababababababababababababababababab",
]


@pytest.mark.parametrize("key", WEAK)
def test_production_refuses_weak_secret_keys(key: str) -> None:
    with pytest.raises(ValidationError, match="ROBOBARISTA_SECRET_KEY"):
        Settings(environment="production", secret_key=key)  # type: ignore[arg-type]


@pytest.mark.parametrize("make", [secrets.token_urlsafe, secrets.token_hex], ids=["urlsafe", "hex"])
def test_production_takes_random_keys(make: Callable[[int], str]) -> None:
    key = make(32)
    assert Settings(environment="production", secret_key=key).signing_key() == key  # type: ignore[arg-type]


def test_production_refuses_a_one_letter_first_admin_password() -> None:
    with pytest.raises(ValidationError, match="FIRST_ADMIN_PASSWORD"):
        Settings(
            environment="production",
            secret_key=secrets.token_urlsafe(32),  # type: ignore[arg-type]
            first_admin_password="a",  # type: ignore[arg-type]
        )


def test_prolific_completion_codes_are_per_study_and_not_in_the_source() -> None:
    settings = Settings(environment="test", secret_key=secrets.token_urlsafe(32))  # type: ignore[arg-type]
    code = prolific_completion_code(settings=settings, study="STUDY1")
    assert code != "ROBOBARISTA" and len(code) == 8
    assert code == prolific_completion_code(settings=settings, study="STUDY1")
    assert code != prolific_completion_code(settings=settings, study="STUDY2")
    other_key = Settings(environment="test", secret_key=secrets.token_urlsafe(32))  # type: ignore[arg-type]
    assert code != prolific_completion_code(settings=other_key, study="STUDY1")
    chosen = Settings(
        environment="test",
        secret_key=secrets.token_urlsafe(32),  # type: ignore[arg-type]
        prolific_completion_code="C0DE4PROLIFIC",  # type: ignore[arg-type]
    )
    assert prolific_completion_code(settings=chosen, study="STUDY1") == "C0DE4PROLIFIC"
